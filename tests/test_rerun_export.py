"""`autograsp export rerun` (src/autograsp/report/rerun_export.py): the .rrd of a small recording, read back with the
Rerun SDK's own reader, holds per frame the layers the labelling made, in the units of camera.json; without the
viz extra the command says what to install and exits 2."""

from __future__ import annotations

import sys

import cv2
import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from autograsp.core import rect as R
from autograsp.cli import app
from autograsp.scene.grasp3d import grasp_3d
from autograsp.io.camera import read_camera
from autograsp.io.images import BadInput, read_depth
from autograsp.report.rerun_export import COLOURS, INSTALL_HINT, select_sequences
from conftest import REPO
from test_real_flow import TRAIN_LOGS, write_real_like


def _rerun():
    return pytest.importorskip("rerun", reason="rerun-sdk (the viz extra: pip install -e '.[viz]') is not installed")


def _packed(colour) -> int:
    """An RGB colour as rerun stores it: 0xRRGGBBAA."""
    r, g, b = colour
    return (r << 24) | (g << 16) | (b << 8) | 0xFF


class _Detector:
    """A stand-in detector: one grasp at the frame's centre on every frame."""

    def __init__(self):
        self.calls = 0

    def predict(self, rgb, depth, camera):
        self.calls += 1
        h, w = rgb.shape[:2]
        return [dict(x=w / 2, y=h / 2, theta=30.0, w=8.0, h=20.0, score=0.75)]


@pytest.mark.slow  # labelling and rerun's first import: seconds
def test_the_rrd_of_a_labelled_recording_reads_back_frame_by_frame(tmp_path):
    _rerun()
    from autograsp.config import load_params
    from autograsp.io.recording import scan_recordings
    from autograsp.label.chain import label_recording
    from autograsp.report.rerun_export import Tables, export_rerun, read_rrd

    seq = tmp_path / "rec" / "train" / "bench01"
    write_real_like(seq, TRAIN_LOGS, 1)
    frames = scan_recordings(tmp_path / "rec", root=tmp_path).frames
    lab = label_recording(frames, tmp_path, load_params(REPO / "params.yaml"), tmp_path / "masks")
    qa = lab.qa.copy()
    qa.loc[1, ["keep", "reasons"]] = [False, "hand_reject"]  # one rejected pair, whatever QA said
    manual = pd.DataFrame([dict(split="train", sequence="bench01", frame=2, x=60.0, y=70.0, theta=10.0, w=8.0, h=18.0)])
    det = _Detector()
    res = export_rerun(Tables(frames, lab.pairs, lab.grasps, qa, manual), tmp_path, tmp_path / "x.rrd", detector=det)
    n_frames = len(TRAIN_LOGS) + 1
    assert (res["recordings"], res["frames"], res["manual"], det.calls) == (1, n_frames, 1, n_frames)
    assert res["auto"] == len(lab.grasps) > 0 and res["bytes"] == (tmp_path / "x.rrd").stat().st_size

    got = read_rrd(tmp_path / "x.rrd")
    base = "train/bench01"
    every, pairs = set(range(n_frames)), set(range(n_frames - 1))
    labelled = set(lab.grasps["frame"])

    def frames_with(entity, component):
        return {f for f, row in got[f"{base}/{entity}"].items() if component in row}

    # the expected entities per frame: a layer a frame lacks is cleared there, never left from the frame before
    assert frames_with("camera/rgb", "EncodedImage:blob") == every
    assert frames_with("camera/depth", "DepthImage:buffer") == every
    for layer in ("mask", "change"):
        assert frames_with(f"camera/{layer}", "SegmentationImage:buffer") == pairs
        assert frames_with(f"camera/{layer}", "Clear:is_recursive") == every - pairs
    assert frames_with("qa", "TextLog:text") == pairs
    assert frames_with("camera/auto", "LineStrips2D:strips") == labelled
    assert frames_with("camera/auto", "Clear:is_recursive") == every - labelled
    assert frames_with("grasps/auto", "Boxes3D:centers") == labelled
    assert frames_with("camera/manual", "LineStrips2D:strips") == {2}
    assert frames_with("camera/detector", "LineStrips2D:strips") == every
    assert frames_with("grasps/detector", "Boxes3D:centers") == every

    # the pinhole's intrinsics and the depth's metres are camera.json's
    cam = read_camera(seq / "camera.json")
    pin = got[f"{base}/camera"][None]
    np.testing.assert_allclose(np.reshape(pin["Pinhole:image_from_camera"][0], (3, 3)).T, cam.K(), rtol=1e-6)
    assert pin["Pinhole:resolution"][0] == [cam.width, cam.height]
    verdict, reasons = dict(zip(qa["pair_id"], qa["keep"])), dict(zip(qa["pair_id"], qa["reasons"]))
    assert "rejected: hand_reject" in got[f"{base}/camera/auto"][1]["LineStrips2D:labels"]
    for k in sorted(every):
        d = got[f"{base}/camera/depth"][k]
        fmt = d["DepthImage:format"][0]
        assert (fmt["width"], fmt["height"]) == (cam.width, cam.height)
        units = np.frombuffer(bytes(d["DepthImage:buffer"][0]), np.uint16).reshape(cam.height, cam.width)
        want = read_depth(seq / "depth" / f"{k:04d}.png", cam.depth_scale_m, cam.depth_offset_m)
        np.testing.assert_allclose(units / d["DepthImage:meter"][0], want, rtol=1e-6, atol=1e-9)
        assert (
            bytes(got[f"{base}/camera/rgb"][k]["EncodedImage:blob"][0]) == (seq / "rgb" / f"{k:04d}.png").read_bytes()
        )
        if k in pairs:  # the mask of the removal after frame k, class 1 where the mask PNG is set
            m = got[f"{base}/camera/mask"][k]
            seg = np.frombuffer(bytes(m["SegmentationImage:buffer"][0]), np.uint8).reshape(cam.height, cam.width)
            png = cv2.imread(str(tmp_path / lab.pairs.loc[k, "mask_path"]), cv2.IMREAD_GRAYSCALE)
            np.testing.assert_array_equal(seg, (png > 0).astype(np.uint8))
            text = got[f"{base}/qa"][k]["TextLog:text"][0]
            assert text.startswith(f"{base}/{k:04d}: " + ("kept" if verdict[f"{base}/{k:04d}"] else "rejected"))
        if k not in labelled:
            continue
        # the rectangle corners are rect.corners of the frame's labels, coloured by their source pair's verdict
        g = lab.grasps[lab.grasps["frame"] == k]
        rects = R.from_frame(g)
        a = got[f"{base}/camera/auto"][k]
        strips = np.asarray(a["LineStrips2D:strips"], float)
        assert strips.shape == (len(g), 5, 2)
        np.testing.assert_allclose(strips[:, :4], R.to_corners(rects), atol=1e-4)
        np.testing.assert_array_equal(strips[:, 4], strips[:, 0])  # closed
        want_c = [_packed(COLOURS["kept" if verdict[p] else "rejected"]) for p in g["pair_id"]]
        assert a["LineStrips2D:colors"] == want_c
        assert a["LineStrips2D:labels"] == ["kept" if verdict[p] else f"rejected: {reasons[p]}" for p in g["pair_id"]]
        # the 3-D grasps: grasp3d's centres in the camera frame, opening along the closing axis
        centres = np.asarray(got[f"{base}/grasps/auto"][k]["Boxes3D:centers"])
        half = np.asarray(got[f"{base}/grasps/auto"][k]["Boxes3D:half_sizes"])
        three = [grasp_3d(r, want, cam) for r in rects]
        np.testing.assert_allclose(centres, [t["center_m"] for t in three if t], atol=1e-6)
        np.testing.assert_allclose(half[:, 0], [t["opening_m"] / 2 for t in three if t], rtol=1e-5)
    # the same inputs give the same content (rerun's row ids, so the bytes, differ: `make rrd`, not a DVC stage)
    export_rerun(Tables(frames, lab.pairs, lab.grasps, qa, manual), tmp_path, tmp_path / "y.rrd", detector=det)
    assert read_rrd(tmp_path / "y.rrd") == got
    m = got[f"{base}/camera/manual"][2]
    np.testing.assert_allclose(
        np.asarray(m["LineStrips2D:strips"])[:, :4], R.to_corners(R.from_frame(manual)), atol=1e-4
    )


