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


def _rise_one(v, fall_m=0.03, persist=3, window=9):
    """The rule of one scan written out reading by reading: the reference is the median of the ``window``
    readings before (the centre's own reading before the start); the scan ends where a reading lies more than
    ``fall_m`` beyond its reference; a rise is the least of ``persist`` consecutive readings' rises."""
    best = 0.0
    for j in range(1, len(v)):
        ref = float(np.median(([v[0]] * window + list(v))[j:j + window]))
        if v[j] - ref > fall_m:
            break
        if j + persist <= len(v):
            best = max(best, min(ref - v[j + k] for k in range(persist)))
    return best


def test_the_scan_of_every_candidate_follows_the_rule_reading_by_reading():
    rng = np.random.default_rng(3)
    z = _scene(noise_m=0.003, seed=3)
    z[rng.random(z.shape) < 0.05] = 0.0     # holes: skipped
    z[rng.random(z.shape) < 0.02] = np.nan  # no reading either
    rects = np.column_stack([rng.uniform(-5, 145, 40), rng.uniform(-5, 95, 40), rng.uniform(-90, 90, 40),
                             np.full(40, 6.0), np.full(40, 14.0)])
    got = ridge_rise(z, rects, 60)
    t = np.arange(61)
    for i, (x, y, th, _, _) in enumerate(rects):
        u = np.array([np.cos(np.deg2rad(th + 90)), np.sin(np.deg2rad(th + 90))])
        want = 0.0
        for sign in (1, -1):
            xi, yi = np.round(x + sign * u[0] * t).astype(int), np.round(y + sign * u[1] * t).astype(int)
            inside = (xi >= 0) & (xi < z.shape[1]) & (yi >= 0) & (yi < z.shape[0])
            n = len(t) if inside.all() else int(np.argmin(inside))
            v = z[yi[:n], xi[:n]]
            v = v[v > 0]
            want = max(want, _rise_one(v) if len(v) >= 2 else 0.0)
        assert abs(got[i] - want) < 1e-12, (i, got[i], want)
    assert (got > 0.03).sum() >= 3  # some of them meet log B or the box: the comparison compared rises


def test_a_scan_shorter_than_the_persistence_holds_no_rise():
    z = np.full((5, 5), 0.9)
    z[:, 3:] = 0.0  # two readings each way at most
    assert ridge_rise(z, np.array([[1.0, 2.0, 90.0, 2.0, 2.0]]), 10, persist=5).tolist() == [0.0]
