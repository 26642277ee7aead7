"""`import frames`: all-or-nothing writes, --force, natural order, checked depth scale and intrinsics."""

from __future__ import annotations

import json
import os
import time

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

from autograsp.cli import app
from autograsp.io.atomic import staged_dir, write_text_atomic
from autograsp.io.camera import Camera, read_camera
from autograsp.io.images import BadInput, read_depth_raw, read_rgb, write_png, write_rgb
from autograsp.io.importer import expand_globs, import_frames, natural_key, read_intrinsics_txt

CAM = Camera(0, 0, 500.0, 500.0, 16.0, 12.0)


@pytest.fixture
def src(tmp_path):
    """Frames named c1, c2, c10 (natural order 1, 2, 10; plain string order 1, 10, 2), each a distinct value."""
    d = tmp_path / "src"
    for k in (1, 2, 10):
        write_rgb(d / f"c{k}.png", np.full((24, 32, 3), k, np.uint8))
        write_png(d / f"d{k}.png", np.full((24, 32), 100 * k, np.uint16))
    return d


def _import(src, out, **kw):
    return import_frames(expand_globs(src, ["c*.png"]), expand_globs(src, ["d*.png"]), out, CAM, 0.001, **kw)


def test_natural_key_orders_digit_runs_by_value():
    names = ["f10.png", "f2.png", "F1.png", "f1b.png", "f01.png", "g.png"]
    # case-insensitive; equal keys ("F1" and "f01") fall back to the name so the order is total
    assert sorted(names, key=natural_key) == ["F1.png", "f01.png", "f1b.png", "f2.png", "f10.png", "g.png"]


def test_import_numbers_frames_in_natural_order(src, tmp_path):
    out = tmp_path / "raw/train/s1"
    assert _import(src, out) == 3
    assert [int(read_rgb(out / f"rgb/{k:04d}.png")[0, 0, 0]) for k in range(3)] == [1, 2, 10]
    assert [int(read_depth_raw(out / f"depth/{k:04d}.png")[0, 0]) for k in range(3)] == [100, 200, 1000]
    cam = read_camera(out / "camera.json")
    assert (cam.width, cam.height, cam.fx, cam.depth_scale_m) == (32, 24, 500.0, 0.001)


def test_expand_globs_sorts_paths_below_src_naturally(tmp_path):
    for k in (10, 2, 1):
        (tmp_path / f"run{k}").mkdir()
        (tmp_path / f"run{k}" / "rgb.png").write_bytes(b"")
    got = expand_globs(tmp_path, ["run*/rgb.png"])
    assert [p.parent.name for p in got] == ["run1", "run2", "run10"]
    now = time.time()
    for age, k in enumerate((1, 2, 10)):  # run10 is the oldest
        os.utime(tmp_path / f"run{k}" / "rgb.png", (now - 100 * age, now - 100 * age))
    assert [p.parent.name for p in expand_globs(tmp_path, ["run*/rgb.png"], sort="mtime")] == ["run10", "run2", "run1"]
    with pytest.raises(BadInput, match="matched by both"):
        expand_globs(tmp_path, ["run1/*.png", "run1/rgb*"])
    with pytest.raises(BadInput, match="sort must be one of name, mtime"):
        expand_globs(tmp_path, ["*"], sort="size")


def test_non_empty_out_is_refused_unless_force(src, tmp_path):
    out = tmp_path / "seq"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    with pytest.raises(BadInput, match="seq: folder is not empty; use --force"):
        _import(src, out)
    assert (out / "notes.txt").read_text() == "mine"
    assert _import(src, out, force=True) == 3
    assert not (out / "notes.txt").exists() and (out / "rgb/0002.png").is_file()  # replaced, not merged
    assert sorted(p.name for p in tmp_path.iterdir()) == ["seq", "src"]  # no temp folders left
    (tmp_path / "empty").mkdir()
    assert _import(src, tmp_path / "empty") == 3  # an empty folder is fine without force


def test_failure_midway_leaves_old_folder_and_no_partial_one(src, tmp_path):
    (src / "d2.png").write_bytes(b"not a png")  # frame 1 of 3 is corrupt
    out = tmp_path / "seq"
    with pytest.raises(BadInput, match="d2.png: unreadable"):
        _import(src, out)
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["src"]
    out.mkdir()
    (out / "camera.json").write_text("{}")
    with pytest.raises(BadInput, match="d2.png"):
        _import(src, out, force=True)
    assert [p.name for p in out.iterdir()] == ["camera.json"] and (out / "camera.json").read_text() == "{}"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["seq", "src"]


