"""Export the kept auto labels in any format; import a tool's labels as a recording's manual labels."""

from __future__ import annotations

import os
import re
from dataclasses import replace
from pathlib import Path, PurePosixPath
from typing import Iterable

import numpy as np
import pandas as pd

from autograsp.core import rect as R
from autograsp.io.atomic import staged_dir, write_files_atomic, write_text_atomic
from autograsp.io.images import BadInput
from autograsp.io.importer import natural_key
from autograsp.io.labelformats import _registry
from autograsp.io.outguard import check_out
from autograsp.io.labelformats._base import DatasetFormat, FrameLabels

GRASP_COLUMNS = ("pair_id", "split", "sequence", "frame", "rgb_path") + R.COLUMNS
QA_COLUMNS = ("pair_id", "keep")

_DIGITS = re.compile(r"\d+")


def read_labels(path, fmt: str) -> np.ndarray:
    """Read one label file of a per-frame format (``cornell`` | ``jacquard`` ...) into rectangles (N, 5)."""
    f = _registry.get(fmt, "import")
    if isinstance(f, DatasetFormat):
        raise BadInput(f"{path}: {fmt} is a whole-export format; use import_labels")
    return f.read(Path(path))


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


def _image_size(path: Path) -> tuple[int, int]:
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as im:  # reads the header only
            return im.size
    except FileNotFoundError as e:
        raise BadInput(f"{path}: missing RGB frame") from e
    except (UnidentifiedImageError, OSError) as e:
        raise BadInput(f"{path}: unreadable image ({e})") from e


def kept_frames(grasps_df: pd.DataFrame, qa_df: pd.DataFrame) -> list[FrameLabels]:
    """The frames of the pairs QA kept, with their rectangles, in natural split/sequence/frame order.

    BadInput naming the table on a missing column, a duplicated QA pair, a NaN/Inf rectangle, a frame
    with several ``rgb_path`` values or a split/sequence that cannot be a folder name.
    """
    check_columns(grasps_df, GRASP_COLUMNS, "grasps table")
    check_columns(qa_df, QA_COLUMNS, "qa table")
    dup = qa_df["pair_id"][qa_df["pair_id"].duplicated()]
    if len(dup):
        raise BadInput(f"qa table: pair_id {dup.iloc[0]!r} appears more than once")
    kept = set(qa_df.loc[qa_df["keep"].astype(bool), "pair_id"])
    g = grasps_df[grasps_df["pair_id"].isin(kept)]
    bad = ~np.isfinite(R.from_frame(g)).all(axis=1)
    if bad.any():
        raise BadInput(f"grasps table: pair {g['pair_id'].iloc[int(np.argmax(bad))]!r} has NaN or Inf values")
    frames = []
    for (split, seq, frame), df in g.groupby(["split", "sequence", "frame"], sort=False):
        paths = df["rgb_path"].unique()
        if len(paths) != 1:
            raise BadInput(f"grasps table: frame {split}/{seq}/{int(frame)} has several rgb_path values")
        frames.append(
            FrameLabels(
                _safe_part(split, "split"), _safe_part(seq, "sequence"), int(frame), str(paths[0]), R.from_frame(df)
            )
        )
    frames.sort(key=lambda f: (natural_key(f.split), natural_key(f.sequence), f.frame))
    return frames


def _recordings(frames: list[FrameLabels], root) -> list[str]:
    """The recording folders (``<root>/<rgb_path>/../..``) the exported frames come from."""
    return sorted({str((Path(root) / fr.rgb_path).parent.parent) for fr in frames})


