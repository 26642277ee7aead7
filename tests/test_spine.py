"""label/spine.py: the skeleton thinned at a reduced scale maps back to full-resolution pixels per axis."""

import cv2
import numpy as np
import pytest

from autograsp.label.spine import fit_spine


@pytest.mark.parametrize("crop_h", [38, 46, 54, 62, 70])
def test_reduced_scale_maps_y_by_the_y_scale(crop_h):
    """A crop 204 px wide and ``crop_h`` tall thinned at 0.25 is 51 x round(crop_h / 4) px: the x scale is
    exactly 4 but the y scale 3.8 .. 3.9. A horizontal bar covering small rows r-1 .. r+1 thins to row r,
    whose full-resolution row is the bar's centre; mapped with the x scale it lands 1.5 px below it."""
    small_h = cv2.resize(np.zeros((crop_h, 204), np.uint8), None, fx=0.25, fy=0.25, interpolation=cv2.INTER_AREA).shape[
        0
    ]
    sy = crop_h / small_h
    assert sy < 3.95  # the case the test is about: the two scales differ
    r = small_h - 3
    y_lo, y_hi = int(np.ceil((r - 1) * sy)), int(np.floor((r + 2) * sy)) - 1
    mask = np.zeros((crop_h, 240), np.uint8)
    mask[y_lo : y_hi + 1, 12:212] = 1
    sp = fit_spine(mask, bbox=(12, 2, 211, crop_h - 3), scale=0.25)  # crop: rows 0 .. crop_h - 1, x 10 .. 213
    centre = (y_lo + y_hi) / 2
    assert abs(sp.p0[1] - centre) < 0.5 and abs(sp.p1[1] - centre) < 0.5, (sp.p0, sp.p1, centre)
    full = fit_spine(mask, bbox=(12, 2, 211, crop_h - 3), scale=1.0)
    assert abs(full.p0[1] - centre) < 0.5  # full resolution agrees
