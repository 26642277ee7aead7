"""Data-parallel training under torchrun on the CPU (gloo): 2 processes follow the loss curve of 1 process
with the same global batch, rank 0 alone writes, and a resumed 2-process run ends as an uninterrupted one.

The 2-process runs start this file under ``python -m torch.distributed.run`` on 127.0.0.1 with a free port
(the ``__main__`` block below is the worker). The network is tiny (64 px images, ResNet-18 C4 from random
initialisation, a few proposals); GroupNorm in its backbone (``tests/group_norm.py``) keeps the per-image computation independent of how
the global batch is split, so the curves differ only by the RPN / RoI sampling of each process and float
summation order.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest

from autograsp.config import TrainParams
from autograsp.io.images import encode_png

from group_norm import use_group_norm
from lazy import lazy

torch = lazy("torch")
pytestmark = pytest.mark.torch  # its tests share the one xdist worker that imports torch (conftest.py)
mdet = lazy("autograsp.model.detector")

CFG = dict(
    size=64,
    crop_px=64,
    head_width=32,
    roi_batch=64,
    rpn_pre_nms_train=40,
    rpn_post_nms_train=12,
    rpn_pre_nms_test=40,
    rpn_post_nms_test=12,
    input="rgb",
)
RUN = dict(progress=False, log=lambda *_: None)
TRAIN = dict(
    labels="auto", iterations=6, batch_size=4, lr=1e-3, schedule="constant", warmup_steps=0, checkpoint_every=3
)
TOL = 0.02  # the largest relative difference of a step's loss, 2 processes against 1 (measured: 3e-6 at
# steps 1-2, 0.4 % at step 6, as each process's RPN / RoI sampling draws its own samples)


def _table(n=8, size=64):
    """Bright bars on a dark ground, one grasp across each bar's middle."""
    rng = np.random.default_rng(0)
    rows = []
    for _ in range(n):
        img = np.full((size, size, 3), 30, np.uint8)
        y = int(rng.integers(16, 48))
        img[y - 5 : y + 5, 8:56] = (200, 150, 90)
        rows.append(
            dict(
                rgb_png=encode_png(cv2.cvtColor(img, cv2.COLOR_RGB2BGR)),
                depth_png=b"",
                auto_rects=[[31.5, y - 0.5, -90.0, 6.0, 14.0]],
                manual_rects=[],
            )
        )
    return pd.DataFrame(rows)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _torchrun(out: Path, nproc: int = 2) -> list[dict]:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(Path(__file__).resolve().parents[1] / "src")}
    cmd = [
        sys.executable,
        "-m",
        "torch.distributed.run",
        "--nnodes",
        "1",
        "--nproc_per_node",
        str(nproc),
        "--master_addr",
        "127.0.0.1",
        "--master_port",
        str(_free_port()),
        __file__,
        str(out),
    ]
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    return [json.loads((out / f"rank{k}.json").read_text()) for k in range(nproc)]


def _worker(out: Path) -> None:
    """One torchrun process: train, recording which checkpoints it wrote (and a copy of each working one)."""
    import autograsp.model.train as T

    use_group_norm()
    torch.set_num_threads(1)
    real, calls = T.save_checkpoint, []

    def save(path, model, optimizer, step, *a):
        real(path, model, optimizer, step, *a)
        calls.append([Path(path).name, step])
        if optimizer is not None:
            shutil.copy(path, f"{path}.{step}")

    T.save_checkpoint = save
    real_step, weights = T._step, []

    def step(net, *a):  # a digest of this process's weights after each step
        rec = real_step(net, *a)
        weights.append(hashlib.sha256(b"".join(p.detach().numpy().tobytes() for p in net.parameters())).hexdigest())
        return rec

    T._step = step
    s = T.train(
        _table(),
        mdet.DetectorConfig(**CFG),
        TrainParams(**TRAIN),
        0,
        out_path=out / "d.pt",
        resume_path=out / "last.pt",
        live_dir=out / "live",
        **RUN,
    )
    rank = int(os.environ["RANK"])
    (out / f"rank{rank}.json").write_text(
        json.dumps(dict(calls=calls, steps=s["steps"], steps_run=s["timing"]["steps_run"], weights=weights))
    )


@pytest.mark.slow  # two torchrun launches of 2 processes each: about a minute of CPU
def test_two_gloo_processes_follow_one_and_resume(tmp_path, monkeypatch):
    from autograsp.model.train import train

    monkeypatch.setitem(mdet.BACKBONES, "resnet18", mdet.BACKBONES["resnet18"])  # undone after the test
    use_group_norm()
    torch.set_num_threads(2)
    one = train(_table(), mdet.DetectorConfig(**CFG), TrainParams(**TRAIN), 0, out_path=tmp_path / "one.pt", **RUN)
    a = tmp_path / "a"
    a.mkdir()
    r0, r1 = _torchrun(a)
    assert r1["calls"] == [] and [c[0] for c in r0["calls"]] == ["last.pt", "last.pt", "d.pt", "last.pt"]
    assert (a / "live" / "metrics.json").is_file() and r0["steps"] == r1["steps"] == 6
    assert r0["weights"] == r1["weights"]  # gradients averaged: both processes hold the same weights every step
    l1 = torch.load(tmp_path / "one.pt", weights_only=True)["losses"]
    l2 = torch.load(a / "d.pt", weights_only=True)["losses"]
    rel = np.abs(np.subtract(l2, l1)) / np.abs(l1)
    assert one["steps"] == 6 and rel.max() < TOL, (l1, l2)
    # resume: the step-3 working checkpoint of run a, trained on to step 6 by 2 new processes
    b = tmp_path / "b"
    b.mkdir()
    shutil.copy(a / "last.pt.3", b / "last.pt")
    s0, _ = _torchrun(b)
    assert (s0["steps"], s0["steps_run"]) == (6, 3)
    ka, kb = (torch.load(p / "d.pt", weights_only=True) for p in (a, b))
    assert kb["losses"] == ka["losses"]
    assert all(torch.equal(v, kb["state_dict"][k]) for k, v in ka["state_dict"].items())


if __name__ == "__main__":
    _worker(Path(sys.argv[1]))
