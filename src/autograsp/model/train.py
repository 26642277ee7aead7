"""Training loop: Adam, dvclive logging, a progress bar, resumable checkpoints (state_dict + config); the
data in memory or streamed from the shards (:mod:`autograsp.model.stream`), in one process or data-parallel
under torchrun (:mod:`autograsp.model.distributed`)."""

from __future__ import annotations

import hashlib
import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import torch
from tqdm import tqdm

from autograsp.augment import read_shards
from autograsp.config.model import TrainParams
from autograsp.io.atomic import atomic_named_path
from autograsp.model import distributed as D
from autograsp.model.data import ShardDataset, collate
from autograsp.model.detector import DetectorConfig, build_detector
from autograsp.model.stream import ShardIndex, ShardStream, stream_fingerprint
from autograsp.core.seeding import rng_for


def pick_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(name)


def save_checkpoint(
    path,
    model,
    optimizer,
    step: int,
    cfg: DetectorConfig,
    train_cfg: dict,
    losses: list,
    rng: list | None = None,
    records: dict | None = None,
) -> None:
    """Atomic write of {state_dict, optimizer, step, config, train, losses} (no pickled model).

    Parameters
    ----------
    path : str or Path
        The checkpoint file; written beside it and renamed (:func:`autograsp.io.atomic.atomic_named_path`).
    model : torch.nn.Module
        Its ``state_dict()`` is saved.
    optimizer : torch.optim.Optimizer or None
        Its state, for resuming; None for the final model file.
    step : int
        Optimiser steps done.
    cfg : DetectorConfig
        Saved as a plain dict (``config``), so :class:`DetectorConfig` can rebuild the network.
    train_cfg : dict
        ``labels``, ``iterations``, ``batch_size``, ``lr``, ``seed`` (plain values).
    losses : list of float
        The total loss of every step so far.
    rng : list, optional
        Every rank's torch generator states (:func:`autograsp.model.distributed.gather_rng`), so a resumed
        run continues the RPN / RoI sampling; left out of the final model file (None).
    records : dict, optional
        Every logged loss term's value at every step so far (``{term: [float, ...]}``), so that a resumed run
        writes the dvclive logs of an uninterrupted one; left out of the final model file (None).

    Everything saved is tensors and plain Python values, so it loads with torch's safe loader
    (``weights_only=True``).
    """
    state = {
        "state_dict": model.state_dict(),
        "optimizer": optimizer.state_dict() if optimizer else None,
        "step": step,
        "config": cfg.to_dict(),
        "train": train_cfg,
        "losses": losses,
    }
    if rng is not None:
        state["rng"] = rng
    if records is not None:
        state["records"] = records
    with atomic_named_path(path) as tmp:  # torch.save names the zip's root folder after the file's stem
        torch.save(state, tmp)


def data_fingerprint(table, label_col: str) -> str:
    """SHA-256 of the training rows (image id, RGB PNG bytes, rectangles): a resume continues only on the
    very data it started on, so a resumed run equals an uninterrupted one byte for byte."""
    h = hashlib.sha256()
    ids = table["image_id"] if "image_id" in table else table.index
    for iid, png, rects in zip(ids, table["rgb_png"], table[label_col]):
        h.update(str(iid).encode())
        h.update(png)
        h.update(np.asarray([list(r) for r in rects], np.float64).tobytes())
    return h.hexdigest()


def lr_at(step: int, lr: float, iterations: int, schedule: str, warmup_steps: int) -> float:
    """Learning rate of a step: linear warm-up over ``warmup_steps``, then constant or cosine decay to 0.

    >>> lr_at(0, 1e-3, 100, "constant", 0), lr_at(49, 1e-3, 100, "constant", 50)
    (0.001, 0.001)
    >>> round(lr_at(50, 1e-3, 100, "cosine", 0), 6)
    0.0005
    """
    f = min(1.0, (step + 1) / warmup_steps) if warmup_steps > 0 else 1.0
    if schedule == "cosine":
        f *= 0.5 * (1 + math.cos(math.pi * step / max(iterations, 1)))
    elif schedule != "constant":
        raise ValueError(f"train.schedule {schedule!r}: unknown (constant | cosine)")
    return lr * f


