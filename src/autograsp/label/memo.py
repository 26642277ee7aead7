"""Incremental labelling: each recording's (sequence's) labelling results kept under a key made of
everything they depend on, so that a run after adding one recording labels only that one.

The masks, grasps and propagation steps each work one sequence at a time and depend on nothing outside
it: the bytes of the files the sequence's rows name, the rows themselves (paths, intrinsics, depth
scale), the params blocks the step reads and the code. The key of a step on a sequence is a SHA-256 of
all of these (files and tables by their BLAKE2b), the code as the bytes of every ``.py`` file of the ``autograsp`` package (any edit
invalidates every entry: a stale result can never be returned). The value is what the step returned for
the sequence and the bytes of the mask PNGs it wrote, so a hit gives the same bytes as the computation:
the stages' outputs equal a full run byte for byte (``tests/test_memo.py``).

This is a memo next to DVC, not a DVC output: DVC still decides which stages run (a new recording changes
``ingest.raw_dir``, so masks, grasps and qa run), and inside a stage the memo skips the recordings
labelled before. Where it lives:

- ``AUTOGRASP_CACHE`` (an environment variable): a folder, or ``off`` to label everything anew;
- otherwise ``$XDG_CACHE_HOME/autograsp/labels`` (``~/.cache/autograsp/labels``): shared by the
  clones, worktrees and ``dvc exp run --temp`` copies of a machine (keys hold the content, so sharing
  is safe). Entries are never removed by the project: delete the folder to reclaim the space (about
  the size of the mask PNGs and tables: a few hundred kB per recording).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import pickle
from concurrent.futures import ProcessPoolExecutor
from functools import lru_cache
from pathlib import Path

import pandas as pd

from autograsp.io.atomic import write_bytes_atomic

ENV = "AUTOGRASP_CACHE"
FORMAT = 1  #: bump when the layout of an entry changes


def cache_dir() -> Path | None:
    """The memo's folder (module docstring), None when ``AUTOGRASP_CACHE=off``."""
    env = os.environ.get(ENV, "")
    if env.lower() in ("off", "0", "false", "no"):
        return None
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "autograsp" / "labels"


