"""Augmentation: random rotation (full circle) and shift, crop and resize, with rectangles moved exactly.

The views are :mod:`autograsp.core.views`' transforms (re-exported here): a crop of ``augment.crop_px`` source
px, in training times a zoom factor drawn in ``augment.zoom``, rotated and shifted.

Shard table ``data/augmented/<split>/shard-NNNNN.parquet``, one row per augmented image: the pyarrow
schema :data:`autograsp.io.schemas.SHARD`. Splits: ``train``, ``test`` and, with ``augment.cleared_views`` > 0,
``background`` (views of the cleared frames, no rectangle: :func:`cleared_jobs`).
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from autograsp.core import rect as R
from autograsp.config import AugmentParams
from autograsp.scene.height import height_units
from autograsp.io.images import encode_png, read_depth, read_depth_raw, read_rgb
from autograsp.io.schemas import SHARD
from autograsp.core.keys import frame_key, keys_of
from autograsp.core.seeding import rng_for
from autograsp.core.views import (
    centre_transform,
    random_transform,
    warp_image,
    warp_rects,
)


def workspace_box(
    rng: np.random.Generator, rects: np.ndarray, size: int, pad_px: float = 10.0
) -> tuple[int, int, int, int]:
    """A random box ``(x0, y0, x1, y1)`` (view px, ends exclusive) that holds every centre of ``rects`` (N, 5)
    with ``pad_px`` around it: each side drawn uniformly between the centres' extreme (padded) and the view's
    edge. Without a rectangle, the whole view. The box of :func:`blank_outside` for ``augment.workspace_share``.

    >>> box = workspace_box(np.random.default_rng(0), np.array([[50.0, 60.0, 0, 5, 5], [80.0, 70.0, 0, 5, 5]]), 227)
    >>> box[0] <= 40 and box[1] <= 50 and box[2] >= 91 and box[3] >= 81 and box[2] <= 227 and box[3] <= 227
    True
    """
    r = np.asarray(rects, float).reshape(-1, 5)
    if not len(r):
        return 0, 0, size, size
    lo = np.clip(r[:, :2].min(0) - pad_px, 0, size)
    hi = np.clip(r[:, :2].max(0) + pad_px + 1, 0, size)
    x0, y0 = (int(np.floor(rng.uniform(0, v))) for v in lo)
    x1, y1 = (int(np.ceil(rng.uniform(v, size))) for v in hi)
    return x0, y0, x1, y1


def blank_outside(img: np.ndarray, box: tuple[int, int, int, int]) -> np.ndarray:
    """A copy of ``img`` (H, W[, C]) that is 0 (black, no depth reading) outside ``box`` (x0, y0, x1, y1).

    >>> blank_outside(np.ones((3, 4), np.uint8), (1, 0, 3, 2)).tolist()
    [[0, 1, 1, 0], [0, 1, 1, 0], [0, 0, 0, 0]]
    """
    x0, y0, x1, y1 = box
    out = np.zeros_like(img)
    out[y0:y1, x0:x1] = img[y0:y1, x0:x1]
    return out


def augment_image(args) -> list[dict]:
    """All variants of one source image. ``args`` = (job dict, AugmentParams, seed). A test image gets the
    centre transform; train variants are random, seeded by (seed, frame key, variant); with
    ``workspace_share`` > 0 that share of them is blanked outside a :func:`workspace_box` (its own draws)."""
    job, cfg, seed = args
    rgb = read_rgb(job["rgb_path"])
    if job.get("channel", "depth") == "height":  # model.input rgh: the height above the support, not depth
        fx, fy, cx, cy, scale, offset = job["camera"]
        depth = height_units(read_depth(job["depth_path"], scale, offset), fx, fy, cx, cy)
    else:
        depth = read_depth_raw(job["depth_path"])
    H, W = depth.shape
    size, crop = cfg.size, cfg.crop_px
    rows = []
    for v in range(job["factor"]):
        if job["random"]:
            tf = random_transform(
                rng_for(seed, "augment", job["frame_key"], v), W, H, size, crop, cfg.max_shift_px, cfg.zoom
            )
        else:
            tf = centre_transform(W, H, size, crop)
        img = warp_image(rgb, tf, size)
        dep = warp_image(depth, tf, size, nearest=True)
        auto, manual = warp_rects(job["auto"], tf, size), warp_rects(job["manual"], tf, size)
        if job["random"] and cfg.workspace_share > 0:
            rng = rng_for(seed, "augment-workspace", job["frame_key"], v)
            if rng.random() < cfg.workspace_share:
                held = np.vstack([auto.reshape(-1, 5), manual.reshape(-1, 5)])
                if job["split"] == "background":  # no label to hold: a workspace around the view's centre
                    held = np.array([[(size - 1) / 2, (size - 1) / 2, 0.0, 0.0, 0.0]])
                box = workspace_box(rng, held, size)
                img, dep = blank_outside(img, box), blank_outside(dep, box)
        rows.append(
            dict(
                image_id=f"{job['frame_key']}#{v:03d}",
                split=job["split"],
                frame_key=job["frame_key"],
                source_pair=job["source_pair"],
                variant=v,
                rgb_png=encode_png(cv2.cvtColor(img, cv2.COLOR_RGB2BGR)),
                depth_png=encode_png(dep) if cfg.with_depth else b"",
                auto_rects=auto.tolist(),
                manual_rects=manual.tolist(),
                transform=tf.M.ravel().tolist(),
                angle_deg=tf.angle_deg,
                scale=tf.scale,
            )
        )
    return rows


def _look(f, channel: str) -> dict:
    """What a job's depth channel needs beyond the files: nothing for ``depth``; for ``height`` the frame's
    camera (fx, fy, cx, cy, depth scale and offset)."""
    if channel == "depth":
        return {}
    return dict(
        channel=channel, camera=tuple(float(f[c]) for c in ("fx", "fy", "cx", "cy", "depth_scale_m", "depth_offset_m"))
    )


def augment_jobs(
    frames: pd.DataFrame,
    pairs: pd.DataFrame,
    qa: pd.DataFrame,
    grasps: pd.DataFrame,
    manual: pd.DataFrame,
    root,
    factor: int,
    channel: str = "depth",
) -> list[dict]:
    """One job per source image: each train frame with at least one auto label of a QA-kept pair, and the
    test frames (centre transform only, for evaluation): those with manual labels and, in a test sequence
    without any manual label (a recording nobody labelled), every frame, so that evaluate can measure the
    detector against the auto labels there.

    Auto labels are grouped by the frame they label (``split, sequence, frame`` of the GRASPS table): a
    frame's own pair and, with ``grasps.propagate``, the later removals propagated back to it; a train
    frame keeps only the rows whose source pair (``pair_id``) QA kept, in (removal_rank, pair_id) order.
    ``source_pair`` of a job is the pair id of the frame itself (the pair id is the frame's key).
    Test frames take all their auto rows (they are not trained on).

    ``channel``: what the shards' depth column holds: ``depth`` (the frame's depth PNG values) or ``height``
    (its height above the support, :func:`autograsp.scene.height.height_units`, for ``model.input: rgh``)."""
    if channel not in ("depth", "height"):
        raise ValueError(f"augment channel {channel!r}: expected depth or height")
    root = Path(root)
    key = frame_key
    # grouped by an array: a one-element list (a single manual rectangle) would give tuple keys
    by_key = manual.groupby(np.array(keys_of(manual), dtype=object)) if len(manual) else []
    man = {k: R.from_frame(g) for k, g in by_key}
    keep = set(qa.loc[qa["keep"].astype(bool), "pair_id"]) & set(pairs["pair_id"])
    g = grasps.copy()
    if "removal_rank" not in g.columns:
        g["removal_rank"] = 0
    g = g.sort_values(["split", "sequence", "frame", "removal_rank", "pair_id"], kind="stable")
    by_frame = ["split", "sequence", "frame"]
    auto_all = {key(*t): R.from_frame(x) for t, x in g.groupby(by_frame, sort=True)} if len(g) else {}
    kept_rows = g[g["pair_id"].isin(keep) & (g["split"] == "train")]
    fr = frames.set_index(by_frame)
    jobs = []

    for (split, seq, fno), x in kept_rows.groupby(by_frame, sort=True) if len(kept_rows) else []:
        k = key(split, seq, fno)
        f = fr.loc[(split, seq, fno)]
        jobs.append(
            dict(
                split="train",
                frame_key=k,
                source_pair=k,
                random=True,
                factor=factor,
                rgb_path=str(root / f["rgb_path"]),
                depth_path=str(root / f["depth_path"]),
                auto=R.from_frame(x),
                manual=man.get(k, np.zeros((0, 5))),
                **_look(f, channel),
            )
        )
    labelled_seqs = {k.rsplit("/", 1)[0] for k in man}
    for (s, q, fno), f in fr.loc["test":"test"].iterrows() if "test" in fr.index.get_level_values(0) else []:
        k = key(s, q, fno)
        if k not in man and f"{s}/{q}" in labelled_seqs:
            continue
        jobs.append(
            dict(
                split="test",
                frame_key=k,
                source_pair=k,
                random=False,
                factor=1,
                rgb_path=str(root / f["rgb_path"]),
                depth_path=str(root / f["depth_path"]),
                auto=auto_all.get(k, np.zeros((0, 5))),
                manual=man.get(k, np.zeros((0, 5))),
                **_look(f, channel),
            )
        )
    return jobs


def cleared_jobs(frames: pd.DataFrame, root, views: int, channel: str = "depth", log=None) -> list[dict]:
    """Jobs of split ``background``: ``views`` random views of each train sequence's cleared frame, its last one
    (the protocol takes the pile away, one object at a time), with no rectangle. Trained as background
    (:class:`autograsp.model.data.ShardDataset`): the bare bin, its walls and the support, where a detector must
    find no grasp. A last frame whose truth segmentation (``seg_path``, the simulator's) still shows an object is
    left out (a pile not cleared), with a line to ``log``. A last frame without a truth (a real recording) is taken
    as cleared, with a line to ``log`` saying it was not checked: a recording that stops before the pile is gone
    has no cleared frame, so keep ``augment.cleared_views: 0`` for it.

    The job's views are drawn as a train frame's (:func:`random_transform`, seeded by the frame key), and with
    ``augment.workspace_share`` that share is blanked outside a box around the view's centre."""
    if views <= 0 or not len(frames):
        return []
    root = Path(root)
    if channel not in ("depth", "height"):
        raise ValueError(f"augment channel {channel!r}: expected depth or height")
    jobs = []
    train = frames[frames["split"] == "train"]
    for (split, seq), g in train.groupby(["split", "sequence"], sort=True):
        f = g.sort_values("frame").iloc[-1]
        k = frame_key(split, seq, int(f["frame"]))
        seg = f.get("seg_path")
        if isinstance(seg, str) and seg and (root / seg).is_file():
            ids = cv2.imread(str(root / seg), cv2.IMREAD_UNCHANGED)
            if ids is not None and (ids > 0).any():
                if log:
                    log(
                        f"{seg}: the last frame of {split}/{seq} still shows an object (truth ids "
                        f"{sorted(int(i) for i in np.unique(ids[ids > 0]))}): not a cleared frame, left out"
                    )
                continue
        elif log:  # a real recording: nothing to check it against
            log(
                f"{f['depth_path']}: the last frame of {split}/{seq} has no truth segmentation; trained as a cleared "
                f"frame (augment.cleared_views > 0 says the recording ends with the pile gone)"
            )
        jobs.append(
            dict(
                split="background",
                frame_key=k,
                source_pair="",
                random=True,
                factor=int(views),
                rgb_path=str(root / f["rgb_path"]),
                depth_path=str(root / f["depth_path"]),
                auto=np.zeros((0, 5)),
                manual=np.zeros((0, 5)),
                **_look(f, channel),
            )
        )
    return jobs


def write_shards(
    jobs: list[dict], cfg: AugmentParams, seed: int, out_dir, workers: int, progress=None
) -> dict[str, int]:
    """Run the jobs (in worker processes; order kept) and write shards of ``cfg.shard_size`` rows per
    split. Returns rows per split."""
    out = Path(out_dir)
    counts: dict[str, int] = {}
    buf: dict[str, list] = {}
    shard_no: dict[str, int] = {}

    def flush(split):
        rows = buf.pop(split, [])
        if not rows:
            return
        (out / split).mkdir(parents=True, exist_ok=True)
        t = pa.Table.from_pylist(rows, schema=SHARD)
        pq.write_table(
            t, out / split / f"shard-{shard_no.get(split, 0):05d}.parquet", compression="none", write_statistics=False
        )
        shard_no[split] = shard_no.get(split, 0) + 1

    args = [(j, cfg, seed) for j in jobs]
    ex = ProcessPoolExecutor(workers) if workers > 1 else None
    try:
        results = ex.map(augment_image, args, chunksize=2) if ex else map(augment_image, args)
        for rows in results:
            for r in rows:
                buf.setdefault(r["split"], []).append(r)
                counts[r["split"]] = counts.get(r["split"], 0) + 1
                if len(buf[r["split"]]) >= cfg.shard_size:
                    flush(r["split"])
            if progress:
                progress(1)
    finally:
        if ex:
            ex.shutdown()
    for s in list(buf):
        flush(s)
    return counts


def read_shards(folder) -> pd.DataFrame:
    files = sorted(Path(folder).glob("shard-*.parquet"))
    if not files:
        raise FileNotFoundError(f"{folder}: no shard-*.parquet")
    return pd.concat([pq.read_table(f).to_pandas() for f in files], ignore_index=True)
