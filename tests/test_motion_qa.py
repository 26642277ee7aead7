"""A bumped camera: rejected as camera_moved by registration, or warped back and labelled with motion.correct;
the default sensor-agnostic params keep the clean pairs of every simulated sensor profile."""

from __future__ import annotations

import shutil

import cv2
import numpy as np
import pytest

from autograsp.config import Params
from autograsp.io.images import read_depth_raw, read_rgb, write_png, write_rgb
from autograsp.io.recording import scan_recordings
from autograsp.label.batch import compute_grasps, compute_masks
from autograsp.qa import qa_reasons

P = Params()


def _bump(seq, from_frame: int, dx: float, dy: float) -> None:
    """Shift frames >= from_frame of a recording by (dx, dy) px, as a bumped tripod does (and stays)."""
    M = np.float32([[1, 0, dx], [0, 1, dy]])
    for f in sorted((seq / "rgb").iterdir()):
        k = int(f.stem)
        if k < from_frame:
            continue
        rgb = read_rgb(f)
        h, w = rgb.shape[:2]
        write_rgb(f, cv2.warpAffine(rgb, M, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE))
        d = read_depth_raw(seq / "depth" / f.name)
        write_png(seq / "depth" / f.name, cv2.warpAffine(d, M, (w, h), flags=cv2.INTER_NEAREST,
                                                          borderMode=cv2.BORDER_REPLICATE))


@pytest.mark.slow
def test_small_bump_rejected_without_correction_and_labelled_with_it(sim_raw, tmp_path):
    raw = tmp_path / "raw"
    shutil.copytree(sim_raw / "train", raw / "train")
    _bump(raw / "train/pile00", 2, 2.0, -1.5)
    frames = scan_recordings(raw).frames
    results = {}
    for correct in (False, True):
        params = P.motion.replace(correct=correct)
        pairs = compute_masks(frames, raw, P.diff, P.refine, params, tmp_path / f"m{correct}", workers=1)
        _, spines = compute_grasps(pairs, frames, raw, P.grasps, workers=1)
        qa = qa_reasons(pairs, spines, P.qa).set_index("pair_id")
        results[correct] = (pairs.set_index("pair_id"), qa)
    pairs, qa = results[False]
    bumped = "train/pile00/0001"  # frames 1 -> 2: the camera moved in between
    assert pairs.loc[bumped, "motion_px"] == pytest.approx(np.hypot(2.0, 1.5), abs=0.5)
    assert "camera_moved" in qa.loc[bumped, "reasons"]
    others = qa.drop(bumped)
    assert not others["reasons"].str.contains("camera_moved").any(), others
    pairs_c, qa_c = results[True]
    assert bool(pairs_c.loc[bumped, "motion_corrected"])
    assert qa_c.loc[bumped, "keep"], qa_c.loc[bumped, "reasons"]
    clean_iou = pairs_c.drop(bumped)["truth_iou"].median()
    assert pairs_c.loc[bumped, "truth_iou"] > 0.9 * clean_iou
    # the next pair (both frames bumped) needs no correction: registration finds no motion
    assert pairs_c.loc["train/pile00/0002", "motion_px"] < 0.3