def export_labels(grasps_df: pd.DataFrame, qa_df: pd.DataFrame, out_dir, fmt: str, root, force: bool = False) -> dict:
    """Export the rectangles of the pairs QA kept in format ``fmt``.

    Parameters
    ----------
    grasps_df : pandas.DataFrame
        ``data/grasps.parquet``: pair_id, split, sequence, frame (int), rgb_path, x, y, theta, w, h.
    qa_df : pandas.DataFrame
        ``data/qa.parquet``: pair_id, keep (bool). Pairs absent from it count as not kept.
    out_dir : path-like
        Output folder. A per-frame format writes ``<out>/<split>/<sequence>/<frame:04d><suffix>`` (one
        file per frame with at least one kept rectangle), a whole-export format ``<out>/<filename>``
        (``annotations.json`` COCO, ``annotations.xml`` CVAT, ``tasks.json`` Label Studio).
    fmt : str
        A name of :data:`autograsp.io.labelformats.FORMATS`.
    root : path-like
        Folder the ``rgb_path`` values are relative to (the repository root); whole-export formats read
        the image sizes from there.
    force : bool
        Replace a non-empty ``out_dir`` (per-frame) or overwrite the one file (whole-export); otherwise
        those cases raise BadInput before anything is written. A per-frame ``out_dir`` that is, holds or
        lies in a recording (the exported ones included), the current folder, its ``data/`` or ``.git`` is
        refused even so (:func:`autograsp.io.outguard.check_out`); the new folder is built beside it and
        swapped in when complete.

    Returns
    -------
    dict
        ``{"frames": int, "rectangles": int, "path": str}`` (path: the folder or the file).
    """
    f = _registry.get(fmt, "export")
    frames = kept_frames(grasps_df, qa_df)
    n_rects = sum(len(fr.rects) for fr in frames)
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise BadInput(f"{out}: exists and is not a folder (--out names the folder to write into)")
    if isinstance(f, DatasetFormat):
        target = out / f.filename
        if target.is_dir() or target.is_symlink():
            raise BadInput(f"{target}: is a folder or a symlink, not a {f.name} file to overwrite")
        check_out(out, recordings=_recordings(frames, root), replaces=False)
        if target.exists() and not force:
            raise BadInput(f"{target}: exists; use --force (force=True) to overwrite it")
        sized = [
            replace(fr, width=s[0], height=s[1])
            for fr, s in ((fr, _image_size(Path(root) / fr.rgb_path)) for fr in frames)
        ]
        write_text_atomic(target, f.dumps(sized))
        return {"frames": len(frames), "rectangles": n_rects, "path": str(target)}
    check_out(out, recordings=_recordings(frames, root))
    with staged_dir(out, force) as tmp:
        for fr in frames:
            p = tmp / fr.split / fr.sequence / f"{fr.frame:04d}{f.suffix}"
            p.parent.mkdir(parents=True, exist_ok=True)
            p.write_text(f.format_rects(fr.rects), encoding="utf-8")
    return {"frames": len(frames), "rectangles": n_rects, "path": str(out)}


# --- import --------------------------------------------------------------------------------------


def frame_number(path) -> int:
    """Frame number of a label file: the first run of digits in its name.

    >>> frame_number("0012.txt"), frame_number("3_grasps.txt"), frame_number("pcd0100cpos.txt")
    (12, 3, 100)
    """
    m = _DIGITS.search(Path(path).name)
    if not m:
        raise BadInput(f"{path}: no frame number in the file name (expected e.g. 0003.txt)")
    return int(m.group())


def in_recording(name: str, seq: Path) -> bool:
    """Whether an image ``name`` of a tool's file belongs to the recording ``seq`` (``.../<split>/<seq>``).

    The last folders of the name decide: ``[...]/<split>/<seq>[/rgb]/<file>`` must end with the
    recording's split and sequence (``<seq>[/rgb]/<file>`` its sequence); a bare file name belongs to
    whatever recording it is imported into.

    >>> s = Path("data/raw/train/s1")
    >>> [in_recording(n, s) for n in ("data/raw/train/s1/rgb/0003.png", "s1/0003.png", "0003.png",
    ...                               "test/s1/rgb/0003.png", "train/s2/rgb/0003.png")]
    [True, True, True, False, False]
    """
    dirs = list(PurePosixPath(name.replace("\\", "/")).parts[:-1])
    if dirs and dirs[-1] == "rgb":
        dirs.pop()
    if not dirs:
        return True
    return dirs[-1] == seq.name and (len(dirs) < 2 or dirs[-2] == seq.parent.name)


def _file_frames(f, src, seq: Path) -> dict[int, tuple[str, np.ndarray]]:
    if isinstance(src, (str, Path)):
        s = Path(src)
        files = sorted(s.glob("*.txt"), key=lambda p: natural_key(p.name)) if s.is_dir() else [s]
    else:
        files = [Path(p) for p in src]
    if not files:
        raise BadInput(f"{src}: no label files (*.txt)")
    by_frame: dict[int, tuple[str, np.ndarray]] = {}
    for p in files:
        k = frame_number(p)
        if k in by_frame:
            raise BadInput(f"{p}: frame {k} also given by {by_frame[k][0]}")
        if not (seq / "rgb" / f"{k:04d}.png").is_file():
            raise BadInput(f"{p}: frame {k} is not in {seq} (no rgb/{k:04d}.png)")
        by_frame[k] = (str(p), f.read(p))
    return by_frame


