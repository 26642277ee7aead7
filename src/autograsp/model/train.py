"""Training loop: Adam, dvclive logging, a progress bar, resumable checkpoints (state_dict + config)."""

from __future__ import annotations

import hashlib
import math
import os
import time
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from autograsp.model.data import ShardDataset, collate
from autograsp.model.detector import DetectorConfig, build_detector


def pick_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(name)


def save_checkpoint(path, model, optimizer, step: int, cfg: DetectorConfig, train_cfg: dict, losses: list) -> None:
    """Atomic write of {state_dict, optimizer, step, config, train, losses} (no pickled model).

    Parameters
    ----------
    path : str or Path
        The checkpoint file; written as ``<path>.tmp`` in the same folder then renamed.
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

    Everything saved is tensors and plain Python values, so it loads with torch's safe loader
    (``weights_only=True``).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    torch.save({"state_dict": model.state_dict(), "optimizer": optimizer.state_dict() if optimizer else None,
                "step": step, "config": cfg.to_dict(), "train": train_cfg, "losses": losses}, tmp)
    os.replace(tmp, path)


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


def train(table, cfg: DetectorConfig, labels: str, iterations: int, batch_size: int, lr: float, seed: int, *,
          schedule: str, warmup_steps: int, device: str = "auto", out_path="models/detector.pt", resume_path=None, live_dir=None,
          checkpoint_every: int = 250, log=print, progress: bool = True, init_state: dict | None = None) -> dict:
    """Train on the shard table's rows with ``labels`` rectangles. Returns a summary dict; its ``timing``
    (wall-clock seconds, images/s) varies run to run, so the caller keeps it out of hashed outputs.

    With ``resume_path`` holding a checkpoint of the same config, labels and seed, training goes on from its
    step. ``live_dir``: dvclive folder for the loss curves.

    Parameters
    ----------
    table : pandas.DataFrame
        Augmentation shard rows (:func:`autograsp.augment.read_shards`): ``rgb_png`` (bytes), ``depth_png``
        (bytes, for ``rgd``), ``auto_rects`` / ``manual_rects`` (lists of ``[x, y, theta, w, h]`` in the
        augmented image's px and degrees). Rows without a rectangle of ``labels`` are skipped.
    cfg : DetectorConfig
        The network (:func:`autograsp.model.detector.build_detector`); saved in every checkpoint.
    labels : str
        ``auto`` | ``manual`` (``train.labels``): which rectangle column to learn.
    iterations : int
        Optimiser steps in all (``train.iterations``), counting the resumed ones.
    batch_size : int
        Images per step (``train.batch_size``).
    lr : float
        Adam learning rate (``train.lr``).
    seed : int
        Seeds torch (weights of the heads, RPN sampling) and the image order (a numpy Generator).
    device : str
        ``auto`` | ``cpu`` | ``cuda`` (``train.device``; ``auto``: CUDA when available).
    out_path : str or Path
        The final model (state_dict + config, no optimiser), written atomically.
    resume_path : str or Path, optional
        A working checkpoint, read to resume and rewritten every ``checkpoint_every`` steps.
    live_dir : str or Path, optional
        dvclive folder for per-step losses; None logs nothing.
    checkpoint_every : int
        Steps between working checkpoints (``train.checkpoint_every``).
    log : callable
        Receives progress notes (weights source, resuming).
    progress : bool
        Show a tqdm bar (off when not a terminal).
    init_state : dict, optional
        A ``state_dict`` of the same network to start from (fine-tuning, stage ``finetune``) instead of the
        backbone weights or random initialisation.

    Returns
    -------
    dict
        ``images`` (int, training images with ``labels`` rectangles), ``steps`` (int, run this call),
        ``loss_first_10pct`` and ``loss_last_10pct`` (float, mean total loss), ``device`` (str), and
        ``timing``: ``{"seconds", "images_per_s"}`` (float, wall clock: keep out of hashed outputs).

    Raises
    ------
    ValueError
        No image of ``table`` has ``labels`` rectangles.
    """
    torch.manual_seed(seed)
    dev = pick_device(device)
    ds = ShardDataset(table, labels, cfg.angle_bins, cfg.input)
    if len(ds) == 0:
        raise ValueError(f"no training image has {labels} rectangles")
    train_cfg = dict(labels=labels, iterations=iterations, batch_size=batch_size, lr=lr, seed=seed,
                     schedule=schedule, warmup_steps=warmup_steps, data=data_fingerprint(ds.t, ds.col))
    model = build_detector(cfg, pretrained=init_state is None, log=log).to(dev)
    if init_state is not None:
        model.load_state_dict(init_state)
    opt = torch.optim.Adam([p for p in model.parameters() if p.requires_grad], lr=lr)
    start, losses = 0, []
    if resume_path and Path(resume_path).is_file():
        ck = torch.load(resume_path, map_location=dev, weights_only=True)
        keys = ("labels", "seed", "lr", "batch_size", "schedule", "warmup_steps", "data")
        same = ck.get("config") == cfg.to_dict() and {k: ck["train"].get(k) for k in keys} == \
            {k: train_cfg[k] for k in keys}
        if same and ck["step"] < iterations:
            model.load_state_dict(ck["state_dict"])
            opt.load_state_dict(ck["optimizer"])
            start, losses = ck["step"], ck.get("losses", [])
            log(f"resuming from step {start} of {iterations} ({resume_path})")
    live = None
    if live_dir is not None:
        from dvclive import Live

        live = Live(str(live_dir), resume=start > 0, report=None, save_dvc_exp=False, dvcyaml=None)
    rng = np.random.default_rng([seed, 12345])
    order = np.concatenate([rng.permutation(len(ds)) for _ in range((iterations * batch_size) // len(ds) + 1)])
    model.train()
    t0, seen = time.perf_counter(), 0
    bar = tqdm(range(start, iterations), desc=f"train ({labels}, {cfg.backbone}, {dev.type})", unit="step",
               disable=not progress or None, initial=start, total=iterations)
    for step in bar:
        idx = order[step * batch_size:(step + 1) * batch_size]
        images, tg = collate([ds[int(i)] for i in idx])
        images = [im.to(dev) for im in images]
        tg = [{k: v.to(dev) for k, v in t.items()} for t in tg]
        for g in opt.param_groups:
            g["lr"] = lr_at(step, lr, iterations, schedule, warmup_steps)
        loss_dict = model(images, tg)
        loss = sum(loss_dict.values())
        opt.zero_grad()
        loss.backward()
        opt.step()
        seen += len(images)
        rec = {k: float(v.detach()) for k, v in loss_dict.items()}
        rec["loss"] = float(loss.detach())
        losses.append(rec["loss"])
        if live is not None:
            for k, v in rec.items():
                live.log_metric(f"train/{k}", v)
            live.next_step()
        bar.set_postfix(loss=f"{rec['loss']:.3f}")
        if (step + 1) % checkpoint_every == 0 and resume_path:
            save_checkpoint(resume_path, model, opt, step + 1, cfg, train_cfg, losses)
    dt = time.perf_counter() - t0
    save_checkpoint(out_path, model, None, iterations, cfg, train_cfg, losses)
    if resume_path:
        save_checkpoint(resume_path, model, opt, iterations, cfg, train_cfg, losses)
    if live is not None:
        live.end()
    first = float(np.mean(losses[: max(len(losses) // 10, 1)])) if losses else float("nan")
    last = float(np.mean(losses[-max(len(losses) // 10, 1):])) if losses else float("nan")
    return dict(images=len(ds), steps=iterations - start, loss_first_10pct=first, loss_last_10pct=last,
                device=dev.type, timing=dict(seconds=dt, images_per_s=seen / dt if dt else 0.0))
