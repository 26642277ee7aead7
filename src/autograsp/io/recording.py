"""Recordings in the DESIGN.md section 3 layout: validation and the frames / manual-label tables.

``scan_recordings`` never raises on one bad sequence: it skips it and reports why, naming the file.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import pandas as pd

from autograsp import rect as R
from autograsp.io.camera import read_camera
from autograsp.io.images import BadInput

FRAME_RE = re.compile(r"^(\d+)\.png$")

#: data/frames.parquet: one row per frame. Paths relative to the repository root (or absolute).
FRAME_COLUMNS = {
    "split": "str, train | test", "sequence": "str", "frame": "int64, 0 = full pile",
    "rgb_path": "str", "depth_path": "str", "width": "int64 px", "height": "int64 px",
    "fx": "float64 px", "fy": "float64 px", "cx": "float64 px", "cy": "float64 px",
    "depth_scale_m": "float64 m per unit", "seg_path": "str or empty (simulation truth)",
    "objects_path": "str or empty", "steps_path": "str or empty", "labels_manual_path": "str or empty",
}


@dataclass
class ScanResult:
    frames: pd.DataFrame
    manual: pd.DataFrame
    skipped: list[dict] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)


def _png_header(path: Path) -> tuple[int, int, int, int]:
    """(width, height, bit depth, colour type) from a PNG's IHDR without decoding the image."""
    with open(path, "rb") as f:
        head = f.read(33)
    if len(head) < 33 or head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        raise BadInput(f"{path}: not a PNG (bad signature or header)")
    w = int.from_bytes(head[16:20], "big")
    h = int.from_bytes(head[20:24], "big")
    return w, h, head[24], head[25]


def _numbered(folder: Path) -> dict[int, Path]:
    out = {}
    if folder.is_dir():
        for p in folder.iterdir():
            m = FRAME_RE.match(p.name)
            if m:
                out[int(m.group(1))] = p
    return out


def validate_sequence(seq_dir: Path, decode: bool = True) -> list[int]:
    """Check one sequence folder; return its frame numbers or raise BadInput naming the file and reason."""
    cam = read_camera(seq_dir / "camera.json")
    rgb = _numbered(seq_dir / "rgb")
    depth = _numbered(seq_dir / "depth")
    if not rgb:
        raise BadInput(f"{seq_dir / 'rgb'}: no frames (expected rgb/0000.png ...)")
    if set(rgb) != set(depth):
        only_rgb = sorted(set(rgb) - set(depth))
        only_d = sorted(set(depth) - set(rgb))
        what = (f"missing depth frame(s) {only_rgb}" if only_rgb else "") + \
               (f" missing RGB frame(s) {only_d}" if only_d else "")
        raise BadInput(f"{seq_dir}: RGB and depth counts differ ({len(rgb)} vs {len(depth)}): {what.strip()}")
    nums = sorted(rgb)
    if nums != list(range(nums[0], nums[0] + len(nums))):
        gaps = sorted(set(range(nums[0], nums[-1] + 1)) - set(nums))
        raise BadInput(f"{seq_dir / 'rgb'}: gap in numbering, missing frame(s) {gaps}")
    for k in nums:
        w, h, bits, ctype = _png_header(rgb[k])
        if (w, h) != (cam.width, cam.height):
            raise BadInput(f"{rgb[k]}: size {w}x{h} differs from camera.json {cam.width}x{cam.height}")
        dw, dh, dbits, dctype = _png_header(depth[k])
        if (dw, dh) != (w, h):
            raise BadInput(f"{depth[k]}: size {dw}x{dh} differs from its RGB frame {w}x{h}")
        if dbits != 16 or dctype != 0:
            raise BadInput(f"{depth[k]}: depth must be 16-bit greyscale PNG (bit depth {dbits}, colour type {dctype})")
        if decode:
            for p in (rgb[k], depth[k]):
                if cv2.imread(str(p), cv2.IMREAD_UNCHANGED) is None:
                    raise BadInput(f"{p}: unreadable or corrupt PNG")
    return nums


def _rel(p: Path, root: Path | None) -> str:
    if root is not None:
        try:
            return str(p.resolve().relative_to(root.resolve()))
        except ValueError:
            pass
    return str(p)


def scan_recordings(raw_dir, root=None, decode: bool = True) -> ScanResult:
    """Walk ``raw_dir/<split>/<seq>/``; validate each sequence; build the frames and manual tables."""
    raw = Path(raw_dir)
    root = Path(root) if root is not None else None
    frames, manual, skipped, warns = [], [], [], []
    splits = sorted(p for p in raw.iterdir() if p.is_dir()) if raw.is_dir() else []
    for split_dir in splits:
        for seq_dir in sorted(p for p in split_dir.iterdir() if p.is_dir()):
            sid = f"{split_dir.name}/{seq_dir.name}"
            try:
                nums = validate_sequence(seq_dir, decode=decode)
                cam = read_camera(seq_dir / "camera.json")
            except BadInput as e:
                skipped.append({"sequence": sid, "reason": str(e)})
                continue
            truth = seq_dir / "truth"
            for k in nums:
                name = f"{k:04d}"
                seg = truth / "seg" / f"{name}.png"
                lab = seq_dir / "labels_manual" / f"{name}.txt"
                frames.append(dict(
                    split=split_dir.name, sequence=seq_dir.name, frame=k,
                    rgb_path=_rel(seq_dir / "rgb" / f"{name}.png", root),
                    depth_path=_rel(seq_dir / "depth" / f"{name}.png", root),
                    width=cam.width, height=cam.height, fx=cam.fx, fy=cam.fy, cx=cam.cx, cy=cam.cy,
                    depth_scale_m=cam.depth_scale_m,
                    seg_path=_rel(seg, root) if seg.is_file() else "",
                    objects_path=_rel(truth / "objects.parquet", root) if (truth / "objects.parquet").is_file() else "",
                    steps_path=_rel(truth / "steps.parquet", root) if (truth / "steps.parquet").is_file() else "",
                    labels_manual_path=_rel(lab, root) if lab.is_file() else "",
                ))
                if lab.is_file():
                    with warnings.catch_warnings(record=True) as caught:
                        warnings.simplefilter("always")
                        try:
                            rects = R.read_cornell(lab)
                        except ValueError as e:
                            warns.append(str(e))
                            rects = np.zeros((0, 5))
                    warns += [str(c.message) for c in caught]
                    for i, r in enumerate(rects):
                        manual.append(dict(split=split_dir.name, sequence=seq_dir.name, frame=k, rect=i,
                                           x=r[0], y=r[1], theta=r[2], w=r[3], h=r[4]))
    fdf = pd.DataFrame(frames, columns=list(FRAME_COLUMNS))
    mdf = pd.DataFrame(manual, columns=["split", "sequence", "frame", "rect", "x", "y", "theta", "w", "h"])
    return ScanResult(fdf.astype({"frame": "int64", "width": "int64", "height": "int64"}),
                      mdf.astype({"frame": "int64", "rect": "int64"}), skipped, warns)
