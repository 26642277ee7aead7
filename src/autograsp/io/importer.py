"""Bring frames of another layout into the recording layout of DESIGN.md section 3."""

from __future__ import annotations

import glob as _glob
from pathlib import Path

import numpy as np

from autograsp.io.camera import Camera, write_camera
from autograsp.io.images import BadInput, read_depth_raw, read_rgb, write_png, write_rgb


def read_intrinsics_txt(path) -> tuple[float, float, float, float]:
    """A 3x3 K matrix as whitespace-separated text -> (fx, fy, cx, cy) in pixels."""
    try:
        K = np.loadtxt(path, dtype=np.float64).reshape(3, 3)
    except (ValueError, OSError) as e:
        raise BadInput(f"{path}: expected a 3x3 intrinsics matrix ({e})") from e
    return float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2])


def expand_globs(src, patterns: list[str], sort: str = "name") -> list[Path]:
    """Files matching the patterns under ``src``, in pattern order; within a pattern sorted by name
    (``sort="name"``) or by modification time (``sort="mtime"``)."""
    out = []
    for pat in patterns:
        hits = [Path(p) for p in _glob.glob(str(Path(src) / pat))]
        hits.sort(key=(lambda p: p.stat().st_mtime) if sort == "mtime" else (lambda p: p.name))
        out += hits
    return out


def import_frames(rgb_files: list[Path], depth_files: list[Path], out_seq_dir, camera: Camera,
                  depth_scale_m: float) -> int:
    """Write ``rgb/NNNN.png``, ``depth/NNNN.png`` (uint16, unchanged values) and ``camera.json``.

    Frames are numbered in the given order (frame 0 = the full pile). Returns the number of frames.
    """
    if not rgb_files:
        raise BadInput("no RGB frame matched")
    if len(rgb_files) != len(depth_files):
        raise BadInput(f"{len(rgb_files)} RGB frames but {len(depth_files)} depth frames")
    out = Path(out_seq_dir)
    size = None
    for k, (rp, dp) in enumerate(zip(rgb_files, depth_files)):
        rgb = read_rgb(rp)
        d = read_depth_raw(dp)
        if rgb.shape[:2] != d.shape:
            raise BadInput(f"{dp}: size {d.shape[::-1]} differs from {rp} {rgb.shape[1::-1]}")
        if size is not None and d.shape != size:
            raise BadInput(f"{dp}: size {d.shape[::-1]} differs from the first frame's {size[::-1]}")
        size = d.shape
        write_rgb(out / "rgb" / f"{k:04d}.png", rgb)
        write_png(out / "depth" / f"{k:04d}.png", d)
    h, w = size
    write_camera(out / "camera.json", Camera(w, h, camera.fx, camera.fy, camera.cx, camera.cy, depth_scale_m))
    return len(rgb_files)
