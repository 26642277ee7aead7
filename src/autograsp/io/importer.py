"""Bring frames of another layout into the recording layout of docs/design.md section 3.

Everything written here is all-or-nothing: the output is built in a temporary sibling folder and swapped
in at the end (:func:`autograsp.io.atomic.staged_dir`), so a failure midway leaves no partial folder and
keeps the old one.
"""

from __future__ import annotations

import glob as _glob
import math
import re
from pathlib import Path

import numpy as np

from autograsp.io.atomic import staged_dir
from autograsp.io.camera import Camera, write_camera
from autograsp.io.images import BadInput, read_depth_raw, read_rgb, write_png, write_rgb
from autograsp.io.outguard import check_out

SORTS = ("name", "mtime")

_DIGITS = re.compile(r"(\d+)")


# --- checks --------------------------------------------------------------------------------------


def check_depth_scale(depth_scale_m: float) -> float:
    """Return ``depth_scale_m`` (metres per depth unit) as float; raise BadInput unless finite and > 0."""
    try:
        s = float(depth_scale_m)
    except (TypeError, ValueError) as e:
        raise BadInput(f"depth scale: not a number ({depth_scale_m!r})") from e
    if not math.isfinite(s) or s <= 0:
        raise BadInput(f"depth scale: must be a finite number of metres per unit > 0, got {depth_scale_m!r}")
    return s


def check_intrinsics(fx: float, fy: float, cx: float, cy: float, where: str) -> tuple[float, float, float, float]:
    """Validate pinhole intrinsics in pixels; return them as floats.

    Parameters
    ----------
    fx, fy : float
        Focal lengths, px; must be finite and > 0.
    cx, cy : float
        Principal point, px; must be finite.
    where : str
        Where the values came from (a file name, ``"--fx/--fy/--cx/--cy"``), put in the message.

    Raises
    ------
    BadInput
        Naming ``where``, the offending value and the reason.
    """
    vals = {}
    for name, v in (("fx", fx), ("fy", fy), ("cx", cx), ("cy", cy)):
        try:
            vals[name] = float(v)
        except (TypeError, ValueError) as e:
            raise BadInput(f"{where}: {name} is not a number ({v!r})") from e
        if not math.isfinite(vals[name]):
            raise BadInput(f"{where}: {name} must be finite, got {v!r}")
    for name in ("fx", "fy"):
        if vals[name] <= 0:
            raise BadInput(f"{where}: {name} must be > 0 pixels, got {vals[name]!r}")
    return vals["fx"], vals["fy"], vals["cx"], vals["cy"]


def read_intrinsics_txt(path) -> tuple[float, float, float, float]:
    """A 3x3 K matrix as whitespace-separated text -> (fx, fy, cx, cy) in pixels.

    Raises BadInput naming the file when it is not 9 numbers, has NaN/Inf entries, non-positive fx/fy,
    or a last row other than ``0 0 1``.
    """
    try:
        K = np.loadtxt(path, dtype=np.float64, ndmin=2)
        K = K.reshape(3, 3)
    except (ValueError, OSError) as e:
        raise BadInput(f"{path}: expected a 3x3 intrinsics matrix ({e})") from e
    if not np.isfinite(K).all():
        raise BadInput(f"{path}: intrinsics contain NaN or Inf")
    if not np.allclose(K[2], [0.0, 0.0, 1.0]):
        raise BadInput(f"{path}: last row of K must be 0 0 1, got {K[2].tolist()}")
    return check_intrinsics(K[0, 0], K[1, 1], K[0, 2], K[1, 2], str(path))


# --- finding and ordering frames -----------------------------------------------------------------


def natural_key(name: str) -> tuple:
    """Sort key that orders digit runs by value: ``frame2`` before ``frame10``.

    >>> sorted(["f10.png", "f2.png", "f1.png"], key=natural_key)
    ['f1.png', 'f2.png', 'f10.png']
    """
    parts = tuple(int(t) if t.isdigit() else t.lower() for t in _DIGITS.split(name))
    return parts, name  # the name breaks ties ("f01" vs "f1") so the order is total