@lru_cache(maxsize=1)
def code_version() -> str:
    """SHA-256 of the bytes of every ``.py`` file of the installed ``autograsp`` package, by relative path."""
    pkg = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for f in sorted(pkg.rglob("*.py")):
        h.update(str(f.relative_to(pkg)).encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


def _params_bytes(block) -> bytes:
    if dataclasses.is_dataclass(block):
        block = dataclasses.asdict(block)
    return json.dumps(block, sort_keys=True, default=str).encode()


def table_bytes(df: pd.DataFrame) -> bytes:
    """A deterministic fingerprint of a table's columns, dtypes and values (row order counts, the index does
    not): the ``repr`` of its rows as Python values (floats exactly: the shortest round-trip repr)."""
    head = json.dumps([[str(c), str(t)] for c, t in df.dtypes.items()]).encode()
    return hashlib.blake2b(head + repr(df.to_numpy(dtype=object).tolist()).encode(), digest_size=32).digest()


_DIGESTS: dict = {}  # (path, size, mtime_ns) -> digest, this process only: the steps hash the same frames


def file_digest(path: Path) -> bytes:
    """BLAKE2b of a file's bytes; a missing file hashes as such (the step then reports it as bad input).

    Kept per process under the file's path, size and modification time (ns): the masks, grasps and
    propagation steps all read a sequence's depth frames, and a file that changes gets a new time."""
    try:
        st = os.stat(path)
        k = (str(path), st.st_size, st.st_mtime_ns)
        if k not in _DIGESTS:
            _DIGESTS[k] = hashlib.blake2b(Path(path).read_bytes(), digest_size=32).digest()
        return _DIGESTS[k]
    except OSError:
        return b"missing:" + str(path).encode()


def step_key(
    step: str,
    root,
    tables: list[pd.DataFrame],
    path_columns: dict[int, tuple[str, ...]],
    params: tuple,
    extra: tuple = (),
    content_only: tuple[str, ...] = (),
) -> str:
    """The key of ``step`` on one sequence.

    Parameters
    ----------
    step : str
        The step's name (``masks``, ``grasps``, ``propagate``).
    root : path-like
        The folder the tables' paths are relative to.
    tables : list of DataFrame
        The sequence's rows the step reads (FRAMES, PAIRS, GRASPS rows).
    path_columns : dict
        For table i, the columns holding paths of files the step reads: their bytes go into the key.
    params : tuple
        The params blocks (dataclasses) or values the step reads.
    extra : tuple
        Anything else that shapes the output, as strings.
    content_only : tuple of str
        Path columns that count by the content of their files only, not by the path itself (the step's output
        does not hold them: the masks' folder may move between runs).

    Returns
    -------
    str
        The hex digest; '' without a memo (``AUTOGRASP_CACHE=off``: :func:`load` and :func:`store` then do nothing).
    """
    if cache_dir() is None:
        return ""  # no memo: nothing to look up, so nothing is read or hashed
    root = Path(root)
    h = hashlib.sha256(f"{FORMAT}\0{step}\0{code_version()}\0".encode())
    for p in params:
        h.update(_params_bytes(p) + b"\0")
    for e in extra:
        h.update(str(e).encode() + b"\0")
    for i, t in enumerate(tables):
        h.update(table_bytes(t.drop(columns=[c for c in content_only if c in t.columns])))
        seen = set()  # a file named by many rows (a sequence's truth tables) is read once
        for col in path_columns.get(i, ()):
            for rel in t[col].tolist():
                if isinstance(rel, str) and rel and (col, rel) not in seen:
                    seen.add((col, rel))
                    h.update((b"" if col in content_only else rel.encode()) + b"\0" + file_digest(root / rel))
    return h.hexdigest()


def load(step: str, key: str):
    """The value stored under ``key``, or None (no memo, no entry, or an entry that cannot be read)."""
    d = cache_dir()
    if d is None or not key:
        return None
    f = d / step / key[:2] / f"{key}.pkl"
    try:
        with open(f, "rb") as fh:
            return pickle.load(fh)
    except FileNotFoundError:
        return None
    except Exception:  # a truncated or foreign file: compute anew (and overwrite it)
        return None


def store(step: str, key: str, value) -> None:
    """Keep ``value`` under ``key`` (atomic: a reader sees the whole entry or none); no-op without a memo."""
    d = cache_dir()
    if d is None or not key:
        return
    try:
        write_bytes_atomic(d / step / key[:2] / f"{key}.pkl", pickle.dumps(value, protocol=4))
    except OSError:  # a full or read-only disk only costs the next run its speed
        pass


def map_cached(fn, jobs: list, workers: int) -> list:
    """``[fn(job) for job in jobs]``, with the memo's hits taken in this process and only the misses sent to
    ``workers`` processes.

    ``fn(job, cached_only=True)`` must return the job's memo hit (doing what a hit does, such as writing its
    mask PNGs) or None on a miss. After a new recording is added every other recording is a hit: a pool
    would cost more to start (each worker imports the labeller) than the hits themselves, so the pool is
    started only for two misses or more, with no more processes than misses. The result, in job order, does
    not depend on ``workers``.
    """
    out = [fn(j, cached_only=True) for j in jobs] if cache_dir() is not None else [None] * len(jobs)
    todo = [i for i, r in enumerate(out) if r is None]
    if workers > 1 and len(todo) > 1:
        with ProcessPoolExecutor(min(workers, len(todo))) as ex:
            for i, r in zip(todo, ex.map(fn, [jobs[i] for i in todo])):
                out[i] = r
    else:
        for i in todo:
            out[i] = fn(jobs[i])
    return out
