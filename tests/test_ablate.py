"""grasps.ablate: each swap replaces exactly its part of the auto labels with the truth (synthetic logs)."""

import cv2
import numpy as np
import pandas as pd
import pytest

from autograsp.core import rect as R
from autograsp.label.ablate import ablate_grasps, ablate_rects, truth_keep


def _log(angle_deg=30.0, length=120.0, c=(100.0, 80.0), r0=0.02, r1=0.01, z0=1.0, z1=1.0):
    d = np.array([np.cos(np.radians(angle_deg)), np.sin(np.radians(angle_deg))])
    p0, p1 = np.array(c) - d * length / 2, np.array(c) + d * length / 2
    return dict(
        u0_px=p0[0],
        v0_px=p0[1],
        u1_px=p1[0],
        v1_px=p1[1],
        z0_cam_m=z0,
        z1_cam_m=z1,
        radius0_m=r0,
        radius1_m=r1,
        axis_angle_deg=angle_deg,
        log_id=7,
    )


def _mask(log, width_px=20):
    m = np.zeros((160, 200), np.uint8)
    cv2.line(m, (round(log["u0_px"]), round(log["v0_px"])), (round(log["u1_px"]), round(log["v1_px"])), 1, width_px)
    return m


def test_axis_swaps_angle_and_centres_onto_the_true_axis():
    log = _log(30.0)
    mask = _mask(log)
    # auto: a spine 12 degrees off and 3 px beside the axis
    d = np.array([np.cos(np.radians(30)), np.sin(np.radians(30))])
    n = np.array([-d[1], d[0]])
    cs = np.array([100.0, 80.0]) + np.linspace(-30, 30, 5)[:, None] * d + 3 * n
    auto = np.column_stack([cs, np.full(5, R.normal_angle(42.0)), np.full(5, 12.0), np.full(5, 30.0)])
    out = ablate_rects(auto, "axis", mask, log, None, 1000.0, 0.3, 10)
    assert len(out) == 5
    np.testing.assert_allclose(out[:, 2], R.normal_angle(30.0))
    dist = np.abs((out[:, :2] - [log["u0_px"], log["v0_px"]]) @ n)
    assert dist.max() < 1e-6
    np.testing.assert_allclose(out[:, 3], 12.0)  # w untouched
    np.testing.assert_allclose(out[:, 4], 20 * 1.3, atol=2.0)  # the chord across a 20 px line


def test_opening_is_the_true_tapered_diameter():
    log = _log(0.0, r0=0.02, r1=0.01, z0=1.0, z1=1.0)
    mask = _mask(log)
    x0 = log["u0_px"]
    auto = np.array(
        [[x0, 80.0, -90.0, 12.0, 99.0], [x0 + 60, 80.0, -90.0, 12.0, 99.0], [x0 + 120, 80.0, -90.0, 12.0, 99.0]]
    )
    out = ablate_rects(auto, "opening", mask, log, None, 500.0, 0.3, 10)
    # 2 r fx / z x 1.3 with r 0.02 -> 0.015 -> 0.01 along the axis
    np.testing.assert_allclose(out[:, 4], [2 * 0.02 * 500 * 1.3, 2 * 0.015 * 500 * 1.3, 2 * 0.01 * 500 * 1.3])
    np.testing.assert_allclose(out[:, :4], auto[:, :4])


def test_centres_follow_the_visible_part_of_the_true_axis():
    log = _log(0.0)
    mask = _mask(log)
    seg = np.where(mask > 0, 7, 0).astype(np.uint16)
    seg[:, :100] = np.where(seg[:, :100] == 7, 3, seg[:, :100])  # the left half lies under log 3
    auto = np.column_stack(
        [np.linspace(60, 140, 4), np.full(4, 80.0), np.full(4, -90.0), np.full(4, 12.0), np.full(4, 26.0)]
    )
    out = ablate_rects(auto, "centres", mask, log, seg, 1000.0, 0.3, 10)
    assert len(out) == 10
    assert out[:, 0].min() > 100 and out[:, 0].max() < log["u1_px"]
    np.testing.assert_allclose(out[:, 2], -90.0)
    np.testing.assert_allclose(out[:, 4], 20 * 1.3, atol=2.0)


def test_unknown_and_untouched():
    log = _log()
    auto = np.array([[100.0, 80.0, 0.0, 12.0, 30.0]])
    for what in ("none", "qa"):
        np.testing.assert_array_equal(ablate_rects(auto, what, _mask(log), log, None, 1000.0, 0.3, 10), auto)
    with pytest.raises(ValueError, match="unknown"):
        ablate_rects(auto, "spine", _mask(log), log, None, 1000.0, 0.3, 10)


def test_truth_keep_is_the_true_clean_set():
    qa = pd.DataFrame(dict(pair_id=list("abcd"), keep=[True, True, False, True], reasons=["", "", "x", ""]))
    pairs = pd.DataFrame(
        dict(
            pair_id=list("abcd"),
            truth_removed=[1, 2, 1, 1],
            truth_fault=["none", "two_removed", "none", "none"],
            truth_iou=[0.9, 0.8, 0.95, 0.5],
        )
    )
    out = truth_keep(qa, pairs, 0.7)
    assert out["keep"].tolist() == [True, False, True, False]
    assert out["reasons"].tolist() == ["", "truth", "", "truth"]
    with pytest.raises(ValueError, match="needs simulation truth"):
        truth_keep(qa, pairs.assign(truth_removed=-1), 0.7)


def test_a_recording_without_truth_is_refused_with_the_pair_named():
    rects = R.to_frame(np.array([[10.0, 10.0, 0.0, 5.0, 5.0]]), pair_id="real/s/0000")
    pairs = pd.DataFrame(
        dict(pair_id=["real/s/0000"], split=["real"], sequence=["s"], frame_before=[0], mask_path=["m.png"])
    )
    frames = pd.DataFrame(dict(split=["real"], sequence=["s"], frame=[0], seg_path=[""], objects_path=[""], fx=[600.0]))
    with pytest.raises(ValueError, match="real/s/0000.*needs simulation truth"):
        ablate_grasps(rects, pairs, frames, ".", "axis", 0.3, 10)