def expand_globs(src, patterns: list[str], sort: str = "name") -> list[Path]:
    """Files matching the patterns under ``src``, in pattern order.

    Within one pattern the matches are sorted by their path relative to ``src`` in natural order
    (``sort="name"``: ``2`` before ``10``) or by modification time (``sort="mtime"``, ties broken by
    name). A file matched twice raises BadInput (it would be imported as two frames).
    """
    if sort not in SORTS:
        raise BadInput(f"sort must be one of {', '.join(SORTS)}, got {sort!r}")
    src = Path(src)
    out: list[Path] = []
    seen: dict[Path, str] = {}
    for pat in patterns:
        hits = [Path(p) for p in _glob.glob(str(src / pat)) if Path(p).is_file()]
        by_name = lambda p: natural_key(str(p.relative_to(src)))  # noqa: E731
        if sort == "mtime":
            hits.sort(key=lambda p: (p.stat().st_mtime_ns, by_name(p)))
        else:
            hits.sort(key=by_name)
        for p in hits:
            if p in seen:
                raise BadInput(f"{p}: matched by both {seen[p]!r} and {pat!r}")
            seen[p] = pat
        out += hits
    return out


# --- import --------------------------------------------------------------------------------------


def import_frames(
    rgb_files: list[Path],
    depth_files: list[Path],
    out_seq_dir,
    camera: Camera,
    depth_scale_m: float,
    force: bool = False,
) -> int:
    """Write ``rgb/NNNN.png``, ``depth/NNNN.png`` (uint16, unchanged values) and ``camera.json``.

    Parameters
    ----------
    rgb_files, depth_files : list of Path
        The frames in order (frame 0 = the full pile); same length, pairwise the same size.
    out_seq_dir : path-like
        The sequence folder to write, ``<raw_dir>/<split>/<seq>``.
    camera : Camera
        Intrinsics (fx, fy, cx, cy in px); its width/height are replaced by the frames' size.
    depth_scale_m : float
        Metres per depth unit, finite and > 0.
    force : bool
        Replace ``out_seq_dir`` if it is not empty (else BadInput).

    Returns
    -------
    int
        The number of frames written.

    Notes
    -----
    Everything is checked and written into a temporary sibling folder that replaces ``out_seq_dir``
    only at the end: a bad frame midway leaves no partial folder and keeps the old one. An OUT that holds
    an input frame or another recording, or lies inside one, is refused first
    (:func:`autograsp.io.outguard.check_out`).
    """
    scale = check_depth_scale(depth_scale_m)
    fx, fy, cx, cy = check_intrinsics(camera.fx, camera.fy, camera.cx, camera.cy, "camera intrinsics")
    if not rgb_files:
        raise BadInput("no RGB frame matched")
    if len(rgb_files) != len(depth_files):
        raise BadInput(f"{len(rgb_files)} RGB frames but {len(depth_files)} depth frames")
    check_out(out_seq_dir, inputs=[*rgb_files, *depth_files], may_be_recording=True)
    size = None
    with staged_dir(out_seq_dir, force) as out:
        for k, (rp, dp) in enumerate(zip(rgb_files, depth_files)):
            rgb = read_rgb(rp)
            d = read_depth_raw(dp, allow_8bit=False)  # 8-bit depth is linear8's, which import does not write
            if rgb.shape[:2] != d.shape:
                raise BadInput(f"{dp}: size {d.shape[::-1]} differs from {rp} {rgb.shape[1::-1]}")
            if size is not None and d.shape != size:
                raise BadInput(f"{dp}: size {d.shape[::-1]} differs from the first frame's {size[::-1]}")
            size = d.shape
            write_rgb(out / "rgb" / f"{k:04d}.png", rgb)
            write_png(out / "depth" / f"{k:04d}.png", d)
        h, w = size
        write_camera(out / "camera.json", Camera(w, h, fx, fy, cx, cy, scale))
    return len(rgb_files)
