"""label/pair.py units: pixel areas through fx and fy, and the outside-change share over read pixels.

Both failed before the fix (issue 17): areas were (z / fx)^2, and the outside share counted pixels that
``fill_unknown`` decided (no reading) over a denominator of read pixels.
"""

import numpy as np
import pytest

from autograsp.config import DiffParams, RefineParams
from autograsp.label.diff import pair_change
from autograsp.label.pair import MARGIN_M, mask_pair


def _pair(hole: bool = True):
    """A plane at 0.8 m (1.5 mm noise, 1 mm steps); a 60 x 60 px object 5 cm high removed; far from it the
    pile resettled 3 cm over 40 x 60 px, the after frame holding a hole there (pixels without a reading)."""
    rng = np.random.default_rng(0)
    q = lambda z: np.round(z / 1e-3).astype(np.float32) * np.float32(1e-3)  # noqa: E731
    before = 0.8 + rng.normal(0, 0.0015, (200, 300))
    after = 0.8 + rng.normal(0, 0.0015, (200, 300))
    before[60:120, 40:100] -= 0.05
    before[150:190, 200:260] -= 0.03
    before, after = q(before), q(after)
    if hole:
        after[162:178, 215:245] = 0
    return before, after


def test_outside_change_share_counts_read_pixels_over_read_pixels():
    before, after = _pair()
    diff = DiffParams()
    change = pair_change(before, after, diff)
    ch = change[0]
    assert (ch.grew & ~ch.valid).sum() > 50  # the hole's rim was filled as grown
    rm, st = mask_pair(before, after, diff, RefineParams(), 300.0, change=change)
    x0, y0, x1, y1 = rm.bbox
    m = int(round(MARGIN_M * 300.0 / float(np.median(before[before > 0]))))  # at the frame's median depth
    away = np.ones(before.shape, bool)
    away[max(y0 - m, 0) : y1 + m + 1, max(x0 - m, 0) : x1 + m + 1] = False
    read = ch.valid & away
    expect = ((ch.grew | ch.shrank) & read).sum() / read.sum()
    assert st["outside_change_share"] == pytest.approx(expect, rel=1e-9)


def test_areas_use_fx_and_fy():
    before, after = _pair(hole=False)
    rm, st = mask_pair(before, after, DiffParams(), RefineParams(), fx=300.0, fy=150.0)
    assert st["area_cm2"] == pytest.approx(rm.area_px * st["z_median_m"] ** 2 / (300.0 * 150.0) * 1e4)


def test_grown_region_equals_the_whole_frame_dilation():
    # the exclusion around a mask is dilated on a crop: same pixels as dilating the whole frame, also at borders
    import cv2

    from autograsp.label.pair import grown_region

    rng = np.random.default_rng(0)
    for _ in range(200):
        m = np.zeros((60, 80), bool)
        for _ in range(int(rng.integers(0, 3))):
            x0, y0 = rng.integers(0, 75), rng.integers(0, 55)
            m[y0 : y0 + rng.integers(1, 10), x0 : x0 + rng.integers(1, 10)] = True
        mx, my = int(rng.integers(0, 9)), int(rng.integers(0, 9))
        ker = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * mx + 1, 2 * my + 1))
        assert np.array_equal(cv2.dilate(m.astype(np.uint8), ker) > 0, grown_region(m, mx, my))
