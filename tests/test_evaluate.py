import numpy as np
import pandas as pd
import pytest

from autograsp import rect as R
from autograsp.validity import apparent_diameter_px, grasp_validity


def _scene():
    """Two horizontal logs: id 1 free (rows 100-139, axis along x), id 2 covered (rows 300-339)."""
    seg = np.zeros((480, 640), np.uint16)
    seg[100:140, 100:500] = 1
    seg[300:340, 100:500] = 2
    fx = 600.0
    rows = []
    for lid, v, free in ((1, 119.5, True), (2, 319.5, False)):
        # radius 0.0333 m at z = 1 m -> 40 px apparent diameter
        rows.append(dict(frame=0, log_id=lid, u0_px=100.0, v0_px=v, u1_px=500.0, v1_px=v, z0_cam_m=1.0,
                         z1_cam_m=1.0, radius0_m=40 / 2 / fx, radius1_m=40 / 2 / fx, axis_angle_deg=0.0, free=free))
    return seg, pd.DataFrame(rows), fx


def test_each_validity_rule():
    seg, obj, fx = _scene()
    assert apparent_diameter_px(obj.iloc[0], 300, 120, fx) == pytest.approx(40)
    cands = [
        [300, 120, 90, 10, 50],  # valid: closing axis vertical = the log's normal, opening 1.25 d
        [300, 220, 90, 10, 50],  # off any log
        [300, 320, 90, 10, 50],  # on the covered log
        [300, 120, 60, 10, 50],  # 30 degrees off the normal
        [300, 120, -90, 10, 30],  # 0.75 d: too small (and -90 is the same axis as 90)
        [300, 120, 85, 10, 80],  # 2 d: too big
        [300, 120, -75, 10, 44],  # 15 degrees off across the wrap: valid
    ]
    v = grasp_validity(cands, seg, obj, fx, max_angle_deg=20, min_open=0.9, max_open=1.8)
    assert list(v["fail"]) == ["", "off_log", "log_covered", "angle", "too_small", "too_big", ""]
    assert list(v["valid"]) == [True, False, False, False, False, False, True]
    assert v.loc[3, "angle_err_deg"] == pytest.approx(30)
    assert v.loc[5, "open_ratio"] == pytest.approx(2.0)


def test_rect_metric_known_iou_and_angles():
    ref = np.array([[100, 100, 0, 20, 40]])
    # shifted by 20 px along h: IoU = 20*20 / (2*800 - 400) = 1/3 > 0.25, same angle -> match
    assert R.rect_matches([[120, 100, 0, 20, 40]], ref)[0]
    # shifted by 28 px: IoU = 12*20 / (1600 - 240) = 0.176 -> no match
    assert R.rotated_iou([128, 100, 0, 20, 40], ref[0]) == pytest.approx(240 / 1360)
    assert not R.rect_matches([[128, 100, 0, 20, 40]], ref)[0]
    # same box, 29 vs 31 degrees apart
    assert R.rect_matches([[100, 100, 29, 20, 40]], ref)[0]
    assert not R.rect_matches([[100, 100, 31, 20, 40]], ref)[0]
    # wrap at +-90: 88 and -88 are 4 degrees apart
    ref2 = np.array([[100, 100, 88, 20, 40]])
    assert R.rect_matches([[100, 100, -88, 20, 40]], ref2)[0]


def test_summarise_counts_top1_per_image():
    from autograsp.evaluate import summarise

    scored = pd.DataFrame(dict(frame_key=["a", "a", "b"], rank=[0, 1, 0], valid=[True, False, True],
                               match=[True, False, False], fail=["", "angle", ""]))
    m = summarise(scored, n_images=3, label_source="auto")
    assert m["valid_rate"] == pytest.approx(2 / 3)
    assert m["rect_precision"] == pytest.approx(1 / 3)
    assert m["rect_top1_accuracy"] == pytest.approx(1 / 3)  # image c has no candidate: a miss
    assert m["images_without_candidates"] == 1 and m["fail_angle"] == pytest.approx(1 / 3)
