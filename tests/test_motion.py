"""Camera motion by registration (label/motion.py): known shifts and rotations are recovered and undone."""

import cv2
import numpy as np
import pytest

from autograsp.config import D435Params, RGBDriftParams
from autograsp.io.camera import Camera
from autograsp.label.motion import Motion, Pyramid, estimate_motion_pyramid, pyramid_levels, warp_to
from autograsp.sim.camera import SimCamera, look_at
from autograsp.sim.scene import LogPile, LogSpec
from autograsp.sim.sensor import apply_d435, drift_rgb

H, W = 240, 320


def estimate_motion(rgb_a, rgb_b, d_a, d_b, exclude):
    """The registration as the masks stage runs it (label/pair.py register_pair): coarse to fine, every level."""
    levels = pyramid_levels(rgb_a.shape[1])
    return estimate_motion_pyramid(
        Pyramid(rgb_a, rgb_b, d_a, d_b),
        exclude,
        levels=levels,
        iterations=(30, 20, 10)[-len(levels) :],
        grow_px=10 if exclude is not None else 0,
    )


def textured_pair(motion: Motion, seed=0):
    """Frame a cut from a bigger textured canvas and frame b = the same canvas seen after ``motion``
    (so frame b has real content everywhere, as a moved camera would)."""
    rng = np.random.default_rng(seed)
    pad = 40
    canvas = cv2.GaussianBlur(rng.random((H + 2 * pad, W + 2 * pad)).astype(np.float32), (0, 0), 2.5)
    canvas = (canvas - canvas.min()) / (canvas.max() - canvas.min())
    rgb_c = (np.stack([canvas, 0.8 * canvas, 0.5 * canvas + 0.2], 2) * 255).astype(np.uint8)
    depth_c = (1.0 + 0.03 * canvas).astype(np.float32)
    off = np.array([[1, 0, pad], [0, 1, pad], [0, 0, 1]], np.float64)  # frame pixel -> canvas pixel
    A = np.vstack([motion.matrix(W, H), [0, 0, 1]])  # frame a pixel -> frame b pixel
    a_map, b_map = off[:2], (off @ np.linalg.inv(A))[:2]  # b(y) = a(A^-1 y)

    def cut(img, M):
        return cv2.warpAffine(img, M, (W, H), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP)

    return cut(rgb_c, a_map), cut(rgb_c, b_map), cut(depth_c, a_map), cut(depth_c, b_map)


@pytest.mark.parametrize("true", [Motion(3.4, -2.6, 0.0, 1), Motion(-7.25, 4.5, 0.7, 1), Motion(0.0, 0.0, -1.2, 1)])
def test_registration_recovers_a_known_motion_on_a_textured_image(true):
    rgb_a, rgb_b, d_a, d_b = textured_pair(true)
    m = estimate_motion(rgb_a, rgb_b, d_a, d_b, None)
    assert abs(m.dx_px - true.dx_px) < 0.5 and abs(m.dy_px - true.dy_px) < 0.5
    assert abs(m.rot_deg - true.rot_deg) < 0.1
    assert m.score > 0.9
    back = warp_to(rgb_b, m).astype(float)
    inner = (slice(20, -20), slice(20, -20))
    err_before = np.abs(rgb_b.astype(float) - rgb_a)[inner].mean()
    assert np.abs(back - rgb_a)[inner].mean() < 0.2 * err_before


def test_no_motion_is_measured_as_none_despite_a_changed_region():
    rgb_a, _, d_a, _ = textured_pair(Motion(0, 0, 0, 1))
    rgb_b, d_b = rgb_a.copy(), d_a.copy()
    change = np.zeros((H, W), bool)
    change[60:140, 100:180] = True
    rgb_b[change] = 255 - rgb_b[change]  # something removed there
    d_b[change] += 0.05
    m = estimate_motion(rgb_a, rgb_b, d_a, d_b, change)
    assert m.shift_px < 0.1 and abs(m.rot_deg) < 0.05


def test_warp_to_follows_the_convention():
    m = Motion(5.0, -3.0, 0.0, 1.0)
    img = np.zeros((H, W), np.uint8)
    img[100, 200] = 255  # frame b: a point at x' = (200, 100)
    out = warp_to(img, m, cv2.INTER_NEAREST)
    ys, xs = np.nonzero(out)
    assert (xs[0], ys[0]) == (195, 103)  # it came from x = x' - shift in frame a
    assert m.max_displacement_px(W, H) == pytest.approx(np.hypot(5, 3))


@pytest.mark.slow
def test_registration_on_a_simulated_removal_with_a_bumped_camera():
    """A pybullet pile, one log removed, the camera rolled and its principal point shifted: exactly a
    rotation about the image centre and a shift (fx = fy), through the d435 sensor and colour drift."""
    rng = np.random.default_rng(5)
    specs = [LogSpec(i + 1, 0.03, 0.028, 0.3) for i in range(5)]
    pile = LogPile(specs, rng, spread_m=0.1, texture_rng=np.random.default_rng(6))
    try:
        fx = 307.5
        T = look_at((0.0, -0.1, 0.9), (0, 0, 0))
        cam_a = SimCamera(Camera(W, H, fx, fx, (W - 1) / 2, (H - 1) / 2), T)
        rgb_a, z_a, ids_a = pile.render(cam_a)
        lid = max(pile.present, key=lambda i: (ids_a == i).sum())
        pile.remove(lid)
        roll, dx, dy = 1.5, 4.3, -2.8
        t = np.deg2rad(roll)
        Rz = np.array([[np.cos(t), -np.sin(t), 0], [np.sin(t), np.cos(t), 0], [0, 0, 1]])
        T_b = T.copy()
        T_b[:3, :3] = T[:3, :3] @ Rz
        cam_b = SimCamera(Camera(W, H, fx, fx, (W - 1) / 2 + dx, (H - 1) / 2 + dy), T_b)
        rgb_b, z_b, _ = pile.render(cam_b)
    finally:
        pile.close()
    p = D435Params()

    def sense(rgb, z, s):
        return (
            drift_rgb(rgb, RGBDriftParams(), np.random.default_rng(s)),
            np.round(apply_d435(z, rgb, fx, p, np.random.default_rng(s + 1)) / 1e-3) * 1e-3,
        )

    rgb_a, d_a = sense(rgb_a, z_a, 10)
    rgb_b, d_b = sense(rgb_b, z_b, 20)
    m = estimate_motion(rgb_a, rgb_b, d_a, d_b, ids_a == lid)
    # rolling the camera by +roll turns the image by -roll about the principal point
    assert abs(m.dx_px - dx) < 0.5 and abs(m.dy_px - dy) < 0.5, m
    assert abs(m.rot_deg + roll) < 0.15, m
    # warping frame b back lines its depth up with frame a away from the removed log
    back = warp_to(d_b, m, cv2.INTER_NEAREST)
    keep = (back > 0) & (d_a > 0) & ~cv2.dilate((ids_a == lid).astype(np.uint8), np.ones((15, 15))).astype(bool)
    keep[:15], keep[-15:], keep[:, :15], keep[:, -15:] = False, False, False, False
    after_warp, before_warp = np.abs(back - d_a)[keep], np.abs(d_b - d_a)[keep]
    # (the sensor noise alone is about 4 mm per frame at fx = 307.5: count the 2 cm misfits, edges)
    assert np.mean(after_warp > 0.02) < 0.02 and np.mean(before_warp > 0.02) > 3 * np.mean(after_warp > 0.02)