def test_without_the_extra_the_command_says_what_to_install_and_exits_2(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "rerun", None)  # `import rerun` raises ImportError, as where it is absent
    res = CliRunner().invoke(app, ["export", "rerun", "--out", str(tmp_path / "x.rrd"), "--data", str(tmp_path)])
    assert res.exit_code == 2, res.output
    assert INSTALL_HINT in res.output and "pip install 'autograsp[viz]'" in res.output
    assert not (tmp_path / "x.rrd").exists()


def test_sequences_are_chosen_by_split_and_name_or_name_and_an_unknown_one_is_named():
    frames = pd.DataFrame(dict(split=["train", "train", "test", "test"], sequence=["a", "a", "a", "b"]))
    assert select_sequences(frames) == [("train", "a"), ("test", "a"), ("test", "b")]
    assert select_sequences(frames, ["a"]) == [("train", "a"), ("test", "a")]
    assert select_sequences(frames, ["test/b", "test/a"]) == [("test", "b"), ("test", "a")]
    with pytest.raises(BadInput, match=r"'c'.*train/a, test/a, test/b"):
        select_sequences(frames, ["c"])


@pytest.mark.slow  # rerun's first import: seconds
def test_the_command_refuses_bad_input_with_exit_2_and_leaves_out_as_it_was(tmp_path):
    _rerun()
    from autograsp.io import schemas
    from autograsp.io.recording import scan_recordings
    from autograsp.io.tables import write_table

    def run(*a):
        return CliRunner().invoke(
            app,
            [
                "export",
                "rerun",
                *a,
                "--data",
                str(tmp_path / "data"),
                "--root",
                str(tmp_path),
            ],
        )

    res = run("--out", str(tmp_path / "x.png"))
    assert res.exit_code == 2 and ".rrd" in res.output
    res = run("--out", str(tmp_path / "x.rrd"))
    assert res.exit_code == 2 and "frames.parquet" in res.output and not (tmp_path / "x.rrd").exists()
    # a frame whose RGB is gone, after the first frames were written: exit 2 naming it, OUT untouched
    seq = tmp_path / "rec" / "train" / "bench01"
    write_real_like(seq, TRAIN_LOGS[:2], 1)
    write_table(
        tmp_path / "data" / "frames.parquet", scan_recordings(tmp_path / "rec", root=tmp_path).frames, schemas.FRAMES
    )
    (seq / "rgb" / "0002.png").unlink()
    (tmp_path / "x.rrd").write_bytes(b"old")
    res = run("--out", str(tmp_path / "x.rrd"))
    assert res.exit_code == 2 and "0002.png" in res.output, res.output
    assert (tmp_path / "x.rrd").read_bytes() == b"old" and sorted(p.name for p in tmp_path.iterdir()) == [
        "data",
        "rec",
        "x.rrd",
    ]
    res = run("--out", str(tmp_path / "x.rrd"), "train/nope")
    assert res.exit_code == 2 and "'train/nope'" in res.output and "train/bench01" in res.output
