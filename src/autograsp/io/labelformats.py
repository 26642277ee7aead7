"""Grasp label files: Cornell 4-corner text, Jacquard text, COCO JSON; export and import.

Our rectangles (``rect.COLUMNS``) are ``x, y, theta, w, h``: centre in pixels (x right, y down, origin
at the top-left pixel's centre); ``theta`` the gripper's closing axis in degrees from +x toward +y,
wrapped to [-90, 90); ``h`` the opening along the closing axis; ``w`` the jaw extent, both pixels.

Cornell (``pcdNNNNcpos.txt``; our ``labels_manual/NNNN.txt``)
    One corner per line, ``x y`` separated by white space, 4 lines per rectangle. p0->p1 runs along
    the closing axis (length h), p1->p2 along the jaws (length w). The Cornell dataset's own files
    contain groups of ``NaN NaN`` lines: those rectangles are skipped with a warning. Everything else
    is strict (:func:`read_cornell`): a file that is not UTF-8 text, a non-numeric or infinite
    coordinate, a group of 4 points that is not a rectangle (which is how one missing or extra line
    shows up: every later group would shift), or a point count that is not a multiple of 4 raises
    :class:`~autograsp.io.images.BadInput` naming ``file:line`` and the reason.

Jacquard (``<id>_grasps.txt``)
    One grasp per line, ``x;y;theta;w;h`` (Jacquard's names: x; y; theta in degrees; opening; jaws
    size). All in image coordinates, pixels, y toward the bottom of the image. The mapping to ours:

    ===========  ===========================  ===========================================
    Jacquard     ours                         meaning
    ===========  ===========================  ===========================================
    x, y         x, y                         centre, px, same origin and axes
    theta        theta = wrap(theta_J)        degrees from +x toward +y (image y down)
    w (opening)  h                            extent along the closing axis, px
    h (jaws)     w                            jaw extent, px
    ===========  ===========================  ===========================================

    The angle has the same sign as ours. Jacquard's documentation says that because y points down
    "the angle is horizontally mirrored", i.e. against the usual y-up maths convention; measured in
    the image's own x-right/y-down axes it is ours. GG-CNN's ``load_from_jacquard_file``
    (dougsm/ggcnn ``utils/dataset_processing/grasp.py``, also in GR-ConvNet) agrees: it builds its
    ``Grasp`` with ``angle = -theta_J`` because GG-CNN's own angle is counter-clockwise as seen on
    screen (its closing axis runs along ``(cos a, -sin a)`` in x-right/y-down pixels), which makes the
    Jacquard axis ``(cos theta_J, sin theta_J)``, ours; its ``to_jacquard`` writes ``-angle`` back.
    It also passes Jacquard's ``w`` as its ``length`` (along the closing axis) and ``h`` as its
    ``width`` (the jaws). ``test_labelformats.py`` checks a hand-computed example against that
    construction. The writer emits ``theta`` in [-90, 90); Jacquard readers take any angle.

COCO (``annotations.json``, export only)
    ``images``: ``id`` (from 1), ``file_name`` (the frame's ``rgb_path`` as stored in the grasps table,
    i.e. relative to the repository root), ``width``, ``height`` (px, read from that PNG).
    ``annotations``: ``id`` (from 1), ``image_id``, ``category_id`` 1, ``bbox`` ``[x, y, w, h]``: the
    axis-aligned box enclosing the rotated rectangle (left, top, width, height in px, not clipped to
    the image), ``area`` = our ``w * h`` (the rotated rectangle's area, px^2), ``segmentation`` = the 4
    Cornell corners as one polygon ``[[x0, y0, ..., x3, y3]]``, ``iscrowd`` 0 and
    ``rbox = [cx, cy, rw, rh, angle]`` where ``cx, cy`` = our ``x, y``; ``rw`` = our ``h`` (the opening,
    the side along ``angle``); ``rh`` = our ``w`` (the jaws); ``angle`` = our ``theta`` in degrees from
    +x toward +y (clockwise on screen), in [-90, 90). That is OpenCV's ``RotatedRect`` convention
    ``((cx, cy), (width, height), angle)`` (width runs along the angle). ``categories``:
    ``[{"id": 1, "name": "grasp"}]``. Coordinates are ours, with no half-pixel shift: tools that put
    the origin at the top-left pixel's outer corner should add 0.5 to x and y.

Exported file layout (:func:`export_labels`): ``<out>/<split>/<sequence>/<frame:04d>.txt`` (Cornell,
drop-in for ``labels_manual/``) or ``<out>/<split>/<sequence>/<frame:04d>_grasps.txt`` (Jacquard),
one file per frame with at least one kept rectangle; ``<out>/annotations.json`` (COCO).
"""

