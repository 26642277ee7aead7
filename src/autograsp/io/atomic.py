"""All-or-nothing writes: the one place where a file or a folder is written beside its target and renamed.

A reader (another stage, DVC hashing an output, a person) never sees half a file, and a failure midway
(an exception, Ctrl-C) leaves the old file or folder as it was and no temporary behind. The format writers
build on these: :func:`autograsp.io.tables.write_table` and ``write_json``, :func:`autograsp.io.images.write_png`,
:func:`autograsp.io.camera.write_camera`.

* :func:`atomic_path` yields a temporary path in the target's folder for a writer that wants a path
  (``pyarrow.parquet.write_table``, ``matplotlib``'s ``savefig``) and renames it onto the
  target when the block ends without an exception.
* :func:`atomic_named_path` does the same with a temporary of the target's own name (in a fresh hidden
  folder beside it), for a writer that records its file's name in the bytes: ``torch.save`` names the
  zip's root folder after the file's stem, so a random temporary name would change every checkpoint.
* :func:`write_bytes_atomic` and :func:`write_text_atomic` (UTF-8, ``\\n`` line ends) write one file.
* :func:`staged_dir` builds a whole folder (a recording, a label export) and swaps it in at the end.
* :func:`write_files_atomic` writes several files all or none (an import's ``labels_manual/NNNN.txt``).

Temporaries are named ``.<name>.<random>.tmp`` (or another ``suffix``) (``.old`` for a folder set aside) in the target's own
folder, so the final ``os.replace`` is a rename on one file system. Files are made ``0o644`` and folders
``0o755`` whatever ``tempfile`` created them with. No ``fsync``: the guarantee is against a crashed or
interrupted process, not a power cut.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from autograsp.io.errors import BadInput

FILE_MODE = 0o644
DIR_MODE = 0o755


@contextmanager
def atomic_path(path, suffix: str = ".tmp") -> Iterator[Path]:
    """Yield a fresh temporary file path beside ``path``; on a clean exit it is renamed onto ``path``.

    ``suffix`` ends the temporary's name: ``".tmp.png"`` for a writer that picks the format from the name
    (``savefig`` without ``format=``, ``cv2.imwrite``). Creates the parent folders. On an exception inside the block the temporary is removed and ``path`` is
    left as it was (absent, or the old file).

    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> with atomic_path(d / "a.txt") as tmp:
    ...     _ = tmp.write_text("hello")
    ...     (d / "a.txt").exists()
    False
    >>> (d / "a.txt").read_text(), sorted(p.name for p in d.iterdir())
    ('hello', ['a.txt'])
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        os.chmod(tmp, FILE_MODE)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


@contextmanager
def atomic_named_path(path) -> Iterator[Path]:
    """Yield ``<hidden folder beside path>/<path's name>``; on a clean exit it is renamed onto ``path``.

    For writers whose bytes depend on the file's name (``torch.save``: the zip's root folder is the file's
    stem), so the output is the same as a direct write to ``path``. On an exception inside the block the
    folder is removed and ``path`` is left as it was. Creates the parent folders.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    folder = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent))
    try:
        tmp = folder / path.name
        yield tmp
        os.chmod(tmp, FILE_MODE)
        os.replace(tmp, path)
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def write_bytes_atomic(path, data: bytes) -> None:
    """Write ``data`` to ``path`` (a temporary file beside it, then ``os.replace``); creates the folders."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def write_text_atomic(path, text: str) -> None:
    """Write ``text`` as UTF-8 with ``\\n`` line ends to ``path``, atomically; creates the folders."""
    write_bytes_atomic(path, text.encode("utf-8"))


def _is_nonempty_dir(p: Path) -> bool:
    return p.is_dir() and any(p.iterdir())


def check_out_dir(out, force: bool) -> Path:
    """Refuse ``out`` as a folder to (re)create: a file, or a non-empty folder without ``force``.

    Raises
    ------
    BadInput
        Naming ``out`` and the reason (and ``--force`` for a non-empty folder).
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise BadInput(f"{out}: exists and is not a folder")
    if _is_nonempty_dir(out) and not force:
        raise BadInput(f"{out}: folder is not empty; use --force (force=True) to replace it")
    return out


def _swap_in(tmp: Path, out: Path) -> None:
    """Rename folder ``tmp`` onto ``out``; an existing ``out`` is set aside first and removed after."""
    old = None
    if out.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".old", dir=out.parent))
        try:
            os.replace(out, old)  # onto the empty placeholder: allowed for directories on POSIX
        except BaseException:
            old.rmdir()
            raise
    try:
        os.replace(tmp, out)
    except BaseException:
        if old is not None:
            os.replace(old, out)
        raise
    if old is not None:
        shutil.rmtree(old)


@contextmanager
def staged_dir(out, force: bool) -> Iterator[Path]:
    """Yield a fresh temporary sibling of folder ``out``; on a clean exit it replaces ``out``.

    Parameters
    ----------
    out : path-like
        The folder to (re)create.
    force : bool
        Replace ``out`` if it exists and is not empty; otherwise that case raises :class:`BadInput`
        before anything is written (:func:`check_out_dir`).

    Notes
    -----
    On an exception inside the ``with`` block the temporary folder is removed and ``out`` is left as it
    was. The swap is two renames (old aside, new in), so another process could briefly see ``out``
    missing, never half-written.
    """
    out = check_out_dir(out, force)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent))
    try:
        yield tmp
        os.chmod(tmp, DIR_MODE)
        _swap_in(tmp, out)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


def write_files_atomic(files: dict) -> None:
    """Write several text files (``{path: text}``, UTF-8) all or none.

    Every file is first written to a temporary beside its target (as :func:`atomic_path`); only when all
    are written are they renamed onto their targets. A failure before the renames leaves every target as
    it was; a rename that fails midway puts back the targets already replaced (their old bytes, or absent).
    Creates the parent folders.
    """
    staged: list[tuple[Path, Path]] = []
    try:
        for path, text in files.items():
            path = Path(path)
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
            with os.fdopen(fd, "wb") as f:
                f.write(text.encode("utf-8"))
            os.chmod(name, FILE_MODE)
            staged.append((Path(name), path))
        done: list[tuple[Path, bytes | None]] = []
        try:
            for tmp, path in staged:
                old = path.read_bytes() if path.is_file() else None
                os.replace(tmp, path)
                done.append((path, old))
        except BaseException:
            for path, old in reversed(done):
                if old is None:
                    path.unlink(missing_ok=True)
                else:
                    write_bytes_atomic(path, old)
            raise
    finally:
        for tmp, _ in staged:
            tmp.unlink(missing_ok=True)