def test_staged_dir_refuses_a_file_and_cleans_up_on_any_error(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(BadInput, match="not a folder"):
        with staged_dir(tmp_path / "f", force=True):
            pass
    with pytest.raises(KeyboardInterrupt):
        with staged_dir(tmp_path / "new", force=False) as tmp:
            (tmp / "a").write_text("1")
            raise KeyboardInterrupt
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f"]


def test_write_text_atomic_replaces_whole_file(tmp_path):
    p = tmp_path / "sub" / "a.txt"
    write_text_atomic(p, "one\n")
    write_text_atomic(p, "two\n")
    assert p.read_text() == "two\n" and [q.name for q in p.parent.iterdir()] == ["a.txt"]


@pytest.mark.parametrize("scale", [0.0, -0.001, float("nan"), float("inf")])
def test_bad_depth_scale_is_refused(src, tmp_path, scale):
    with pytest.raises(BadInput, match="depth scale: must be a finite number of metres per unit > 0"):
        import_frames(expand_globs(src, ["c*.png"]), expand_globs(src, ["d*.png"]), tmp_path / "o", CAM, scale)
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    "k, why",
    [
        ("nan 0 320\n0 600 240\n0 0 1\n", "NaN or Inf"),
        ("600 0 320\n0 inf 240\n0 0 1\n", "NaN or Inf"),
        ("0 0 320\n0 600 240\n0 0 1\n", "fx must be > 0"),
        ("600 0 320\n0 -600 240\n0 0 1\n", "fy must be > 0"),
        ("600 0 320\n0 600 240\n", "expected a 3x3"),
        ("600 0 320\n0 600 240\n0 0 0\n", "last row of K must be 0 0 1"),
    ],
)
def test_bad_intrinsics_file_is_refused(tmp_path, k, why):
    f = tmp_path / "K.txt"
    f.write_text(k)
    with pytest.raises(BadInput, match=f"K.txt: .*{why}"):
        read_intrinsics_txt(f)


def test_intrinsics_file_is_read(tmp_path):
    f = tmp_path / "K.txt"
    f.write_text("619.9 0 314.2\n0 620.1 238.5\n0 0 1\n")
    assert read_intrinsics_txt(f) == (619.9, 620.1, 314.2, 238.5)


@pytest.mark.parametrize(
    "camera, why",
    [
        (Camera(0, 0, float("nan"), 500.0, 16, 12), "fx must be finite"),
        (Camera(0, 0, 500.0, 0.0, 16, 12), "fy must be > 0"),
        (Camera(0, 0, 500.0, 500.0, float("inf"), 12), "cx must be finite"),
    ],
)
def test_bad_camera_is_refused(src, tmp_path, camera, why):
    with pytest.raises(BadInput, match=why):
        import_frames(expand_globs(src, ["c*.png"]), expand_globs(src, ["d*.png"]), tmp_path / "o", camera, 0.001)


def _cli(src, out, *extra):
    return CliRunner().invoke(
        app, ["import", "frames", str(src), "--out", str(out), "--rgb", "c*.png", "--depth", "d*.png", *extra]
    )


def test_cli_import_frames_flags_force_and_errors(src, tmp_path):
    out = tmp_path / "seq"
    flags = ["--fx", "500", "--fy", "500", "--cx", "16", "--cy", "12"]
    res = _cli(src, out, *flags)
    assert res.exit_code == 0, res.output
    assert json.loads((out / "camera.json").read_text())["fx"] == 500.0
    res = _cli(src, out, *flags)
    assert res.exit_code == 2 and res.stderr.startswith("error: ") and "not empty; use --force" in res.stderr
    assert _cli(src, out, *flags, "--force").exit_code == 0
    for bad, why in (
        (["--fx", "0"], "--fx/--fy/--cx/--cy: fx must be > 0"),
        (["--fy", "nan"], "--fx/--fy/--cx/--cy: fy must be finite"),
    ):
        args = list(flags)
        args[args.index(bad[0]) + 1] = bad[1]
        res = _cli(src, tmp_path / "other", *args)
        assert res.exit_code == 2 and why in res.stderr
    res = _cli(src, tmp_path / "other", *flags, "--depth-scale", "0")
    assert res.exit_code == 2 and "depth scale" in res.stderr
    assert not (tmp_path / "other").exists()
    # frames stay byte-identical in value through the CLI
    assert np.array_equal(
        cv2.imread(str(out / "depth/0002.png"), cv2.IMREAD_UNCHANGED),
        cv2.imread(str(src / "d10.png"), cv2.IMREAD_UNCHANGED),
    )
