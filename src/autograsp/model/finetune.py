"""Fine-tuning on a few manually labelled frames (the seed's proposal: pre-train on auto labels, then
fine-tune on N human-labelled frames), stage ``finetune``.

The fine-tuned network starts from the pre-trained model's weights (``models/detector.pt``), learns the
``manual`` rectangles of every augmented variant of N train frames, and is written as the final model
(``models/final.pt``) that evaluate and trials use. N = 0 makes the final model the pre-trained one's
weights. Either way the final model carries the inference settings it is run with (:func:`release_checkpoint`).
"""

from __future__ import annotations

import pandas as pd
import torch

from autograsp.config.inference import CHECKPOINT_KEY
from autograsp.config.model import TrainParams
from autograsp.io.atomic import atomic_named_path

from autograsp.model.detector import DetectorConfig
from autograsp.model.predict import read_checkpoint
from autograsp.model.train import train
from autograsp.core.seeding import rng_for


def release_checkpoint(src, dst, settings) -> None:
    """Write ``src`` (a checkpoint of :func:`save_checkpoint`) to ``dst`` with the inference settings it is
    to be run with (``settings``: :class:`autograsp.config.inference.InferenceParams`, stored as a plain dict
    under :data:`autograsp.config.inference.CHECKPOINT_KEY`), atomically. The tensors and every other entry
    are ``src``'s; the same ``src`` and settings give the same bytes."""
    state = read_checkpoint(src)
    state[CHECKPOINT_KEY] = settings.to_dict()
    with atomic_named_path(dst) as tmp:
        torch.save(state, tmp)


def pick_frames(table: pd.DataFrame, n: int, seed: int) -> list[str]:
    """The ``n`` train frames (``frame_key``) to label by hand: a seeded draw among the frames that have
    manual rectangles, so N = 5 is a subset of N = 10 is a subset of N = 20 (one person labelling on).

    ``n`` = -1 takes them all. Returns the keys in the order drawn.

    >>> t = pd.DataFrame(dict(frame_key=list("aabbccdd"), manual_rects=[[[1]], [[1]], [], [], [[1]], [[1]],
    ...                                                                   [[1]], [[1]]]))
    >>> a, b = pick_frames(t, 2, 0), pick_frames(t, 3, 0)
    >>> len(a), b[:2] == a, "b" in pick_frames(t, -1, 0)
    (2, True, False)
    """
    has = table.loc[table["manual_rects"].map(len) > 0, "frame_key"]
    keys = sorted(set(has))
    order = rng_for(seed, "finetune", "frames").permutation(len(keys))
    drawn = [keys[i] for i in order]
    return drawn if n < 0 else drawn[:n]


def finetune(
    table: pd.DataFrame,
    pretrained_path,
    frames: int,
    iterations: int,
    batch_size: int,
    lr: float,
    seed: int,
    *,
    schedule: str,
    warmup_steps: int,
    device: str,
    out_path,
    log=print,
) -> dict:
    """Fine-tune the pre-trained model on the manual labels of ``frames`` train frames (all their augmented
    variants) for ``iterations`` steps. Returns the training summary plus ``frames`` and ``frame_keys``.

    Raises
    ------
    ValueError
        ``frames`` is 0 (nothing to fine-tune on: the caller copies the model), or no picked frame has
        manual rectangles.
    """
    if frames == 0:
        raise ValueError("finetune.frames is 0: nothing to fine-tune on")
    keys = pick_frames(table, frames, seed)
    if not keys:
        raise ValueError("no train frame has manual rectangles to fine-tune on")
    ck = read_checkpoint(pretrained_path)
    cfg = DetectorConfig.from_dict(ck["config"])
    sub = table[table["frame_key"].isin(keys)].reset_index(drop=True)
    log(
        f"fine-tuning {pretrained_path} on the manual labels of {len(keys)} frames ({len(sub)} images), "
        f"{iterations} steps"
    )
    run = TrainParams(
        labels="manual",
        iterations=iterations,
        batch_size=batch_size,
        lr=lr,
        schedule=schedule,
        warmup_steps=warmup_steps,
        device=device,
    )
    summary = train(sub, cfg, run, seed, out_path=out_path, log=log, init_state=ck["state_dict"])
    return {**summary, "frames": len(keys), "frame_keys": keys}
