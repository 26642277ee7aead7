"""Recordings in the docs/design.md section 3 layout: validation and the frames / manual-label tables.

``scan_recordings`` never raises on one bad sequence: it skips it and reports why, naming the file.

What a sequence must hold (anything else skips the whole sequence, with the reason):

- ``camera.json``: a UTF-8 JSON object with finite numeric intrinsics (see ``read_camera``);
- ``rgb/N.png`` and ``depth/N.png`` with the same numbers, consecutive. ``N`` is any run of digits
  (``0000.png`` as written by autograsp, ``0.png`` too) and the extension is matched case-insensitively
  (``.PNG``); frames.parquet records the real file path. Two files with the same number (``1.png`` and
  ``0001.png``) are refused; other files in those folders are reported as warnings, never silently dropped;
- frames are regular files or symlinks to one (a dangling symlink or a loop is refused);
- RGB: 8-bit, 3-channel (PNG colour type RGB), the size in camera.json; depth: 16-bit greyscale of the same
  size, or 8-bit greyscale when camera.json's ``depth_encoding`` is ``linear8`` (values 0..255 either way,
  ``io/depthcodec.py``; readers widen 8-bit depth to uint16, values unchanged);
- with ``decode=True``: every PNG decodes, and every depth frame has at least one valid (non-zero) reading.
  A frame without any depth reading skips the sequence: every pair it takes part in would be labelled from
  no data at all (it would surface later as ``mask_too_small``), and a gap in the numbering is not
  allowed, so the frame cannot simply be left out.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import pandas as pd

from autograsp.core import rect as R
from autograsp.io.camera import Camera, read_camera
from autograsp.io.images import BadInput, png_header
from autograsp.io.labelformats import read_cornell
from autograsp.io.schemas import FRAMES


@dataclass
class ScanResult:
    frames: pd.DataFrame
    manual: pd.DataFrame
    skipped: list[dict] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)


@dataclass
class SequenceFiles:
    """A validated sequence: its camera, frame numbers and the real paths of each frame's files."""

    camera: Camera
    numbers: list[int]
    rgb: dict[int, Path]
    depth: dict[int, Path]
    labels: dict[int, Path]
    seg: dict[int, Path]
    warnings: list[str] = field(default_factory=list)


def numbered_files(folder: Path, ext: str) -> tuple[dict[int, Path], list[str]]:
    """The files of ``folder`` named ``<digits><ext>`` (``ext`` such as ``.png``, any letter case).

    Returns
    -------
    files : dict of int to Path
        Frame number -> the file as it is named on disk (symlinks are not resolved here).
    ignored : list of str
        One note per entry that is not a frame (hidden files excepted), for the ingest report.

    Raises
    ------
    BadInput
        Two files with the same number (``1.png`` and ``0001.png``, ``0001.png`` and ``0001.PNG``).
    """
    pattern = re.compile(rf"^(\d+){re.escape(ext)}$", re.IGNORECASE)
    out: dict[int, Path] = {}
    ignored = []
    if not folder.is_dir():
        return out, ignored
    for p in sorted(folder.iterdir()):
        m = pattern.match(p.name)
        if m is None:
            if not p.name.startswith("."):
                ignored.append(f"{p}: ignored, not a frame name (expected digits and {ext})")
            continue
        k = int(m.group(1))
        if k in out:
            raise BadInput(f"{folder}: frame {k} appears twice ({out[k].name} and {p.name})")
        out[k] = p
    return out, ignored


