"""The ridge scan (src/autograsp/scene/covered.py): something lying on the object a grasp is on, from the depth."""

import numpy as np

from autograsp.scene.covered import covered, ridge_rise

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


def _rise_one(v, fall_m=0.03, persist=3, window=9, stop=None):
    """The rule of one scan written out reading by reading: the reference is the median of the ``window``
    readings before (the centre's own reading before the start); the scan ends where a reading lies more than
    ``fall_m`` beyond its reference (or at reading ``stop``); a rise is the least of ``persist`` consecutive
    readings' rises."""
    best = 0.0
    for j in range(1, len(v) if stop is None else stop):
        ref = float(np.median(([v[0]] * window + list(v))[j : j + window]))
        if v[j] - ref > fall_m:
            break
        if j + persist <= len(v):
            best = max(best, min(ref - v[j + k] for k in range(persist)))
    return best


def _scan_pixels(rect, shape, max_len):
    """The pixels (rows, cols) a candidate's scan visits each way from its centre, nearest neighbour, up to
    ``max_len`` px or the frame's edge: the sampling written out."""
    x, y, th = rect[:3]
    u = np.array([np.cos(np.deg2rad(th + 90)), np.sin(np.deg2rad(th + 90))])
    t = np.arange(max_len + 1)
    for sign in (1, -1):
        xi, yi = np.round(x + sign * u[0] * t).astype(int), np.round(y + sign * u[1] * t).astype(int)
        inside = (xi >= 0) & (xi < shape[1]) & (yi >= 0) & (yi < shape[0])
        n = len(t) if inside.all() else int(np.argmin(inside))
        yield yi[:n], xi[:n]


def test_the_scan_of_every_candidate_follows_the_rule_reading_by_reading():
    rng = np.random.default_rng(3)
    z = _scene(noise_m=0.003, seed=3)
    z[rng.random(z.shape) < 0.05] = 0.0  # holes: skipped
    z[rng.random(z.shape) < 0.02] = np.nan  # no reading either
    rects = np.column_stack(
        [
            rng.uniform(-5, 145, 40),
            rng.uniform(-5, 95, 40),
            rng.uniform(-90, 90, 40),
            np.full(40, 6.0),
            np.full(40, 14.0),
        ]
    )
    got = ridge_rise(z, rects, 60)
    for i, rect in enumerate(rects):
        want = 0.0
        for yi, xi in _scan_pixels(rect, z.shape, 60):
            v = z[yi, xi]
            v = v[v > 0]
            want = max(want, _rise_one(v) if len(v) >= 2 else 0.0)
        assert abs(got[i] - want) < 1e-12, (i, got[i], want)
    assert (got > 0.03).sum() >= 3  # some of them meet log B or the box: the comparison compared rises


def test_a_scan_shorter_than_the_persistence_holds_no_rise():
    z = np.full((5, 5), 0.9)
    z[:, 3:] = 0.0  # two readings each way at most
    assert ridge_rise(z, np.array([[1.0, 2.0, 90.0, 2.0, 2.0]]), 10, persist=5).tolist() == [0.0]


def _rise_one_support(v, h, end_share=0.5, fall_m=0.03, persist=3, window=9):
    """:func:`_rise_one` with the support end written out: the scan also ends at the first reading from which
    ``persist`` heights in a row (NaN: unknown, never low) lie below ``end_share`` of the median of the first
    ``window`` known heights."""
    h0 = float(np.nanmedian(h[:window])) if np.isfinite(h[:window]).any() else np.nan
    stop = len(v)
    for j in range(len(v) - persist + 1):
        run = h[j : j + persist]
        if h0 > 0 and not np.isnan(run).any() and run.max() < end_share * h0:
            stop = j
            break
    return _rise_one(v, fall_m, persist, window, stop=stop)


def _tilted_table(shape=(120, 200), f=300.0, tilt_deg=25.0, z0=0.8):
    """Depth of a plane seen by a camera tilted by ``tilt_deg`` about x, and the backprojection helpers."""
    H, W = shape
    v, u = np.mgrid[0:H, 0:W].astype(float)
    ry = (v - H / 2) / f
    t = np.deg2rad(tilt_deg)
    # plane through (0, 0, z0) with normal (0, -cos t, -sin t) ... rotated: n . X = -z0 cos t
    n = np.array([0.0, -np.sin(t), -np.cos(t)])
    d = z0 * np.cos(t)
    z = d / -(n[1] * ry + n[2])  # depth where the ray (rx, ry, 1) z meets n . X + d = 0
    return z, n, d, f


def test_a_thin_object_ends_on_its_support_with_the_height_and_a_covered_log_stays_covered():
    from autograsp.scene.height import height_map

    z, n, d, f = _tilted_table()
    H, W = z.shape
    scene = z.copy()
    # a 12 mm-thin handle along x (rows 55..65, x 20..90), then the bare table, then a box 8 cm high (x 120..150)
    scene[55:65, 20:90] -= 0.012 / np.cos(np.deg2rad(25))
    scene[45:75, 120:150] -= 0.08 / np.cos(np.deg2rad(25))
    # a log 6 cm high along x (rows 90..100) with another one 6 cm higher still across it at x 100..110
    scene[90:100, 20:180] -= 0.06 / np.cos(np.deg2rad(25))
    scene[82:108, 100:110] -= 0.12 / np.cos(np.deg2rad(25))
    h = height_map(scene.astype(np.float32), f, f, W / 2, H / 2)
    r = np.array([[50.0, 60.0, 90.0, 6.0, 14.0], [60.0, 95.0, 90.0, 6.0, 14.0]])
    fall = ridge_rise(scene, r, 150)
    sup = ridge_rise(scene, r, 150, height=h)
    assert fall[0] > 0.04 and sup[0] < 0.005  # depth alone runs on to the box; the height stops at the handle's end
    assert fall[1] > 0.04 and sup[1] > 0.04  # the log with another across it is covered either way
    assert covered(scene, r, 150, 0.015, height=h).tolist() == [False, True]


def test_the_support_end_follows_the_rule_reading_by_reading():
    rng = np.random.default_rng(5)
    z = _scene(noise_m=0.002, seed=5)
    z[rng.random(z.shape) < 0.04] = 0.0
    h = np.where(z > 0, GROUND - z, np.nan)  # a camera straight above the ground
    h[rng.random(z.shape) < 0.02] = np.nan  # a reading whose height is unknown
    rects = np.column_stack(
        [rng.uniform(0, 140, 40), rng.uniform(0, 90, 40), rng.uniform(-90, 90, 40), np.full(40, 6.0), np.full(40, 14.0)]
    )
    got = ridge_rise(z, rects, 60, height=h)
    for i, rect in enumerate(rects):
        want = 0.0
        for yi, xi in _scan_pixels(rect, z.shape, 60):
            v, hv = z[yi, xi], h[yi, xi]
            keep = v > 0
            if keep.sum() >= 2:
                want = max(want, _rise_one_support(v[keep], hv[keep]))
        assert abs(got[i] - want) < 1e-12, (i, got[i], want)
    assert (got > 0.03).sum() >= 3 and (got < ridge_rise(z, rects, 60) - 0.03).any()  # rises, and ends that hid some