from __future__ import annotations

import json
import math
import re
import warnings
from pathlib import Path
from typing import Iterable

import numpy as np
import pandas as pd

from autograsp import rect as R
from autograsp.io.images import BadInput
from autograsp.io.importer import natural_key, staged_dir, write_text_atomic

FORMATS = ("cornell", "jacquard", "coco")
IMPORT_FORMATS = ("cornell", "jacquard")

#: A Cornell group of 4 points is a rectangle when opposite sides differ by at most SIDE_TOL of the
#: longer one and every corner is within ANGLE_TOL_DEG of 90 degrees, or (for small labels) by no more
#: than ABS_TOL_PX explains: corners rounded to whole pixels (as many converters write them) move a
#: side by up to sqrt(2) px; with 1.5 px, 1 in 5000 random integer-rounded rectangles is refused.
SIDE_TOL = 0.05
ANGLE_TOL_DEG = 5.0
ABS_TOL_PX = 1.5

GRASP_COLUMNS = ("pair_id", "split", "sequence", "frame", "rgb_path") + R.COLUMNS
QA_COLUMNS = ("pair_id", "keep")

_DIGITS = re.compile(r"\d+")


# --- text helpers --------------------------------------------------------------------------------


def _read_text(path: Path) -> str:
    if not path.is_file():
        raise BadInput(f"{path}: missing label file")
    data = path.read_bytes()
    if b"\x00" in data:
        raise BadInput(f"{path}: binary file (NUL bytes), expected a text label file")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise BadInput(f"{path}: not UTF-8 text ({e.reason} at byte {e.start})") from e


def _number(tok: str, path: Path, n: int, allow_nan: bool) -> float:
    try:
        v = float(tok)
    except ValueError as e:
        raise BadInput(f"{path}:{n}: not a number: {tok!r}") from e
    if math.isinf(v) or (math.isnan(v) and not allow_nan):
        raise BadInput(f"{path}:{n}: value must be finite, got {tok!r}")
    return v


def _finite_rects(rects, what: str) -> np.ndarray:
    r = R.as_rects(rects)
    if not np.isfinite(r).all():
        raise ValueError(f"{what}: rectangles with NaN or Inf values")
    if len(r) and (r[:, 3:5] <= 0).any():
        raise ValueError(f"{what}: rectangles need w > 0 and h > 0")
    return r


# --- Cornell -------------------------------------------------------------------------------------


def rectangle_defect(quad, side_tol: float = SIDE_TOL, angle_tol_deg: float = ANGLE_TOL_DEG,
                     abs_tol_px: float = ABS_TOL_PX) -> str | None:
    """Why 4 points are not a rectangle, or None when they are one.

    Parameters
    ----------
    quad : array_like, shape (4, 2)
        Corners ``p0..p3`` in order around the rectangle, px.
    side_tol : float
        Allowed relative difference of opposite sides (share of the longer one).
    angle_tol_deg : float
        Allowed deviation of each corner from 90 degrees.
    abs_tol_px : float
        Rounding allowance: sides may also differ by this many px, and a corner may be off by the angle
        this many px make over the shorter adjacent side.

    Returns
    -------
    str or None
        A short reason (naming corners ``p0..p3``) or None.

    Examples
    --------
    >>> rectangle_defect([[0, 0], [40, 0], [40, 10], [0, 10]]) is None
    True
    >>> rectangle_defect([[0, 0], [40, 0], [40, 10], [0, 10.5]]) is None  # within the tolerance
    True
    >>> rectangle_defect([[0, 0], [40, 0], [40, 10], [0, 30]])
    'opposite sides p0-p1 and p2-p3 are 40.0 and 44.7 px long'
    """
    q = np.asarray(quad, dtype=np.float64).reshape(4, 2)
    e = np.roll(q, -1, axis=0) - q  # e[i] = p(i+1) - p(i)
    L = np.linalg.norm(e, axis=1)
    names = ["p0-p1", "p1-p2", "p2-p3", "p3-p0"]
    if L.min() <= 1e-9:
        return f"side {names[int(L.argmin())]} has length 0"
    for a, b in ((0, 2), (1, 3)):
        if abs(L[a] - L[b]) > max(side_tol * max(L[a], L[b]), abs_tol_px):
            return f"opposite sides {names[a]} and {names[b]} are {L[a]:.1f} and {L[b]:.1f} px long"
    for i in range(4):
        u, v = -e[i - 1], e[i]  # the two sides meeting at p_i
        cos = float(np.dot(u, v) / (L[i - 1] * L[i]))
        dev = math.degrees(math.asin(min(1.0, abs(cos))))
        allowed = max(angle_tol_deg, math.degrees(math.atan(abs_tol_px / min(L[i - 1], L[i]))))
        if dev > allowed:
            return f"corner p{i} is {math.degrees(math.acos(max(-1.0, min(1.0, cos)))):.1f} degrees, not 90"
    return None