def validate_sequence(seq_dir: Path, decode: bool = True) -> SequenceFiles:
    """Check one sequence folder (see the module docstring for the rules).

    Returns
    -------
    SequenceFiles
        Camera, frame numbers and the real file of each frame; ``warnings`` lists files that were ignored.

    Raises
    ------
    BadInput
        The first problem found, naming the file and the reason.
    """
    seq_dir = Path(seq_dir)
    cam = read_camera(seq_dir / "camera.json")
    rgb, ign_rgb = numbered_files(seq_dir / "rgb", ".png")
    depth, ign_d = numbered_files(seq_dir / "depth", ".png")
    labels, ign_l = numbered_files(seq_dir / "labels_manual", ".txt")
    seg, _ = numbered_files(seq_dir / "truth" / "seg", ".png")
    if not rgb:
        raise BadInput(f"{seq_dir / 'rgb'}: no frames (expected rgb/0000.png ...)")
    if set(rgb) != set(depth):
        only_rgb = sorted(set(rgb) - set(depth))
        only_d = sorted(set(depth) - set(rgb))
        what = (f"missing depth frame(s) {only_rgb}" if only_rgb else "") + (
            f" missing RGB frame(s) {only_d}" if only_d else ""
        )
        raise BadInput(f"{seq_dir}: RGB and depth counts differ ({len(rgb)} vs {len(depth)}): {what.strip()}")
    linear8 = (cam.depth_encoding or {}).get("depth_encoding") == "linear8"
    depth_kinds = ((16, 0), (8, 0)) if linear8 else ((16, 0),)
    depth_what = "16-bit or 8-bit greyscale (depth_encoding linear8)" if linear8 else "16-bit greyscale"
    nums = sorted(rgb)
    if nums != list(range(nums[0], nums[0] + len(nums))):
        gaps = sorted(set(range(nums[0], nums[-1] + 1)) - set(nums))
        raise BadInput(f"{seq_dir / 'rgb'}: gap in numbering, missing frame(s) {gaps}")
    for k in nums:
        h = png_header(rgb[k], "RGB frame")
        if (h.width, h.height) != (cam.width, cam.height):
            raise BadInput(f"{rgb[k]}: size {h.width}x{h.height} differs from camera.json {cam.width}x{cam.height}")
        if (h.bit_depth, h.colour_type) != (8, 2):
            raise BadInput(f"{rgb[k]}: RGB frame must be an 8-bit 3-channel RGB PNG, found {h.describe()}")
        dh = png_header(depth[k], "depth frame")
        if (dh.width, dh.height) != (h.width, h.height):
            raise BadInput(f"{depth[k]}: size {dh.width}x{dh.height} differs from its RGB frame {h.width}x{h.height}")
        if (dh.bit_depth, dh.colour_type) not in depth_kinds:
            raise BadInput(
                f"{depth[k]}: depth must be a {depth_what} PNG, found {dh.describe()}"
                + (
                    ""
                    if linear8 or dh.bit_depth != 8
                    else " (8-bit depth needs camera.json's depth_encoding linear8, io/depthcodec.py)"
                )
            )
        if decode:
            img = cv2.imread(str(rgb[k]), cv2.IMREAD_UNCHANGED)
            if img is None or img.shape != (h.height, h.width, 3):
                raise BadInput(f"{rgb[k]}: unreadable or corrupt PNG")
            d = cv2.imread(str(depth[k]), cv2.IMREAD_UNCHANGED)
            if d is None or d.shape != (h.height, h.width) or d.dtype != (np.uint8 if dh.bit_depth == 8 else np.uint16):
                raise BadInput(f"{depth[k]}: unreadable or corrupt PNG")
            if not d.any():
                raise BadInput(f"{depth[k]}: no valid depth reading (every pixel is 0)")
            if linear8 and int(d.max()) > 255:
                raise BadInput(f"{depth[k]}: depth_encoding linear8 holds values 0..255, found {int(d.max())}")
    notes = ign_rgb + ign_d + ign_l
    notes += [f"{p}: ignored, no frame {k} in {seq_dir / 'rgb'}" for k, p in sorted(labels.items()) if k not in rgb]
    return SequenceFiles(cam, nums, rgb, depth, labels, seg, notes)


def _rel(p: Path, root: Path | None) -> str:
    if root is not None:
        try:
            return str(p.resolve().relative_to(root.resolve()))
        except ValueError:
            pass
    return str(p)


