"""How the pipeline grows with the data: labelling throughput at 1x and 10x the default data, the time to add one
recording (the labelling memo, ``label/memo.py``) against labelling everything again, training memory at 1x and
10x the shards (``bench/stream.py``), and ``dvc status`` over 1000 recordings.

- ``label``: the labelling chain (``label_recording``: masks, grasps, propagation, QA; PNG decoding and mask
  writing included) on the pipeline's frames (``data/frames.parquet``, after ``dvc repro ingest``) repeated
  under other sequence names, ``workers`` processes, no memo. Wall time and CPU seconds per pair (the latter
  is what a loaded machine distorts least).
- ``add one``: a memo that has seen the 17 default recordings, then the same 17 plus one more (a copy of one
  under a new name): the time of that run, against labelling all 18 with no memo.
- ``train``: ``bench/stream.py --kinds train`` (streamed shards, ``train.data: stream``): peak RSS and images/s
  at 1x and 10x.
- ``dvc status``: a DVC project whose one stage depends on a folder of 1000 recordings of 11 frames (RGB and
  depth PNGs of 64x48 px: the file count is what ``status`` pays for), timed after a first ``status`` has
  filled DVC's hash cache, as a user runs it between edits.

Usage: ``python bench/scale.py [--factors 1,10] [--skip-train] [--skip-status]``. The last line:
``label_pairs_per_s=<n> add_one_s=<t> add_one_full_s=<t> train_rss_ratio_10x=<r> status_s_1000=<t>``.
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np
import pandas as pd

from autograsp.config import load_params
from autograsp.label import memo
from autograsp.label.chain import label_recording

ROOT = Path(__file__).resolve().parents[1]


def _frames() -> pd.DataFrame:
    f = ROOT / "data/frames.parquet"
    if not f.is_file():
        sys.exit("bench/scale.py: run `make demo` (or `dvc repro ingest`) first: it reads data/frames.parquet")
    return pd.read_parquet(f)


def _replicate(frames: pd.DataFrame, times: int, tag: str = "r") -> pd.DataFrame:
    return pd.concat(
        [frames.assign(sequence=frames["sequence"] + f"_{tag}{i}") for i in range(times)], ignore_index=True
    )


def _pairs(frames: pd.DataFrame) -> int:
    return int((frames.groupby(["split", "sequence"]).size() - 1).sum())


def _label(frames: pd.DataFrame, p, cache: str) -> tuple[float, float]:
    """(wall s, CPU s of this process and its finished children) of one labelling run with memo ``cache``."""
    os.environ[memo.ENV] = cache
    ru0 = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        label_recording(frames, ROOT, p, tmp, workers=p.workers)
    wall = time.perf_counter() - t
    ru1 = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = sum(b.ru_utime + b.ru_stime - a.ru_utime - a.ru_stime for a, b in zip(ru0, ru1))
    return wall, cpu


def bench_label(factors, p) -> list[dict]:
    base = _frames()
    rows = []
    for k in factors:
        frames = _replicate(base, k)
        wall, cpu = _label(frames, p, "off")
        n = _pairs(frames)
        rows.append(dict(what=f"label {k}x", n=n, wall_s=wall, per_s=n / wall, cpu_ms_per_pair=1e3 * cpu / n))
        print(rows[-1], file=sys.stderr)
    return rows


def bench_add_one(p) -> dict:
    base = _frames()
    one = base[(base["split"] == "train") & (base["sequence"] == sorted(base["sequence"].unique())[0])]
    grown = pd.concat([base, one.assign(sequence=one["sequence"] + "_new")], ignore_index=True)
    with tempfile.TemporaryDirectory() as cache:
        _label(base, p, cache)  # the memo of the 17 recordings
        add, _ = _label(grown, p, cache)  # the 18th added
    full, _ = _label(grown, p, "off")  # all 18 from nothing
    return dict(what="add one to 17", add_one_s=add, add_one_full_s=full, share=add / full)


def bench_train() -> dict:
    out = subprocess.run(
        [sys.executable, str(ROOT / "bench/stream.py"), "--kinds", "train"], capture_output=True, text=True, check=True
    ).stdout
    print(out, file=sys.stderr)
    last = dict(kv.split("=") for kv in out.strip().splitlines()[-1].split())
    rss = re.findall(r"^train\s+stream\s+(\d+)x\s+\d+\s+[\d.]+\s+(\d+)\s+([\d.]+)", out, re.M)
    by = {int(f): (float(r), float(v)) for f, r, v in rss}
    return dict(
        what="train (stream)",
        rss_1x_mb=by[1][0],
        rss_10x_mb=by[10][0],
        images_per_s_1x=by[1][1],
        images_per_s_10x=by[10][1],
        ratio=float(last["train_stream_rss_ratio_10x"]),
    )


def bench_status(n_rec: int = 1000, frames: int = 11) -> dict:
    dvc = str(Path(sys.executable).parent / "dvc")
    env = {**os.environ, "DVC_NO_ANALYTICS": "1"}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        rng = np.random.default_rng(0)
        for r in range(n_rec):
            seq = work / "raw" / "train" / f"rec{r:04d}"
            (seq / "rgb").mkdir(parents=True)
            (seq / "depth").mkdir()
            for k in range(frames):
                cv2.imwrite(str(seq / "rgb" / f"{k:04d}.png"), rng.integers(0, 255, (48, 64, 3), dtype=np.uint8))
                cv2.imwrite(str(seq / "depth" / f"{k:04d}.png"), rng.integers(700, 900, (48, 64), dtype=np.uint16))
        (work / "dvc.yaml").write_text(
            "stages:\n  ingest:\n    cmd: python -c \"open('frames.txt', 'w').write('x')\"\n"
            "    deps:\n      - raw\n    outs:\n      - frames.txt\n"
        )
        run = lambda *a: subprocess.run([dvc, *a], cwd=work, env=env, capture_output=True, text=True, check=True)  # noqa: E731
        run("init", "--no-scm")
        run("config", "core.analytics", "false")
        run("config", "core.check_update", "false")
        t = time.perf_counter()
        run("repro")
        first = time.perf_counter() - t
        run("status")
        t = time.perf_counter()
        out = run("status").stdout
        warm = time.perf_counter() - t
    return dict(
        what=f"dvc status, {n_rec} recordings",
        files=n_rec * frames * 2,
        repro_s=first,
        status_s=warm,
        up_to_date="up to date" in out,
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--factors", default="1,10", help="labelling at these multiples of the default data")
    ap.add_argument("--skip-train", action="store_true")
    ap.add_argument("--skip-status", action="store_true")
    a = ap.parse_args()
    p = load_params(ROOT / "params.yaml")
    saved = os.environ.get(memo.ENV)
    label = bench_label([int(f) for f in a.factors.split(",")], p)
    add = bench_add_one(p)
    if saved is None:
        os.environ.pop(memo.ENV, None)
    else:
        os.environ[memo.ENV] = saved
    train = None if a.skip_train else bench_train()
    status = None if a.skip_status else bench_status()
    print(f"load average at the end: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; workers={p.workers}")
    print(f"{'measure':34} {'value':>40}")
    for r in label:
        print(
            f"{r['what']:34} {r['n']:>7d} pairs in {r['wall_s']:6.1f} s: {r['per_s']:5.1f} pairs/s, "
            f"{r['cpu_ms_per_pair']:4.0f} CPU ms/pair"
        )
    print(
        f"{add['what']:34} {add['add_one_s']:6.1f} s vs all again {add['add_one_full_s']:6.1f} s "
        f"({100 * add['share']:.0f} %)"
    )
    if train:
        print(
            f"{train['what']:34} peak RSS {train['rss_1x_mb']:.0f} MB at 1x, {train['rss_10x_mb']:.0f} MB at 10x "
            f"({train['ratio']:.2f}x); {train['images_per_s_1x']:.1f} / {train['images_per_s_10x']:.1f} images/s"
        )
    if status:
        print(
            f"{status['what']:34} {status['files']} files: status {status['status_s']:.1f} s "
            f"(first repro {status['repro_s']:.1f} s), up to date: {status['up_to_date']}"
        )
    print(
        f"label_pairs_per_s={label[0]['per_s']:.1f} add_one_s={add['add_one_s']:.1f} "
        f"add_one_full_s={add['add_one_full_s']:.1f} "
        f"train_rss_ratio_10x={train['ratio'] if train else float('nan'):.2f} "
        f"status_s_1000={status['status_s'] if status else float('nan'):.1f}"
    )


if __name__ == "__main__":
    main()
