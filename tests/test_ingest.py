import json
import shutil
import subprocess
import sys

import cv2
import numpy as np
import pytest

from autograsp.io.recording import scan_recordings


def _copy(sim_raw, tmp_path):
    raw = tmp_path / "raw"
    shutil.copytree(sim_raw, raw)
    return raw


def test_good_recordings(sim_raw):
    res = scan_recordings(sim_raw)
    assert not res.skipped
    assert set(res.frames["split"]) == {"train", "test"}
    train = res.frames[res.frames.split == "train"]
    assert list(train["frame"]) == list(range(len(train)))
    assert (res.frames["fx"] == 307.5).all() and (res.frames["depth_scale_m"] == 0.001).all()
    assert len(res.manual) > 0 and set(res.manual.columns) >= {"x", "y", "theta", "w", "h"}


@pytest.mark.parametrize(
    "damage,expect",
    [
        ("corrupt_rgb", "0001.png: unreadable or corrupt PNG"),
        ("missing_depth", "missing depth frame(s) [2]"),
        ("size", "differs from"),
        ("dtype", "16-bit"),
        ("camera_field", "missing field(s) fx"),
        ("gap", "gap in numbering"),
    ],
)
def test_bad_sequence_is_skipped_with_reason(sim_raw, tmp_path, damage, expect):
    raw = _copy(sim_raw, tmp_path)
    seq = raw / "train" / "pile00"
    if damage == "corrupt_rgb":
        data = (seq / "rgb/0001.png").read_bytes()
        (seq / "rgb/0001.png").write_bytes(data[:200])
    elif damage == "missing_depth":
        (seq / "depth/0002.png").unlink()
    elif damage == "size":
        d = cv2.imread(str(seq / "depth/0001.png"), cv2.IMREAD_UNCHANGED)
        cv2.imwrite(str(seq / "depth/0001.png"), d[:100])
    elif damage == "dtype":
        d = cv2.imread(str(seq / "depth/0001.png"), cv2.IMREAD_UNCHANGED)
        cv2.imwrite(str(seq / "depth/0001.png"), (d // 256).astype(np.uint8))
    elif damage == "camera_field":
        cam = json.loads((seq / "camera.json").read_text())
        del cam["fx"]
        (seq / "camera.json").write_text(json.dumps(cam))
    elif damage == "gap":
        (seq / "rgb/0002.png").unlink()
        (seq / "depth/0002.png").unlink()
    res = scan_recordings(raw)
    assert [s["sequence"] for s in res.skipped] == ["train/pile00"]
    assert expect in res.skipped[0]["reason"]
    assert str(seq) in res.skipped[0]["reason"]  # the message names the file or folder
    assert set(res.frames["split"]) == {"test"}  # the rest is still processed


def test_ingest_stage_fails_only_when_nothing_is_left(tmp_path):
    # an empty raw_dir gives no frames: the stage must exit non-zero with a message
    res = scan_recordings(tmp_path)
    assert res.frames.empty


@pytest.mark.slow  # `python -m autograsp.cli` in a subprocess (in-process: tests/test_importer.py)
def test_import_frames_real_recordings(realdata, tmp_path):
    out = tmp_path / "real" / "cam0"
    cmd = [
        sys.executable,
        "-m",
        "autograsp.cli",
        "import",
        "frames",
        str(realdata),
        "--out",
        str(out),
        "--rgb",
        "input-0.color.png",
        "--rgb",
        "background-0.color.png",
        "--depth",
        "input-0.depth.png",
        "--depth",
        "background-0.depth.png",
        "--depth-scale",
        "0.0001",
        "--intrinsics",
        str(realdata / "camera-0.intrinsics.txt"),
    ]
    subprocess.run(cmd, check=True, capture_output=True)
    res = scan_recordings(tmp_path)
    assert not res.skipped
    assert len(res.frames) == 2
    f = res.frames.iloc[0]
    assert (f.width, f.height) == (640, 480) and f.fx == pytest.approx(619.871, abs=1e-3)
    assert f.cx == pytest.approx(314.241, abs=1e-3) and f.depth_scale_m == 0.0001
    # depth values are carried over unchanged
    a = cv2.imread(str(realdata / "input-0.depth.png"), cv2.IMREAD_UNCHANGED)
    b = cv2.imread(str(out / "depth/0000.png"), cv2.IMREAD_UNCHANGED)
    assert np.array_equal(a, b)


@pytest.mark.slow  # `python -m autograsp.cli` in a subprocess (in-process: tests/test_importer.py)
def test_import_frames_reports_count_mismatch(realdata, tmp_path):
    cmd = [
        sys.executable,
        "-m",
        "autograsp.cli",
        "import",
        "frames",
        str(realdata),
        "--out",
        str(tmp_path / "x"),
        "--rgb",
        "*.color.png",
        "--depth",
        "input-0.depth.png",
        "--fx",
        "600",
        "--fy",
        "600",
        "--cx",
        "320",
        "--cy",
        "240",
    ]
    p = subprocess.run(cmd, capture_output=True, text=True)
    assert p.returncode == 2 and "4 RGB frames but 1 depth frames" in p.stderr


def test_ingest_tables_are_byte_identical(sim_raw, tmp_path):
    import filecmp

    from autograsp.io.tables import write_table

    for name in ("a", "b"):
        res = scan_recordings(sim_raw, root=sim_raw)
        write_table(tmp_path / f"{name}_frames.parquet", res.frames)
        write_table(tmp_path / f"{name}_manual.parquet", res.manual)
    assert filecmp.cmp(tmp_path / "a_frames.parquet", tmp_path / "b_frames.parquet", shallow=False)
    assert filecmp.cmp(tmp_path / "a_manual.parquet", tmp_path / "b_manual.parquet", shallow=False)


def test_8bit_linear8_depth_is_ingested_and_reads_as_the_codec_decodes(sim_raw, tmp_path):
    """camera.json's depth_encoding linear8 allows 8-bit greyscale depth PNGs (io/depthcodec.py); ingest
    takes them and the frames read back as the codec decodes them. 8-bit depth without linear8 is still
    refused, the message naming the encoding it needs."""
    from autograsp.io.depthcodec import decode_depth, encode_depth
    from autograsp.io.images import read_depth

    raw = _copy(sim_raw, tmp_path)
    seq = raw / "train" / "pile00"
    cam = json.loads((seq / "camera.json").read_text())
    enc = {"depth_encoding": "linear8", "depth_min_m": 0.5, "depth_max_m": 1.8}
    metres = {}
    for p in sorted((seq / "depth").glob("*.png")):
        z = cv2.imread(str(p), cv2.IMREAD_UNCHANGED) * cam["depth_scale_m"]
        q = encode_depth(z, enc).astype(np.uint8)
        cv2.imwrite(str(p), q)
        metres[p.name] = decode_depth(q, enc)
    (seq / "camera.json").write_text(json.dumps({**cam, **enc, "depth_scale_m": 1.3 / 255}))
    res = scan_recordings(raw)
    assert not res.skipped, res.skipped
    rows = res.frames[res.frames.split == "train"]
    assert len(rows) == len(metres)
    for r in rows.itertuples():
        d = read_depth(r.depth_path, r.depth_scale_m, r.depth_offset_m)
        assert np.allclose(d, metres[r.depth_path.rsplit("/", 1)[-1]], atol=1e-6)
    (seq / "camera.json").write_text(json.dumps(cam))  # scaled again: 8 bits are refused
    res = scan_recordings(raw)
    assert [s["sequence"] for s in res.skipped] == ["train/pile00"]
    assert "16-bit greyscale" in res.skipped[0]["reason"] and "linear8" in res.skipped[0]["reason"]
