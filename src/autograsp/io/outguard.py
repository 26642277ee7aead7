"""Which output folders a command may (re)create: never one that holds what the user would lose.

``--force`` replaces only what this tool wrote. :func:`check_out` refuses, before any work, an OUT that

* is, contains or lies inside a recording (a folder with ``camera.json`` and ``rgb/``): one named as the command's input,
  or any found on disk above or below OUT (``import frames|bag`` may replace OUT itself when it is a
  recording: that is what they write);
* is or contains one of the command's input files or folders;
* is or contains the current folder or its ``data/``, or is, contains or lies inside its ``.git``.

Paths are compared after resolving symlinks, so a link to a recording is that recording. The replacement
itself is :func:`autograsp.io.atomic.staged_dir` (built beside OUT, swapped in when complete).
"""

from __future__ import annotations

import os
from pathlib import Path

from autograsp.io.errors import BadInput

#: how many folders below OUT are searched for a recording (``camera.json``) before OUT is replaced; a
#: recording tree of 10,000 sequences is far beyond any OUT this tool writes (a label export, a recording)
MAX_SCAN_DIRS = 10_000


def _real(p) -> Path:
    return Path(os.path.realpath(Path(p).expanduser()))


def _within(inner: Path, outer: Path) -> bool:
    """Whether ``inner`` is ``outer`` or lies below it (both resolved)."""
    return inner == outer or outer in inner.parents


def is_recording(d: Path) -> bool:
    """Whether folder ``d`` is a recording: ``camera.json`` beside an ``rgb/`` folder (docs/design.md section 3)."""
    return (d / "camera.json").is_file() and (d / "rgb").is_dir()


def _recordings_below(out: Path, skip_self: bool) -> Path | None:
    """The first recording at or below ``out`` (``out`` itself skipped if ``skip_self``)."""
    for n, (d, dirs, files) in enumerate(os.walk(out)):
        dirs.sort()
        if "camera.json" in files and "rgb" in dirs and not (skip_self and Path(d) == out):
            return Path(d)
        if n >= MAX_SCAN_DIRS:
            raise BadInput(f"{out}: more than {MAX_SCAN_DIRS} folders below it; not replacing it")
    return None


def check_out(
    out, *, inputs=(), recordings=(), may_be_recording: bool = False, what: str = "--out", replaces: bool = True
) -> Path:
    """Refuse ``out`` as a folder to write or replace when that would lose something (see the module doc).

    Parameters
    ----------
    out : path-like
        The output folder (need not exist).
    inputs : iterable of path-like
        The command's input files and folders: OUT may not be or contain one.
    recordings : iterable of path-like
        Recordings (or raw folders of them) the command reads: OUT may not be, contain or lie inside one.
    may_be_recording : bool
        OUT itself may be a recording (``import frames|bag`` replace an earlier import of theirs).
    what : str
        The option named in messages.
    replaces : bool
        OUT is replaced whole (``staged_dir``). False: one file is written into it (a CVAT / Label Studio /
        COCO export), so only an OUT that is or lies inside a recording is refused.

    Returns
    -------
    Path
        ``out`` unchanged.

    Raises
    ------
    BadInput
        ``<out>: <reason>`` naming what would be lost.
    """
    o = _real(out)
    if not replaces:
        for r in [*map(_real, recordings), *(p for p in (o, *o.parents) if is_recording(p))]:
            if _within(o, r):
                raise BadInput(f"{out}: {what} {'is' if o == r else 'lies inside'} the recording {r}; write elsewhere")
        return Path(out)
    cwd = _real(Path.cwd())
    for p, name in ((cwd, "the current folder"), (cwd / "data", "the project's data/"), (cwd / ".git", ".git")):
        if _within(p, o) or (name == ".git" and _within(o, p)):
            raise BadInput(f"{out}: {what} would replace {name}; give a new or an export folder")
    for p in recordings:
        r = _real(p)
        if _within(r, o) or _within(o, r):
            rel = "is" if r == o else ("contains" if _within(r, o) else "lies inside")
            raise BadInput(f"{out}: {what} {rel} the input recording {p}; write elsewhere")
    for p in inputs:
        if _within(_real(p), o):
            raise BadInput(f"{out}: {what} {'is' if _real(p) == o else 'contains'} the input {p}; write elsewhere")
    for parent in o.parents:
        if is_recording(parent):
            raise BadInput(f"{out}: {what} lies inside the recording {parent}; write elsewhere")
    if o.is_dir():
        rec = _recordings_below(o, skip_self=may_be_recording)
        if rec is not None:
            rel = "is" if rec == o else f"contains ({rec})"
            raise BadInput(f"{out}: {what} {rel} a recording (camera.json, rgb/), which --force would delete")
    return Path(out)
