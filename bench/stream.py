"""Peak memory and speed of the training data, in memory (``train.data: memory``) and streamed
(``train.data: stream``), at 1x and 10x the shards.

Synthetic augmentation shards (227 px RGB + depth PNGs of a smooth scene with bars and sensor noise,
about 140 kB a row), ``--shards`` files of ``--rows`` rows at 1x, the same files hard-linked 10 times at
10x. Each measurement runs in a fresh process and reports its peak RSS (``ru_maxrss``, plus the largest
DataLoader worker's with ``--workers``):

- ``data``: the data path alone, ``--batches`` batches of 4 decoded to tensors and targets;
- ``train``: ``train()`` itself for ``--steps`` steps (the default detector, ResNet-18, RG-D, random init).

``setup_s`` is the time before the first batch: reading the table (memory) or indexing the row groups and
hashing the rows for the resume check (stream). The memory mode at 10x needs about 10x the 1x memory, so
it runs only with ``--memory-10x``.

    python bench/stream.py                       # data and train rows, 1x and 10x
    python bench/stream.py --kinds data --batches 400

The last line: ``stream_rss_ratio_10x=<r> train_rss_1x_mb=<m> train_images_per_s_1x=<v> ...``.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

import cv2  # noqa: E402
import numpy as np  # noqa: E402
import pyarrow as pa  # noqa: E402
import pyarrow.parquet as pq  # noqa: E402

from autograsp.io.images import encode_png  # noqa: E402
from autograsp.io.schemas import SHARD  # noqa: E402

SIZE = 227


def synthetic_row(k: int, rng: np.random.Generator) -> dict:
    """One augmented image: a smooth ground, a few bars (logs), noise; depth in mm with the bars nearer."""
    yy, xx = np.mgrid[0:SIZE, 0:SIZE] / SIZE
    ground = 90 + 40 * np.sin(6 * xx + k) * np.cos(5 * yy)
    rgb = np.dstack([ground, ground * 0.9, ground * 0.7])
    depth = 1000 + 30 * yy
    rects = []
    for _ in range(int(rng.integers(3, 7))):
        x, y, a = rng.uniform(40, 187), rng.uniform(40, 187), rng.uniform(-90, 90)
        box = cv2.boxPoints(((x, y), (90, 14), a)).astype(np.int32)
        cv2.fillPoly(rgb, [box], [float(v) for v in rng.uniform(120, 220, 3)])
        cv2.fillPoly(depth, [box], 960.0)
        rects.append([x, y, a, 10.0, 18.0])
    rgb = np.clip(rgb + rng.normal(0, 4, rgb.shape), 0, 255).astype(np.uint8)
    depth = (depth + rng.normal(0, 2, depth.shape)).astype(np.uint16)
    return dict(
        image_id=f"train/b/{k:04d}#000",
        split="train",
        frame_key=f"train/b/{k:04d}",
        source_pair="b",
        variant=0,
        rgb_png=encode_png(cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)),
        depth_png=encode_png(depth),
        auto_rects=rects,
        manual_rects=[],
        transform=[1.0, 0, 0, 0, 1.0, 0],
        angle_deg=0.0,
        scale=1.0,
    )


def make_shards(folder: Path, shards: int, rows: int, distinct: int) -> None:
    """``shards`` files of ``rows`` rows (``distinct`` images repeated), written as augment writes them."""
    rng = np.random.default_rng(0)
    base = [synthetic_row(k, rng) for k in range(distinct)]
    table = pa.Table.from_pylist([base[i % distinct] for i in range(rows)], schema=SHARD)
    folder.mkdir(parents=True)
    pq.write_table(table, folder / "shard-00000.parquet", compression="none", write_statistics=False)
    for i in range(1, shards):
        os.link(folder / "shard-00000.parquet", folder / f"shard-{i:05d}.parquet")


def replicate(src: Path, dst: Path, times: int) -> None:
    dst.mkdir(parents=True)
    n = 0
    for _ in range(times):
        for f in sorted(src.glob("shard-*.parquet")):
            os.link(f, dst / f"shard-{n:05d}.parquet")
            n += 1


def child(kind: str, mode: str, folder: str, batches: int, steps: int, buffer: int, workers: int) -> dict:
    """One measurement in this process (``--child``)."""
    import torch

    from autograsp.augment import read_shards
    from autograsp.model.data import ShardDataset, collate
    from autograsp.model.detector import DetectorConfig
    from autograsp.model.stream import ShardIndex, ShardStream, stream_fingerprint

    torch.set_num_threads(2)
    t0 = time.perf_counter()
    if kind == "train":
        from autograsp.config import TrainParams
        from autograsp.model.train import train

        with tempfile.TemporaryDirectory() as tmp:
            run = TrainParams(
                labels="auto",
                iterations=steps,
                batch_size=4,
                lr=1e-4,
                schedule="constant",
                warmup_steps=0,
                device="cpu",
                data=mode,
                shuffle_buffer=buffer,
                loader_workers=workers,
            )
            s = train(
                folder, DetectorConfig(), run, 0, out_path=Path(tmp) / "d.pt", progress=False, log=lambda *_: None
            )
        images, seconds = s["steps"] * 4, s["timing"]["seconds"]
        setup = time.perf_counter() - t0 - seconds
    else:
        if mode == "memory":
            ds = ShardDataset(read_shards(folder), "auto", 19, "rgd")
            it = (collate([ds[i % len(ds)] for i in range(4 * b, 4 * b + 4)]) for b in range(batches))
        else:
            index = ShardIndex.build(folder, "auto")
            stream_fingerprint(index)
            it = iter(
                torch.utils.data.DataLoader(
                    ShardStream(index, 4, 0, 19, "rgd", buffer),
                    batch_size=None,
                    num_workers=workers,
                    collate_fn=lambda b: b,
                )
            )
        setup = time.perf_counter() - t0
        t1 = time.perf_counter()
        images = sum(len(next(it)[0]) for _ in range(batches))
        seconds = time.perf_counter() - t1
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    rss_w = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024 if workers else 0.0
    return dict(rss_mb=rss + workers * rss_w, images_per_s=images / seconds, setup_s=setup)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--shards", type=int, default=8, help="shard files at 1x (the default data: 8 of 1000 rows)")
    ap.add_argument("--rows", type=int, default=1000, help="rows per shard (augment.shard_size)")
    ap.add_argument(
        "--distinct",
        type=int,
        default=0,
        help="distinct synthetic images per shard (0: all; "
        "repeats would shrink the file: Parquet dictionary-encodes them)",
    )
    ap.add_argument("--kinds", default="data,train")
    ap.add_argument("--batches", type=int, default=300, help="data rows: batches of 4 read")
    ap.add_argument("--steps", type=int, default=8, help="train rows: training steps of 4 images")
    ap.add_argument("--buffer", type=int, default=1000, help="train.shuffle_buffer")
    ap.add_argument("--workers", type=int, default=0, help="train.loader_workers")
    ap.add_argument("--memory-10x", action="store_true", help="also the memory mode at 10x (about 10x its RAM)")
    ap.add_argument("--child", nargs=3, metavar=("KIND", "MODE", "FOLDER"), help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        print(json.dumps(child(*a.child, a.batches, a.steps, a.buffer, a.workers)))
        return
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        one, ten = Path(tmp) / "x1", Path(tmp) / "x10"
        make_shards(one, a.shards, a.rows, a.distinct or a.rows)
        replicate(one, ten, 10)
        gb = {1: sum(f.stat().st_size for f in one.glob("*.parquet")) / 1e9}
        gb[10] = 10 * gb[1]
        for kind in a.kinds.split(","):
            for mode, factor in (("memory", 1), ("memory", 10), ("stream", 1), ("stream", 10)):
                if mode == "memory" and factor == 10 and not a.memory_10x:
                    continue
                folder = one if factor == 1 else ten
                cmd = [
                    sys.executable,
                    __file__,
                    "--child",
                    kind,
                    mode,
                    str(folder),
                    "--batches",
                    str(a.batches),
                    "--steps",
                    str(a.steps),
                    "--buffer",
                    str(a.buffer),
                    "--workers",
                    str(a.workers),
                ]
                out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout.strip().splitlines()
                rows.append(
                    dict(
                        kind=kind,
                        data=mode,
                        factor=factor,
                        images=a.shards * a.rows * factor,
                        shards_gb=gb[factor],
                        **json.loads(out[-1]),
                    )
                )
                print(rows[-1], file=sys.stderr)
    print(
        f"{'kind':6} {'data':7} {'shards':>6} {'images':>7} {'GB':>6} {'peak RSS MB':>12} {'images/s':>9} "
        f"{'setup s':>8}"
    )
    for r in rows:
        print(
            f"{r['kind']:6} {r['data']:7} {str(r['factor']) + 'x':>6} {r['images']:7d} {r['shards_gb']:6.2f} "
            f"{r['rss_mb']:12.0f} {r['images_per_s']:9.1f} {r['setup_s']:8.1f}"
        )
    get = {(r["kind"], r["data"], r["factor"]): r for r in rows}
    summary = []
    for kind in a.kinds.split(","):
        s1, s10, m1 = get.get((kind, "stream", 1)), get.get((kind, "stream", 10)), get.get((kind, "memory", 1))
        if s1 and s10:
            summary.append(f"{kind}_stream_rss_ratio_10x={s10['rss_mb'] / s1['rss_mb']:.2f}")
            summary.append(f"{kind}_stream_rss_1x_mb={s1['rss_mb']:.0f}")
            summary.append(f"{kind}_stream_images_per_s_1x={s1['images_per_s']:.1f}")
        if m1:
            summary.append(f"{kind}_memory_rss_1x_mb={m1['rss_mb']:.0f}")
            summary.append(f"{kind}_memory_images_per_s_1x={m1['images_per_s']:.1f}")
    print(" ".join(summary))


if __name__ == "__main__":
    main()