def scan_recordings(raw_dir, root=None, decode: bool = True) -> ScanResult:
    """Walk ``raw_dir/<split>/<seq>/``; validate each sequence; build the frames and manual tables.

    Parameters
    ----------
    raw_dir : str or Path
        The recordings (docs/design.md section 3 layout).
    root : str or Path, optional
        Paths in the tables are written relative to it where they lie under it, else as given.
    decode : bool
        Also decode every PNG (corrupt data, frames without any depth reading); the header checks always run.

    Returns
    -------
    ScanResult
        ``frames`` (:data:`autograsp.io.schemas.FRAMES`) and ``manual`` (:data:`~autograsp.io.schemas.MANUAL`)
        tables of the usable sequences; ``skipped``: one ``{"sequence": "<split>/<seq>", "reason": ...}`` per
        refused sequence, the reason naming the file;
        ``warnings``: files that were ignored and manual labels that could not be read.
    """
    raw = Path(raw_dir)
    root = Path(root) if root is not None else None
    frames, manual, skipped, warns = [], [], [], []
    splits = sorted(p for p in raw.iterdir() if p.is_dir()) if raw.is_dir() else []
    for split_dir in splits:
        for seq_dir in sorted(p for p in split_dir.iterdir() if p.is_dir()):
            sid = f"{split_dir.name}/{seq_dir.name}"
            try:
                sq = validate_sequence(seq_dir, decode=decode)
            except BadInput as e:
                skipped.append({"sequence": sid, "reason": str(e)})
                continue
            except OSError as e:  # e.g. a folder without read permission: still one sequence, not the stage
                skipped.append({"sequence": sid, "reason": f"{e.filename or seq_dir}: {e.strerror or e}"})
                continue
            warns += sq.warnings
            cam = sq.camera
            truth = seq_dir / "truth"
            for k in sq.numbers:
                seg = sq.seg.get(k)
                lab = sq.labels.get(k)
                frames.append(
                    dict(
                        split=split_dir.name,
                        sequence=seq_dir.name,
                        frame=k,
                        rgb_path=_rel(sq.rgb[k], root),
                        depth_path=_rel(sq.depth[k], root),
                        width=cam.width,
                        height=cam.height,
                        fx=cam.fx,
                        fy=cam.fy,
                        cx=cam.cx,
                        cy=cam.cy,
                        depth_scale_m=cam.depth_scale_m,
                        depth_offset_m=cam.depth_offset_m,
                        seg_path=_rel(seg, root) if seg is not None else "",
                        objects_path=_rel(truth / "objects.parquet", root)
                        if (truth / "objects.parquet").is_file()
                        else "",
                        steps_path=_rel(truth / "steps.parquet", root) if (truth / "steps.parquet").is_file() else "",
                        labels_manual_path=_rel(lab, root) if lab is not None else "",
                    )
                )
                if lab is not None:
                    with warnings.catch_warnings(record=True) as caught:
                        warnings.simplefilter("always")
                        try:
                            rects = read_cornell(lab)
                        except (ValueError, OSError) as e:  # UnicodeDecodeError is a ValueError
                            warns.append(str(e) if str(lab) in str(e) else f"{lab}: {e}")
                            rects = np.zeros((0, 5))
                    warns += [str(c.message) for c in caught]
                    for i, r in enumerate(rects):
                        manual.append(
                            dict(
                                split=split_dir.name,
                                sequence=seq_dir.name,
                                frame=k,
                                rect=i,
                                x=r[0],
                                y=r[1],
                                theta=r[2],
                                w=r[3],
                                h=r[4],
                            )
                        )
    fdf = pd.DataFrame(frames, columns=list(FRAMES))
    mdf = pd.DataFrame(manual, columns=["split", "sequence", "frame", "rect", *R.COLUMNS])
    return ScanResult(
        fdf.astype({"frame": "int64", "width": "int64", "height": "int64"}),
        mdf.astype({"frame": "int64", "rect": "int64"}),
        skipped,
        warns,
    )
