"""The ridge scan (src/autograsp/covered.py): something lying on the object a grasp is on, from the depth."""

import numpy as np

from autograsp.covered import covered, ridge_rise

GROUND = 1.0


def _scene(noise_m: float = 0.0, seed: int = 0):
    """Log A along x at y 20..30 (top 0.94 m), log B across it at x 60..70 (top 0.88 m), log C along x at
    y 60..70, free, ending at x 50, with a taller box D on the ground beyond its end (x 56..70)."""
    z = np.full((90, 140), GROUND)
    z[20:30, 10:130] = 0.94
    z[5:45, 60:70] = 0.88
    z[60:70, 10:50] = 0.94
    z[55:75, 56:70] = 0.85
    return z + np.random.default_rng(seed).normal(0, noise_m, z.shape)


def _rect(x, y):  # closing across a log lying along x: theta 90, the scan runs along x
    return [x, y, 90.0, 6.0, 14.0]


def test_a_log_with_another_across_it_is_covered_a_free_one_is_not():
    z = _scene(noise_m=0.002)
    rise = ridge_rise(z, np.array([_rect(30, 25), _rect(110, 25), _rect(30, 65)]), 150)
    assert abs(rise[0] - 0.06) < 0.01 and abs(rise[1] - 0.06) < 0.01  # B seen from both sides of it
    assert rise[2] < 0.01  # C ends at x 50: the box beyond its end lies on the ground, not on C
    assert covered(z, np.array([_rect(30, 25), _rect(30, 65)]), 150, 0.01).tolist() == [True, False]
    assert not covered(z, np.array([_rect(30, 25)]), 150, 0.0).any()  # 0: the check is off


def test_a_flying_pixel_or_a_hole_is_not_something_on_the_log():
    z = _scene()
    z[25, 40] = 0.80  # one flying pixel on A's ridge, before B
    z[24:27, 44:48] = 0.0  # a hole without a reading
    r = np.array([_rect(30, 25)])
    assert ridge_rise(z, r, 25) < 0.005  # the scan stops before B (x 60)
    assert ridge_rise(z, r, 25, persist=1) > 0.1  # without the persistence the pixel would count


def test_a_sloping_ridge_is_not_a_rise():
    z = np.full((60, 200), GROUND)
    x = np.arange(10, 190)
    z[20:30, 10:190] = 0.80 + 0.0009 * (x - 10)[None]  # a log tilted towards the camera: 0.9 mm per px
    assert ridge_rise(z, np.array([_rect(150, 25)]), 200) < 0.005