def read_cornell(path, side_tol: float = SIDE_TOL, angle_tol_deg: float = ANGLE_TOL_DEG,
                 abs_tol_px: float = ABS_TOL_PX) -> np.ndarray:
    """Read a Cornell 4-corner file into rectangles, strictly.

    Parameters
    ----------
    path : path-like
        UTF-8 text, ``x y`` (white space, e.g. tabs) per line, 4 lines per rectangle; blank lines are
        ignored.
    side_tol, angle_tol_deg, abs_tol_px : float
        How far a group of 4 may be from a rectangle, see :func:`rectangle_defect`.

    Returns
    -------
    numpy.ndarray, shape (N, 5), float64
        ``x, y, theta, w, h`` (px, degrees), in file order.

    Raises
    ------
    BadInput (a ValueError)
        Naming ``file:line`` and the reason: not UTF-8 text, not two numbers on a line, an infinite
        coordinate, a group that is not a rectangle, a point count that is not a multiple of 4.

    Warns
    -----
    UserWarning
        For each file with rectangles holding NaN (skipped, as the Cornell dataset's own files need).
    """
    path = Path(path)
    pts, lines = [], []
    for n, line in enumerate(_read_text(path).splitlines(), 1):
        parts = line.split()
        if not parts:
            continue
        if len(parts) != 2:
            raise BadInput(f"{path}:{n}: expected 'x y', got {line.strip()!r}")
        pts.append((_number(parts[0], path, n, True), _number(parts[1], path, n, True)))
        lines.append(n)
    extra = len(pts) % 4
    hint = (f" (the file has {len(pts)} points, not a multiple of 4: a line is missing or extra at or "
            f"before this group)") if extra else ""
    quads, skipped = [], 0
    for g in range(len(pts) // 4):
        q = np.asarray(pts[4 * g: 4 * g + 4])
        ln = lines[4 * g: 4 * g + 4]
        if np.isnan(q).any():
            skipped += 1
            continue
        why = rectangle_defect(q, side_tol, angle_tol_deg, abs_tol_px)
        if why:
            raise BadInput(f"{path}:{ln[0]}: lines {ln[0]}-{ln[3]} are not a rectangle: {why}{hint}")
        quads.append(q)
    if extra:
        raise BadInput(f"{path}:{lines[-extra]}: {len(pts)} points is not a multiple of 4 "
                       f"(the last {extra} point(s), from line {lines[-extra]}, make no rectangle)")
    if skipped:
        warnings.warn(f"{path}: skipped {skipped} rectangle(s) with NaN coordinates", stacklevel=2)
    return R.from_corners(np.asarray(quads)) if quads else np.zeros((0, 5))


def format_cornell(rects) -> str:
    """Rectangles (N, 5) -> Cornell text, 4 lines ``x y`` (3 decimals) per rectangle."""
    q = R.to_corners(_finite_rects(rects, "Cornell writer"))
    lines = [f"{x:.3f} {y:.3f}" for quad in q for x, y in quad]
    return "\n".join(lines) + ("\n" if lines else "")


def write_cornell(path, rects) -> None:
    """Write rectangles (N, 5) as a Cornell file, atomically (temp file + ``os.replace``)."""
    write_text_atomic(path, format_cornell(rects))


# --- Jacquard ------------------------------------------------------------------------------------


def to_jacquard(rects) -> np.ndarray:
    """Our rectangles (N, 5) -> Jacquard rows (N, 5) ``x, y, theta, w_J, h_J`` (see the module docstring).

    >>> to_jacquard([[100, 50, 30, 10, 40]]).tolist()
    [[100.0, 50.0, 30.0, 40.0, 10.0]]
    """
    r = R.as_rects(rects)
    return np.stack([r[:, 0], r[:, 1], R.wrap_angle(r[:, 2]), r[:, 4], r[:, 3]], axis=1)


def from_jacquard(rows) -> np.ndarray:
    """Jacquard rows (N, 5) ``x, y, theta, w_J (opening), h_J (jaws)`` -> our rectangles (N, 5)."""
    j = R.as_rects(rows)
    return np.stack([j[:, 0], j[:, 1], R.wrap_angle(j[:, 2]), j[:, 4], j[:, 3]], axis=1)


def read_jacquard(path) -> np.ndarray:
    """Read a Jacquard ``*_grasps.txt`` into our rectangles (N, 5), strictly.

    Each non-blank line must be 5 finite numbers separated by ``;`` with positive opening and jaw
    size; otherwise BadInput naming ``file:line``.
    """
    path = Path(path)
    rows = []
    for n, line in enumerate(_read_text(path).splitlines(), 1):
        if not line.strip():
            continue
        parts = [p.strip() for p in line.strip().split(";")]
        if len(parts) != 5:
            raise BadInput(f"{path}:{n}: expected 'x;y;theta;w;h', got {line.strip()!r}")
        row = [_number(p, path, n, False) for p in parts]
        if row[3] <= 0 or row[4] <= 0:
            raise BadInput(f"{path}:{n}: opening and jaw size must be > 0, got {line.strip()!r}")
        rows.append(row)
    return from_jacquard(rows) if rows else np.zeros((0, 5))


def format_jacquard(rects) -> str:
    """Our rectangles (N, 5) -> Jacquard text, one ``x;y;theta;w;h`` line (3 decimals) per grasp."""
    j = to_jacquard(_finite_rects(rects, "Jacquard writer"))
    lines = [";".join(f"{v:.3f}" for v in row) for row in j]
    return "\n".join(lines) + ("\n" if lines else "")


def write_jacquard(path, rects) -> None:
    """Write rectangles (N, 5) as a Jacquard file, atomically."""
    write_text_atomic(path, format_jacquard(rects))


def read_labels(path, fmt: str) -> np.ndarray:
    """Read one label file of format ``fmt`` (``cornell`` | ``jacquard``) into rectangles (N, 5)."""
    if fmt == "cornell":
        return read_cornell(path)
    if fmt == "jacquard":
        return read_jacquard(path)
    raise BadInput(f"label format must be one of {', '.join(IMPORT_FORMATS)}, got {fmt!r}")


# --- COCO ----------------------------------------------------------------------------------------


def coco_dataset(images: list[dict], rects: list[np.ndarray]) -> dict:
    """Build a COCO detection dataset (see the module docstring for every field).

    Parameters
    ----------
    images : list of dict
        ``file_name`` (str), ``width``, ``height`` (int px), one per image, in output order.
    rects : list of numpy.ndarray, each shape (N_i, 5)
        The rectangles of each image (ours: x, y, theta, w, h).

    Returns
    -------
    dict
        ``{"images", "annotations", "categories"}``; ids count from 1 in the given order.
    """
    if len(images) != len(rects):
        raise ValueError(f"{len(images)} images but {len(rects)} rectangle sets")
    imgs, anns = [], []
    for i, (im, rs) in enumerate(zip(images, rects), 1):
        imgs.append({"id": i, "file_name": str(im["file_name"]), "width": int(im["width"]),
                     "height": int(im["height"])})
        r = _finite_rects(rs, str(im["file_name"]))
        for rect, quad in zip(r, R.to_corners(r)):
            x0, y0 = quad.min(axis=0)
            x1, y1 = quad.max(axis=0)
            anns.append({
                "id": len(anns) + 1, "image_id": i, "category_id": 1,
                "bbox": [float(x0), float(y0), float(x1 - x0), float(y1 - y0)],
                "area": float(rect[3] * rect[4]),
                "segmentation": [[float(v) for v in quad.reshape(-1)]],
                "iscrowd": 0,
                "rbox": [float(rect[0]), float(rect[1]), float(rect[4]), float(rect[3]),
                         float(R.wrap_angle(rect[2]))],
            })
    return {"images": imgs, "annotations": anns, "categories": [{"id": 1, "name": "grasp"}]}


def _image_size(path: Path) -> tuple[int, int]:
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as im:  # reads the header only
            return im.size
    except FileNotFoundError as e:
        raise BadInput(f"{path}: missing RGB frame") from e
    except (UnidentifiedImageError, OSError) as e:
        raise BadInput(f"{path}: unreadable image ({e})") from e


# --- export and import ---------------------------------------------------------------------------


def check_columns(df: pd.DataFrame, columns: Iterable[str], name: str) -> None:
    """Raise BadInput naming ``name`` (a file or table) and the missing column(s)."""
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise BadInput(f"{name}: missing column(s) {', '.join(missing)}")


def _safe_part(s, what: str) -> str:
    s = str(s)
    if not s or s in (".", "..") or "/" in s or "\\" in s:
        raise BadInput(f"grasps table: {what} {s!r} cannot be a folder name")
    return s


def export_labels(grasps_df: pd.DataFrame, qa_df: pd.DataFrame, out_dir, fmt: str, root,
                  force: bool = False) -> dict:
    """Export the rectangles of the pairs QA kept as Cornell, Jacquard or COCO files.

    Parameters
    ----------
    grasps_df : pandas.DataFrame
        ``data/grasps.parquet``: pair_id, split, sequence, frame (int), rgb_path, x, y, theta, w, h.
    qa_df : pandas.DataFrame
        ``data/qa.parquet``: pair_id, keep (bool). Pairs absent from it count as not kept.
    out_dir : path-like
        Output folder; layout in the module docstring.
    fmt : {"cornell", "jacquard", "coco"}
    root : path-like
        Folder the ``rgb_path`` values are relative to (the repository root); COCO reads image sizes
        from there.
    force : bool
        Cornell/Jacquard: replace a non-empty ``out_dir``; COCO: overwrite ``annotations.json``.
        Otherwise those cases raise BadInput before anything is written.

    Returns
    -------
    dict
        ``{"frames": int, "rectangles": int, "path": str}`` (path: the folder or the JSON file).
    """
    if fmt not in FORMATS:
        raise BadInput(f"export format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    check_columns(grasps_df, GRASP_COLUMNS, "grasps table")
    check_columns(qa_df, QA_COLUMNS, "qa table")
    dup = qa_df["pair_id"][qa_df["pair_id"].duplicated()]
    if len(dup):
        raise BadInput(f"qa table: pair_id {dup.iloc[0]!r} appears more than once")
    kept = set(qa_df.loc[qa_df["keep"].astype(bool), "pair_id"])
    g = grasps_df[grasps_df["pair_id"].isin(kept)]
    vals = R.from_frame(g)
    bad = ~np.isfinite(vals).all(axis=1)
    if bad.any():
        raise BadInput(f"grasps table: pair {g['pair_id'].iloc[int(np.argmax(bad))]!r} has NaN or Inf values")
    groups = []
    for (split, seq, frame), df in g.groupby(["split", "sequence", "frame"], sort=False):
        paths = df["rgb_path"].unique()
        if len(paths) != 1:
            raise BadInput(f"grasps table: frame {split}/{seq}/{int(frame)} has several rgb_path values")
        groups.append((_safe_part(split, "split"), _safe_part(seq, "sequence"), int(frame), str(paths[0]),
                       R.from_frame(df)))
    groups.sort(key=lambda t: (natural_key(t[0]), natural_key(t[1]), t[2]))
    n_rects = sum(len(t[4]) for t in groups)
    out = Path(out_dir)
    if fmt == "coco":
        target = out / "annotations.json"
        if target.exists() and not force:
            raise BadInput(f"{target}: exists; use --force (force=True) to overwrite it")
        images = []
        for split, seq, frame, rgb_path, _ in groups:
            w, h = _image_size(Path(root) / rgb_path)
            images.append({"file_name": rgb_path, "width": w, "height": h})
        ds = coco_dataset(images, [t[4] for t in groups])
        write_text_atomic(target, json.dumps(ds, indent=1) + "\n")
        return {"frames": len(groups), "rectangles": n_rects, "path": str(target)}
    fmt_text, suffix = (format_cornell, ".txt") if fmt == "cornell" else (format_jacquard, "_grasps.txt")
    with staged_dir(out, force) as tmp:
        for split, seq, frame, _, rs in groups:
            p = tmp / split / seq / f"{frame:04d}{suffix}"
            p.parent.mkdir(parents=True, exist_ok=True)
            p.write_text(fmt_text(rs), encoding="utf-8")
    return {"frames": len(groups), "rectangles": n_rects, "path": str(out)}


def frame_number(path) -> int:
    """Frame number of a label file: the first run of digits in its name.

    >>> frame_number("0012.txt"), frame_number("3_grasps.txt"), frame_number("pcd0100cpos.txt")
    (12, 3, 100)
    """
    m = _DIGITS.search(Path(path).name)
    if not m:
        raise BadInput(f"{path}: no frame number in the file name (expected e.g. 0003.txt)")
    return int(m.group())


def import_labels(src_files_or_dir, seq_dir, fmt: str, force: bool = False) -> list[Path]:
    """Convert label files into ``<seq_dir>/labels_manual/NNNN.txt`` (Cornell, our manual labels).

    Parameters
    ----------
    src_files_or_dir : path-like or list of path-like
        Label files, or one folder whose ``*.txt`` files are taken. Each file's frame number is the
        first run of digits in its name (``0003.txt``, ``3_grasps.txt`` -> frame 3).
    seq_dir : path-like
        A recording ``<raw_dir>/<split>/<seq>`` with ``camera.json`` and ``rgb/NNNN.png``.
    fmt : {"cornell", "jacquard"}
    force : bool
        Overwrite existing ``labels_manual`` files of the same frames (others are left alone).

    Returns
    -------
    list of Path
        The files written, by frame.

    Raises
    ------
    BadInput
        Before anything is written, when a file does not parse, two files name the same frame, the
        frame is not in the recording, a rectangle centre lies outside the image, or a target exists
        and ``force`` is False.
    """
    from autograsp.io.camera import read_camera

    if fmt not in IMPORT_FORMATS:
        raise BadInput(f"import format must be one of {', '.join(IMPORT_FORMATS)}, got {fmt!r}")
    seq = Path(seq_dir)
    cam = read_camera(seq / "camera.json")
    if isinstance(src_files_or_dir, (str, Path)):
        src = Path(src_files_or_dir)
        files = sorted(src.glob("*.txt"), key=lambda p: natural_key(p.name)) if src.is_dir() else [src]
    else:
        files = [Path(p) for p in src_files_or_dir]
    if not files:
        raise BadInput(f"{src_files_or_dir}: no label files (*.txt)")
    by_frame: dict[int, tuple[Path, np.ndarray]] = {}
    for f in files:
        k = frame_number(f)
        if k in by_frame:
            raise BadInput(f"{f}: frame {k} also given by {by_frame[k][0]}")
        if not (seq / "rgb" / f"{k:04d}.png").is_file():
            raise BadInput(f"{f}: frame {k} is not in {seq} (no rgb/{k:04d}.png)")
        rects = read_labels(f, fmt)
        outside = (rects[:, 0] < -0.5) | (rects[:, 0] > cam.width - 0.5) | \
                  (rects[:, 1] < -0.5) | (rects[:, 1] > cam.height - 0.5)
        if outside.any():
            x, y = rects[int(np.argmax(outside)), :2]
            raise BadInput(f"{f}: rectangle centre ({x:.1f}, {y:.1f}) lies outside the "
                           f"{cam.width}x{cam.height} image of {seq}")
        by_frame[k] = (f, rects)
    targets = {k: seq / "labels_manual" / f"{k:04d}.txt" for k in sorted(by_frame)}
    existing = [t for t in targets.values() if t.exists()]
    if existing and not force:
        raise BadInput(f"{existing[0]}: labels exist ({len(existing)} file(s)); use --force to overwrite")
    for k, t in targets.items():
        write_cornell(t, by_frame[k][1])
    return list(targets.values())
