"""A bumped camera: rejected as camera_moved by registration; the default sensor-agnostic params keep the clean
pairs of every simulated sensor profile."""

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
        write_png(
            seq / "depth" / f.name,
            cv2.warpAffine(d, M, (w, h), flags=cv2.INTER_NEAREST, borderMode=cv2.BORDER_REPLICATE),
        )


@pytest.mark.slow
def test_small_bump_rejected_as_camera_moved(sim_raw, tmp_path):
    raw = tmp_path / "raw"
    shutil.copytree(sim_raw / "train", raw / "train")
    _bump(raw / "train/pile00", 2, 2.0, -1.5)
    frames = scan_recordings(raw).frames
    pairs = compute_masks(frames, raw, P.diff, P.refine, tmp_path / "m", workers=1)
    _, spines = compute_grasps(pairs, frames, raw, P.grasps, workers=1)
    qa = qa_reasons(pairs, spines, P.qa).set_index("pair_id")
    pairs = pairs.set_index("pair_id")
    bumped = "train/pile00/0001"  # frames 1 -> 2: the camera moved in between
    assert pairs.loc[bumped, "motion_px"] == pytest.approx(np.hypot(2.0, 1.5), abs=0.5)
    assert "camera_moved" in qa.loc[bumped, "reasons"]
    others = qa.drop(bumped)
    assert not others["reasons"].str.contains("camera_moved").any(), others
    assert not pairs["motion_corrected"].any()
    # the next pair (both frames bumped): registration finds no motion
    assert pairs.loc["train/pile00/0002", "motion_px"] < 0.3
