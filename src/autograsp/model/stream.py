"""Streaming training data (``train.data: stream``): the augmentation shards read one row group at a time,
never held whole, for datasets that do not fit in memory.

The order is a pure function of the seed, the world size and the shards, whatever the number of DataLoader
workers:

1. **Index.** The rows that have rectangles of the label set (read from that one column), numbered
   ``0 .. N-1`` in shard, row-group, row order: the row order of :func:`autograsp.augment.read_shards`
   and :class:`autograsp.model.data.ShardDataset`, so an id here is an index of the in-memory dataset.
2. **Epochs and ranks.** Epoch ``e`` takes the row groups in a seeded permutation
   (``rng_for(seed, "stream", "epoch", e)``) and cuts that row sequence into ``world`` contiguous ranges
   of ``floor`` or ``ceil(N / world)`` rows; rank ``r`` reads range ``r``. Each epoch's ranges partition
   the N rows: no row twice, none lost.
3. **Shuffle buffer.** Each rank's rows, epoch after epoch, pass a buffer of ``shuffle_buffer`` rows
   (``rng_for(seed, "stream", "buffer", rank)``): once full, every new row takes the slot of a uniformly
   drawn one, which is emitted (0 or 1: no shuffling). A finite stream (``epochs``) drains it at the end
   in a seeded permutation.
4. **Batches.** Emitted rows are cut into batches of ``batch_size`` (per rank). DataLoader worker ``k``
   of ``K`` decodes batches ``k, k + K, ...``; the DataLoader's round robin over its workers gives back
   the rank's batch order. Every rank streams without end (training counts steps), so all ranks give the
   same number of batches.

Memory of each reader (the process, or each DataLoader worker): one row group's columns (Arrow reads a
binary column chunk whole: about 130 MB for augment's 1000-row shards with depth) plus ``shuffle_buffer``
encoded rows (about 130 kB each) plus the index (a few bytes per row), flat in the dataset's size. Every
worker reads all of its rank's rows (it decodes only its own batches).

Resuming at step ``s`` replays the order on row ids alone and reads only the rows still in the buffer
at that point, so a resumed run sees the batches of an uninterrupted one.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import pyarrow.parquet as pq
import torch

from autograsp.io.images import decode_png
from autograsp.model.data import DEPTH_INPUTS, image_tensor, targets
from autograsp.core.seeding import rng_for

READ_BATCH = 64  # rows per Arrow record batch when reading a row group


@dataclass(frozen=True)
class ShardIndex:
    """Where the rows with rectangles of ``label_col`` lie: one entry per row group, in shard and row-group
    order. Row group ``i`` holds global ids ``first[i] .. first[i + 1] - 1`` at row offsets ``keep[i]``."""

    files: tuple
    rg_file: np.ndarray  # (G,) int: index into files
    rg_no: np.ndarray  # (G,) int: row group number in its file
    first: np.ndarray  # (G + 1,) int64: cumulative kept-row counts
    keep: tuple  # G int32 arrays: offsets of the kept rows in their row group
    label_col: str

    @classmethod
    def build(cls, folder, labels: str, background=None) -> "ShardIndex":
        """Read the ``<labels>_rects`` column of every row group of ``folder/shard-*.parquet``; with
        ``background`` (a folder of the cleared frames' shards, ``data/augmented/background``), its rows follow,
        every one kept (no rectangle: trained as background)."""
        files = tuple(str(f) for f in sorted(Path(folder).glob("shard-*.parquet")))
        if not files:
            raise FileNotFoundError(f"{folder}: no shard-*.parquet")
        n_fg = len(files)
        if background is not None:
            files += tuple(str(f) for f in sorted(Path(background).glob("shard-*.parquet")))
        col = f"{labels}_rects"
        rg_file, rg_no, keep = [], [], []
        for i, f in enumerate(files):
            pf = pq.ParquetFile(f)
            if col not in pf.schema_arrow.names:
                raise ValueError(f"{f}: no column {col!r} (an augmentation shard has auto_rects and manual_rects)")
            for j in range(pf.metadata.num_row_groups):
                n = pf.read_row_group(j, columns=[col]).column(0).combine_chunks().value_lengths()
                n = np.asarray(n.fill_null(0))
                keep.append((np.flatnonzero(n > 0) if i < n_fg else np.arange(len(n))).astype(np.int32))
                rg_file.append(i)
                rg_no.append(j)
        first = np.concatenate([[0], np.cumsum([len(k) for k in keep])]).astype(np.int64)
        return cls(files, np.asarray(rg_file), np.asarray(rg_no), first, tuple(keep), col)

    @property
    def n(self) -> int:
        return int(self.first[-1])

    def row_group_of(self, ids) -> np.ndarray:
        return np.searchsorted(self.first, np.asarray(ids), side="right") - 1


def rank_pieces(index: ShardIndex, seed: int, world: int, rank: int, epoch: int) -> list[tuple[int, int, int]]:
    """The ``(row group, a, b)`` pieces rank ``rank`` of ``world`` reads in ``epoch``, in order: the kept
    rows ``a .. b-1`` (positions among that row group's kept rows) of each.

    >>> idx = ShardIndex(("f",), np.zeros(3, int), np.arange(3), np.array([0, 4, 7, 10]),
    ...                  (np.arange(4),) * 3, "auto_rects")
    >>> [sum(b - a for _, a, b in rank_pieces(idx, 0, 3, r, 0)) for r in range(3)]
    [3, 3, 4]
    """
    perm = rng_for(seed, "stream", "epoch", epoch).permutation(len(index.keep))
    sizes = np.diff(index.first)[perm]
    cum = np.concatenate([[0], np.cumsum(sizes)])
    lo, hi = rank * index.n // world, (rank + 1) * index.n // world
    out = []
    for k, g in enumerate(perm):
        a, b = max(lo, cum[k]), min(hi, cum[k + 1])
        if a < b:
            out.append((int(g), int(a - cum[k]), int(b - cum[k])))
    return out


def _read_row_group(index: ShardIndex, g: int, offsets: np.ndarray, cols: list[str]) -> Iterator[tuple]:
    """The rows at ``offsets`` (increasing) of row group ``g``: tuples of the ``cols`` values."""
    pf = pq.ParquetFile(index.files[index.rg_file[g]], pre_buffer=False)
    start, want = 0, iter(offsets.tolist())
    nxt = next(want, None)
    for batch in pf.iter_batches(batch_size=READ_BATCH, row_groups=[int(index.rg_no[g])], columns=cols):
        end = start + batch.num_rows
        if nxt is not None and nxt < end:
            values = [batch.column(c).to_pylist() for c in range(len(cols))]
            while nxt is not None and nxt < end:
                yield tuple(v[nxt - start] for v in values)
                nxt = next(want, None)
        if nxt is None:
            return
        start = end


class ShardStream(torch.utils.data.IterableDataset):
    """Batches ``(images, targets, ids)`` of one rank, streamed from the shards (the module's order).

    Parameters
    ----------
    index : ShardIndex
        The shards' rows with rectangles of the label set (:meth:`ShardIndex.build`).
    batch_size : int
        Images per batch of this rank (the global batch / ``world``).
    seed : int
        Seeds the epoch permutations and the shuffle buffer.
    bins : int
        Angle classes (``model.angle_bins``) for :func:`autograsp.model.data.targets`.
    mode : str
        ``rgb`` | ``rgd`` | ``rgh`` (``model.input``); ``rgd`` and ``rgh`` read the depth column.
    shuffle_buffer : int
        Rows in the shuffle buffer (``train.shuffle_buffer``).
    world, rank : int
        Processes in all and this one's rank (torchrun's ``WORLD_SIZE`` and ``RANK``).
    epochs : int or None
        None streams without end; an int stops after that many epochs (and a last, short batch).
    start_batch : int
        Batches of this rank to pass over without reading them (resuming).

    Yields
    ------
    tuple
        ``images`` (tuple of (3, H, W) float32 tensors in [0, 1]), ``targets`` (tuple of dicts ``boxes``,
        ``labels``: :func:`autograsp.model.data.targets`), ``ids`` (list of int, the rows' global ids).
    """

    def __init__(
        self,
        index: ShardIndex,
        batch_size: int,
        seed: int,
        bins: int,
        mode: str = "rgb",
        shuffle_buffer: int = 1000,
        world: int = 1,
        rank: int = 0,
        epochs: int | None = None,
        start_batch: int = 0,
        family: str = "frcnn",
    ):
        super().__init__()
        self.family = family
        if index.n == 0:
            raise ValueError(f"no training image has {index.label_col.removesuffix('_rects')} rectangles")
        if batch_size < 1 or shuffle_buffer < 0 or not 0 <= rank < world:
            raise ValueError(
                f"stream: batch_size {batch_size} (>= 1), shuffle_buffer {shuffle_buffer} (>= 0), "
                f"rank {rank} of world {world}"
            )
        self.index, self.batch_size, self.seed, self.bins, self.mode = index, batch_size, seed, bins, mode
        self.shuffle_buffer, self.world, self.rank, self.epochs = shuffle_buffer, world, rank, epochs
        self.start_batch = start_batch
        self.cols = ["image_id", "rgb_png", "depth_png" if mode in DEPTH_INPUTS else None, index.label_col]
        self.cols = [c for c in self.cols if c]

    def pieces(self) -> Iterator[tuple[int, int, int]]:
        e = 0
        while self.epochs is None or e < self.epochs:
            yield from rank_pieces(self.index, self.seed, self.world, self.rank, e)
            e += 1

    def order(self) -> Iterator[int]:
        """This rank's row ids in emission order, reading nothing (the same draws as :meth:`__iter__`)."""
        for g, _ in self._emit(read=False):
            yield g

    def _load(self, ids) -> dict:
        """Random access: the rows of ``ids`` (any order), grouped by row group."""
        ids = np.asarray(sorted(ids), np.int64)
        groups = self.index.row_group_of(ids)
        raw = {}
        for g in np.unique(groups):
            sel = ids[groups == g]
            offs = self.index.keep[g][sel - self.index.first[g]]
            raw.update(zip(sel.tolist(), _read_row_group(self.index, int(g), offs, self.cols)))
        return raw

    def _emit(self, read: bool = True, skip: int = 0) -> Iterator[tuple[int, tuple | None]]:
        """``(id, row)`` in emission order; rows are read only from emission ``skip`` on (else None). A row
        id can sit in the buffer twice (an epoch's rows meet the next epoch's): the buffer holds pairs."""
        rng = rng_for(self.seed, "stream", "buffer", self.rank)
        size = self.shuffle_buffer if self.shuffle_buffer > 1 else 0
        buf: list[tuple] = []
        live = read and skip == 0
        n_out = 0
        for g, a, b in self.pieces():
            ids = (self.index.first[g] + np.arange(a, b)).tolist()
            rows = _read_row_group(self.index, g, self.index.keep[g][a:b], self.cols) if live else None
            for pos, i in enumerate(ids):
                item = (i, next(rows) if rows is not None else None)
                if len(buf) < size:
                    buf.append(item)
                    continue
                if size:
                    j = int(rng.integers(size))
                    out, buf[j] = buf[j], item
                else:
                    out = item
                if read and not live and n_out == skip:  # resuming: the rows still needed, by random access
                    rest = ids[pos + 1 :]
                    got = self._load({x for x, _ in buf} | {out[0]} | set(rest))
                    buf, out = [(x, got[x]) for x, _ in buf], (out[0], got[out[0]])
                    rows, live = iter([got[x] for x in rest]), True
                n_out += 1
                yield out
        for j in rng.permutation(len(buf)):  # a finite stream: drain the buffer
            if read and not live and n_out == skip:
                got = self._load({x for x, _ in buf})
                buf, live = [(x, got[x]) for x, _ in buf], True
            n_out += 1
            yield buf[j]

    def _decode(self, row: tuple):
        iid, rgb_png, *rest = row
        dep = None
        if self.mode in DEPTH_INPUTS:
            dep_png = rest.pop(0)
            if not dep_png:
                raise ValueError(
                    f"model.input={self.mode} needs depth, and image {iid} has none: run augment with "
                    "augment.with_depth: true, or train with model.input: rgb"
                )
            dep = decode_png(dep_png)
        rgb = cv2.cvtColor(decode_png(rgb_png), cv2.COLOR_BGR2RGB)
        rects = np.array([list(r) for r in rest[0]], dtype=np.float64)
        return image_tensor(rgb, dep, self.mode), targets(rects, self.bins, self.family, rgb.shape[0])

    def __iter__(self):
        info = torch.utils.data.get_worker_info()
        k, nw = (info.id, info.num_workers) if info is not None else (0, 1)
        skip = self.start_batch * self.batch_size
        cur: list = []
        for pos, (i, row) in enumerate(self._emit(read=True, skip=skip), start=0):
            if pos < skip or (pos // self.batch_size) % nw != k:
                continue
            cur.append((i, *self._decode(row)))
            if len(cur) == self.batch_size:
                yield _batch(cur)
                cur = []
        if cur:
            yield _batch(cur)


def _batch(items):
    ids, images, tg = zip(*items)
    return images, tg, list(ids)


def stream_fingerprint(index: ShardIndex) -> str:
    """SHA-256 of the rows with rectangles (image id, RGB PNG bytes, rectangles), read one row group at a
    time: equal to :func:`autograsp.model.train.data_fingerprint` of the same rows held in memory."""
    h = hashlib.sha256()
    for g in range(len(index.keep)):
        for iid, png, rects in _read_row_group(index, g, index.keep[g], ["image_id", "rgb_png", index.label_col]):
            h.update(str(iid).encode())
            h.update(png)
            h.update(np.asarray([list(r) for r in rects], np.float64).tobytes())
    return h.hexdigest()