def _one_file(f: DatasetFormat, src) -> Path:
    if not isinstance(src, (str, Path)):
        src = list(src)
        if len(src) != 1:
            raise BadInput(
                f"the {f.name} format reads one file (a {f.filename} or the tool's export), got {len(src)} paths"
            )
        src = src[0]
    p = Path(src)
    if p.is_dir():
        if not (p / f.filename).is_file():
            raise BadInput(f"{p}: a folder without {f.filename}; give the {f.name} file itself")
        p = p / f.filename
    return p


def _dataset_frames(f: DatasetFormat, src, seq: Path, cam) -> dict[int, tuple[str, np.ndarray]]:
    path = _one_file(f, src)
    images = f.read(path)
    mine = [im for im in images if in_recording(im.name, seq)]
    if not mine:
        example = f", e.g. {images[0].name!r}" if images else ""
        raise BadInput(
            f"{path}: no image of {seq.parent.name}/{seq.name} in it ({len(images)} image(s)"
            f"{example}; names must end in <split>/<sequence>/rgb/NNNN.png or be a bare NNNN.png)"
        )
    by_frame: dict[int, tuple[str, np.ndarray]] = {}
    for im in mine:
        if not len(im.rects):
            continue  # no box: not reviewed, or every box deleted (reject the pair in qa/rejects.csv)
        m = _DIGITS.search(PurePosixPath(im.name.replace("\\", "/")).name)
        if not m:
            raise BadInput(f"{im.where}: no frame number in the image name (expected e.g. rgb/0003.png)")
        k = int(m.group())
        if k in by_frame:
            raise BadInput(f"{im.where}: frame {k} also given by {by_frame[k][0]}")
        if not (seq / "rgb" / f"{k:04d}.png").is_file():
            raise BadInput(f"{im.where}: frame {k} is not in {seq} (no rgb/{k:04d}.png)")
        if im.width is not None and (im.width, im.height) != (cam.width, cam.height):
            raise BadInput(
                f"{im.where}: the image is {im.width}x{im.height}, {seq}/camera.json says {cam.width}x{cam.height}"
            )
        by_frame[k] = (im.where, im.rects)
    return by_frame


#: a rectangle side (opening or jaws) longer than this many image diagonals is refused on import: no grasp
#: that long can be seen in the image, and a side of 1e308 px would write corners the Cornell reader refuses
MAX_SIDE_DIAGONALS = 2.0


def _checked_texts(by_frame: dict, cam, seq: Path) -> dict[int, str]:
    """Each frame's Cornell text, after checking every rectangle: finite, centre in the image, sides > 0 and
    at most :data:`MAX_SIDE_DIAGONALS` image diagonals, and the text read back as the same count."""
    import tempfile

    from autograsp.io.labelformats.cornell import format_cornell, read_cornell

    diag = float(np.hypot(cam.width, cam.height))
    texts = {}
    with tempfile.TemporaryDirectory() as tmp:
        for k, (where, rects) in by_frame.items():
            rects = np.asarray(rects, dtype=np.float64).reshape(-1, 5)
            bad = ~np.isfinite(rects).all(axis=1)
            if bad.any():
                raise BadInput(
                    f"{where}: rectangle {int(np.argmax(bad)) + 1} has NaN or infinite values "
                    "(a coordinate beyond the float range?)"
                )
            outside = (
                (rects[:, 0] < -0.5)
                | (rects[:, 0] > cam.width - 0.5)
                | (rects[:, 1] < -0.5)
                | (rects[:, 1] > cam.height - 0.5)
            )
            if outside.any():
                x, y = rects[int(np.argmax(outside)), :2]
                raise BadInput(
                    f"{where}: rectangle centre ({x:.1f}, {y:.1f}) lies outside the "
                    f"{cam.width}x{cam.height} image of {seq}"
                )
            sides = rects[:, 3:5]
            big = ((sides <= 0) | (sides > MAX_SIDE_DIAGONALS * diag)).any(axis=1)
            if big.any():
                w, h = sides[int(np.argmax(big))]
                raise BadInput(
                    f"{where}: rectangle {int(np.argmax(big)) + 1} has sides {w:.4g} x {h:.4g} px; "
                    f"expected > 0 and at most {MAX_SIDE_DIAGONALS:g} x the image's {diag:.0f} px "
                    "diagonal"
                )
            text = format_cornell(rects)
            probe = Path(tmp) / f"{k:04d}.txt"
            probe.write_text(text, encoding="utf-8")
            try:
                again = read_cornell(probe)
            except BadInput as e:
                raise BadInput(f"{where}: its rectangles do not survive the Cornell format ({e})") from e
            if len(again) != len(rects):
                raise BadInput(f"{where}: {len(rects)} rectangle(s) became {len(again)} in the Cornell format")
            texts[k] = text
    return texts