# what a checkpoint must share with this run to be resumed (``stream`` only in streamed runs' checkpoints)
RESUME_KEYS = ("labels", "seed", "lr", "batch_size", "schedule", "warmup_steps", "data", "stream")


@dataclass
class _Data:
    images: int  # training images: rows with rectangles of the label set
    fingerprint: str  # SHA-256 of those rows (data_fingerprint)
    stream: dict | None  # a streamed run's settings, saved in its checkpoints; None in memory
    loader: Callable[[int], Iterable]  # first step -> this rank's batches (images, targets, ...) from there


def _as_is(batch):
    return batch


def _memory_data(
    table,
    labels: str,
    cfg: DetectorConfig,
    iterations: int,
    batch_size: int,
    seed: int,
    d: D.Dist,
    workers: int,
    pin: bool,
    background=None,
) -> _Data:
    """The table in memory; step ``s`` takes images ``s * B .. (s + 1) * B - 1`` of a seeded order of
    permutations (B = ``batch_size``, the global batch), rank ``r`` the ``r``-th ``B / world`` of them.
    ``background``: the cleared frames' shards, appended (kept without a rectangle by ShardDataset)."""
    if not isinstance(table, pd.DataFrame):
        table = read_shards(table)
    if background is not None:
        table = pd.concat([table, read_shards(background)], ignore_index=True)
    ds = ShardDataset(table, labels, cfg.angle_bins, cfg.input, cfg.family)
    if len(ds) == 0:
        raise ValueError(f"no training image has {labels} rectangles")
    rng = np.random.default_rng([seed, 12345])
    order = np.concatenate([rng.permutation(len(ds)) for _ in range((iterations * batch_size) // len(ds) + 1)])
    b = batch_size // d.world

    def loader(start: int):
        steps = [
            order[s * batch_size + d.rank * b : s * batch_size + (d.rank + 1) * b] for s in range(start, iterations)
        ]
        return torch.utils.data.DataLoader(
            ds,
            batch_sampler=steps,
            collate_fn=collate,
            num_workers=workers,
            generator=torch.Generator(),
            pin_memory=pin,
        )

    return _Data(len(ds), data_fingerprint(ds.t, ds.col), None, loader)


def _stream_data(
    folder,
    labels: str,
    cfg: DetectorConfig,
    batch_size: int,
    seed: int,
    d: D.Dist,
    workers: int,
    pin: bool,
    shuffle_buffer: int,
    background=None,
) -> _Data:
    """The shards of ``folder`` streamed (:class:`autograsp.model.stream.ShardStream`), ``batch_size / world``
    images per rank and step."""
    if isinstance(table := folder, pd.DataFrame):
        raise ValueError(
            f"train.data stream reads a shard folder (data/augmented/train), not a table of {len(table)} rows in memory"
        )
    index = ShardIndex.build(folder, labels, background)
    if index.n == 0:
        raise ValueError(f"no training image has {labels} rectangles ({folder})")

    def loader(start: int):
        ds = ShardStream(
            index,
            batch_size // d.world,
            seed,
            cfg.angle_bins,
            cfg.input,
            shuffle_buffer,
            d.world,
            d.rank,
            start_batch=start,
            family=cfg.family,
        )
        return torch.utils.data.DataLoader(
            ds, batch_size=None, collate_fn=_as_is, num_workers=workers, generator=torch.Generator(), pin_memory=pin
        )

    return _Data(index.n, stream_fingerprint(index), dict(shuffle_buffer=shuffle_buffer, world=d.world), loader)


def _resume(resume_path, cfg: DetectorConfig, train_cfg: dict, iterations: int, model, opt, dev, log):
    """(first step, losses so far, generator states, logged loss terms so far): those of ``resume_path`` when it
    holds a checkpoint of this very run (:data:`RESUME_KEYS`) short of ``iterations``, with its weights and
    optimiser state loaded; else (0, [], None, {}). The terms are None for a checkpoint written before they
    were kept."""
    if not (resume_path and Path(resume_path).is_file()):
        return 0, [], None, {}
    ck = torch.load(resume_path, map_location="cpu", weights_only=True)
    same = ck.get("config") == cfg.to_dict() and all(ck["train"].get(k) == train_cfg.get(k) for k in RESUME_KEYS)
    if not (same and ck["step"] < iterations):
        return 0, [], None, {}
    model.load_state_dict(ck["state_dict"])
    opt.load_state_dict(ck["optimizer"])
    log(f"resuming from step {ck['step']} of {iterations} ({resume_path})")
    return ck["step"], ck.get("losses", []), ck.get("rng"), ck.get("records")


def _step(net, opt, images, tg, dev, lr: float) -> dict:
    """One optimiser step; returns the losses (float): torchvision's terms, then ``loss``, their sum."""
    images = [im.to(dev, non_blocking=True) for im in images]
    tg = [{k: v.to(dev, non_blocking=True) for k, v in t.items()} for t in tg]
    for g in opt.param_groups:
        g["lr"] = lr
    loss_dict = net(images, tg)
    loss = sum(loss_dict.values())
    opt.zero_grad()
    loss.backward()
    opt.step()
    rec = {k: float(v.detach()) for k, v in loss_dict.items()}
    rec["loss"] = float(loss.detach())
    return rec


@dataclass(frozen=True)
class RunIO:
    """Where a training run reads from and writes to, and how it reports (the run's settings are its
    :class:`autograsp.config.TrainParams`)."""

    out_path: Path | str = "models/detector.pt"
    resume_path: Path | str | None = None
    live_dir: Path | str | None = None
    log: Callable = print
    progress: bool = True
    init_state: dict | None = None
    background: Path | str | None = None


def train(
    table,
    cfg: DetectorConfig,
    run: TrainParams,
    seed: int,
    *,
    out_path="models/detector.pt",
    resume_path=None,
    live_dir=None,
    log=print,
    progress: bool = True,
    init_state: dict | None = None,
    dist: D.Dist | None = None,
    background=None,
) -> dict:
    """Train on the shard rows with ``run.labels`` rectangles. Returns a summary dict (``timing`` varies run
    to run).

    With ``resume_path`` holding a checkpoint of the same config, labels, seed and data, training goes on
    from its step and ends as an uninterrupted run would. Under torchrun (``RANK``, ``WORLD_SIZE``,
    ``LOCAL_RANK``) each process trains on its share of every global batch (DistributedDataParallel);
    rank 0 alone logs and writes.

    Parameters
    ----------
    table : pandas.DataFrame or str or Path
        Augmentation shard rows (:func:`autograsp.augment.read_shards`): ``rgb_png`` (bytes), ``depth_png``
        (bytes, for ``rgd``), ``auto_rects`` / ``manual_rects`` (lists of ``[x, y, theta, w, h]`` in the
        augmented image's px and degrees); or the folder of their ``shard-*.parquet`` files (needed for
        ``run.data="stream"``). Rows without a rectangle of ``run.labels`` are skipped.
    cfg : DetectorConfig
        The network (:func:`autograsp.model.detector.build_detector`); saved in every checkpoint.
    run : TrainParams
        The ``train`` block (with its profile laid over it): ``labels`` (the rectangle column learnt),
        ``iterations`` (optimiser steps in all, the resumed ones counted), ``batch_size`` (images per step over
        all processes), ``lr``, ``schedule``, ``warmup_steps`` (Adam and its learning-rate schedule),
        ``device`` (``auto``: CUDA when present; torchrun: ``LOCAL_RANK``'s), ``checkpoint_every``, ``data``
        (``memory``: the table held whole, a seeded permutation per epoch | ``stream``: the shards through a
        shuffle buffer of ``shuffle_buffer`` images, :mod:`autograsp.model.stream`) and ``loader_workers``
        (DataLoader processes decoding the PNGs; 0: this one). ``run.seed`` and ``run.processes`` are the
        caller's (``seed`` and torchrun).
    seed : int
        The seed of torch (weights, RPN sampling) and of the image order (``seed + train.seed``).
    out_path, resume_path : str or Path
        The final model (state_dict + config, no optimiser), written atomically; the working checkpoint
        (optional), read to resume and rewritten every ``run.checkpoint_every`` steps.
    live_dir : str or Path, optional
        dvclive folder for per-step losses (the mean over processes); None logs nothing.
    log : callable
        Receives rank 0's progress notes (weights source, resuming).
    progress : bool
        Show rank 0's tqdm bar (off when not a terminal).
    init_state : dict, optional
        A ``state_dict`` of the network to start from (stage ``finetune``) instead of the backbone weights.
    dist : Dist, optional
        This process's rank and world (:mod:`autograsp.model.distributed`); None: torchrun's variables.
    background : str or Path, optional
        A folder of shards of the cleared frames (``data/augmented/background``, ``augment.cleared_views``):
        every row is trained on, with no rectangle (background: no grasp there). None or a missing folder: none.

    Returns
    -------
    dict
        ``images`` (int, training images with ``labels`` rectangles), ``steps`` (int, the run's, resumed ones
        counted: what a resumed run writes is an uninterrupted one's),
        ``loss_first_10pct`` and ``loss_last_10pct`` (float, mean total loss), ``device`` (str), and
        ``timing``: ``{"seconds", "images_per_s", "processes", "steps_run"}`` (wall clock, images/s over all
        processes, steps run by this call: keep out of hashed outputs).

    Raises
    ------
    ValueError
        No image has ``labels`` rectangles, an unknown ``data``, or processes that do not divide ``batch_size``.
    """
    d = dist if dist is not None else D.from_env()
    dev = D.device_for(d, pick_device(run.device))
    if run.data not in ("memory", "stream"):
        raise ValueError(f"train.data {run.data!r}: unknown (memory | stream)")
    if run.batch_size % d.world:
        raise ValueError(
            f"train.batch_size {run.batch_size} (the global batch) is not a multiple of the {d.world} processes"
        )
    created = D.init(d, dev)
    try:
        bg = background if background is not None and any(Path(background).glob("shard-*.parquet")) else None
        io = RunIO(out_path, resume_path, live_dir, log if d.main else _quiet, progress and d.main, init_state, bg)
        return _run(table, cfg, run, seed, dev, d, io)
    finally:
        D.close(created)


def _quiet(*_):
    pass


def _run(table, cfg: DetectorConfig, run: TrainParams, seed: int, dev, d: D.Dist, io: RunIO) -> dict:
    """:func:`train`'s body, in the process group when there is one."""
    torch.manual_seed(seed)
    src, train_cfg = _data(table, cfg, run, seed, dev, d, io)
    model = build_detector(cfg, pretrained=io.init_state is None, log=io.log).to(dev)
    if io.init_state is not None:
        model.load_state_dict(io.init_state)
    opt = torch.optim.Adam([p for p in model.parameters() if p.requires_grad], lr=run.lr)
    start, losses, rng, records = _resume(io.resume_path, cfg, train_cfg, run.iterations, model, opt, dev, io.log)
    if d.rank:  # another RPN / RoI sampling stream per rank; rank 0 keeps the one-process stream
        torch.manual_seed(int(rng_for(seed, "train", "rank", d.rank).integers(2**62)))
    if start and not D.set_rng(rng, d, dev):
        io.log("the checkpoint has no generator states for this world size: RPN / RoI sampling starts afresh")
    net = D.wrap(model, d, dev)
    model = D.unwrap(net)
    live, records, complete = _live_log(io, d, start, records)
    net.train()
    t0, seen = time.perf_counter(), 0
    bar = tqdm(
        range(start, run.iterations),
        unit="step",
        disable=not io.progress or None,
        initial=start,
        total=run.iterations,
        desc=f"train ({run.labels}, {cfg.backbone if cfg.family == 'frcnn' else cfg.family}, {dev.type})",
    )
    batches = iter(src.loader(start))
    for step in bar:
        images, tg = next(batches)[:2]
        rec = _step(net, opt, images, tg, dev, lr_at(step, run.lr, run.iterations, run.schedule, run.warmup_steps))
        rec = dict(zip(rec, D.mean_over_ranks(list(rec.values()), d, dev)))
        seen += len(images)
        losses.append(rec["loss"])
        for k, v in rec.items():
            records.setdefault(k, []).append(v)
        if live is not None:
            for k, v in rec.items():
                live.log_metric(f"train/{k}", v)
            live.next_step()
        bar.set_postfix(loss=f"{rec['loss']:.3f}")
        if (step + 1) % run.checkpoint_every == 0 and io.resume_path:
            rng = D.gather_rng(d, dev)  # every rank takes part
            if d.main:
                save_checkpoint(
                    io.resume_path, model, opt, step + 1, cfg, train_cfg, losses, rng, records if complete else None
                )
    del batches
    dt = time.perf_counter() - t0
    _save_final(io, d, dev, model, opt, run, cfg, train_cfg, losses, records if complete else None)
    if live is not None:
        live.end()
    first = float(np.mean(losses[: max(len(losses) // 10, 1)])) if losses else float("nan")
    last = float(np.mean(losses[-max(len(losses) // 10, 1) :])) if losses else float("nan")
    return dict(
        images=src.images,
        steps=run.iterations,
        loss_first_10pct=first,
        loss_last_10pct=last,
        device=dev.type,
        timing=dict(
            seconds=dt,
            images_per_s=seen * d.world / dt if dt else 0.0,
            processes=d.world,
            steps_run=run.iterations - start,
        ),
    )


def _data(table, cfg: DetectorConfig, run: TrainParams, seed: int, dev, d: D.Dist, io: RunIO):
    """The run's data source (in memory or streamed) and the training facts every checkpoint records."""
    pin = dev.type == "cuda"
    if run.data == "stream":
        src = _stream_data(
            table, run.labels, cfg, run.batch_size, seed, d, run.loader_workers, pin, run.shuffle_buffer, io.background
        )
    else:
        src = _memory_data(
            table, run.labels, cfg, run.iterations, run.batch_size, seed, d, run.loader_workers, pin, io.background
        )
    train_cfg = dict(
        labels=run.labels,
        iterations=run.iterations,
        batch_size=run.batch_size,
        lr=run.lr,
        seed=seed,
        schedule=run.schedule,
        warmup_steps=run.warmup_steps,
        data=src.fingerprint,
    )
    if src.stream is not None:
        train_cfg["stream"] = src.stream
    return src, train_cfg


def _save_final(
    io: RunIO, d: D.Dist, dev, model, opt, run: TrainParams, cfg, train_cfg: dict, losses: list, records: dict | None
) -> None:
    """The final model file and, with a resume path, the finished run's checkpoint (every rank gathers its
    generator state; rank 0 writes)."""
    rng = D.gather_rng(d, dev) if io.resume_path else None
    if d.main:
        save_checkpoint(io.out_path, model, None, run.iterations, cfg, train_cfg, losses)
        if io.resume_path:
            save_checkpoint(io.resume_path, model, opt, run.iterations, cfg, train_cfg, losses, rng, records)


def _live_log(io: RunIO, d: D.Dist, start: int, records: dict | None):
    """The dvclive logger of rank 0 (None without ``io.live_dir``), the per-step loss terms so far, and whether
    they run from step 0 (kept in the checkpoint for a later resume).

    The logs of the steps before a resume come from the checkpoint, not from ``live_dir`` (DVC deletes a
    stage's outputs before it runs it): a resumed run writes the files of an uninterrupted one."""
    live = None
    replay = start > 0 and records is not None and all(len(v) == start for v in records.values())
    if io.live_dir is not None and d.main:
        from dvclive import Live

        live = Live(str(io.live_dir), resume=start > 0 and not replay, report=None, save_dvc_exp=False, dvcyaml=None)
        if replay:
            for i in range(start):
                for k, v in records.items():
                    live.log_metric(f"train/{k}", v[i])
                live.next_step()
        elif start:
            io.log(
                f"{io.resume_path}: no per-step loss terms (an older checkpoint): the dvclive logs go on from "
                f"what {io.live_dir} holds"
            )
    complete = start == 0 or replay
    return live, (records if replay else {}), complete