def _targets(seq: Path, frames) -> dict[int, Path]:
    """``seq/labels_manual/NNNN.txt`` per frame; BadInput when labels_manual or a target is a symlink (it
    would be written through, out of the recording) or not a folder / a file."""
    d = seq / "labels_manual"
    if d.is_symlink():
        raise BadInput(f"{d}: is a symlink (to {os.readlink(d)}); labels are written inside the recording only")
    if d.exists() and not d.is_dir():
        raise BadInput(f"{d}: exists and is not a folder")
    targets = {k: d / f"{k:04d}.txt" for k in frames}
    for t in targets.values():
        if t.is_symlink():
            raise BadInput(f"{t}: is a symlink (to {os.readlink(t)}); labels are written inside the recording only")
        if t.exists() and not t.is_file():
            raise BadInput(f"{t}: exists and is not a file")
    return targets


def import_labels(src_files_or_dir, seq_dir, fmt: str, force: bool = False) -> list[Path]:
    """Convert a tool's labels into ``<seq_dir>/labels_manual/NNNN.txt`` (Cornell, our manual labels).

    Parameters
    ----------
    src_files_or_dir : path-like or list of path-like
        Per-frame formats: label files, or one folder whose ``*.txt`` files are taken; each file's frame
        is the first run of digits in its name (``0003.txt``, ``3_grasps.txt`` -> frame 3). Whole-export
        formats (CVAT, Label Studio): the one file the tool exported (or a folder holding its
        ``filename``); its images of this recording are taken (see :func:`in_recording`), each frame
        the first run of digits in the image's file name; images without a rectangle are skipped.
    seq_dir : path-like
        A recording ``<raw_dir>/<split>/<seq>`` with ``camera.json`` and ``rgb/NNNN.png``.
    fmt : str
        A name of :data:`autograsp.io.labelformats.IMPORT_FORMATS`.
    force : bool
        Overwrite existing ``labels_manual`` files of the same frames (others are left alone).

    Returns
    -------
    list of Path
        The files written, by frame.

    Raises
    ------
    BadInput
        Before anything is written, when a file does not parse, two files or images name the same frame,
        the frame is not in the recording, an image's size is not the recording's, a rectangle is not
        finite, its centre lies outside the image or a side is not in (0, :data:`MAX_SIDE_DIAGONALS`
        diagonals], a whole-export file has no image of the recording, ``labels_manual`` or a target is a
        symlink, or a target exists and ``force`` is False. The message names the file (and the image).
        All files are then written or none (:func:`autograsp.io.atomic.write_files_atomic`).
    """
    from autograsp.io.camera import read_camera

    f = _registry.get(fmt, "import")
    seq = Path(seq_dir)
    cam = read_camera(seq / "camera.json")
    if isinstance(f, DatasetFormat):
        by_frame = _dataset_frames(f, src_files_or_dir, seq, cam)
    else:
        by_frame = _file_frames(f, src_files_or_dir, seq)
    texts = _checked_texts(by_frame, cam, seq)
    targets = _targets(seq, sorted(by_frame))
    existing = [t for t in targets.values() if t.exists()]
    if existing and not force:
        raise BadInput(f"{existing[0]}: labels exist ({len(existing)} file(s)); use --force to overwrite")
    write_files_atomic({t: texts[k] for k, t in targets.items()})  # all files or none
    return list(targets.values())
