"""The labels are the same bits whichever BLAS kernel the CPU gets (autograsp/core/exact.py).

A fresh clone on an AMD EPYC produced another ``data/grasps.parquet`` than the machine that wrote dvc.lock
(an Intel with AVX-512): same code, same inputs, same library versions. ``OPENBLAS_CORETYPE=SkylakeX`` on the
EPYC gave the old bytes back. numpy sends ``@`` and the 1-D norm to OpenBLAS, whose kernels round a
dot product differently (with and without FMA). Here the spine, the grasp rectangles, the propagation's
motion and augment's warp run on random masks under two OpenBLAS kernels that every x86-64 CPU with AVX2 can
run; before the label path stopped using BLAS the two gave different bytes (and SkylakeX a third).
"""

import platform
import subprocess
import sys
from pathlib import Path

import pytest

PROBE = r"""
import hashlib
import cv2, numpy as np, pandas as pd
from autograsp.core.views import make_transform, warp_rects
from autograsp.config import GraspParams
from autograsp.label.pair import grasp_pair
from autograsp.label.propagate import moved_rects
rng = np.random.default_rng(0)
h = hashlib.sha256()
for _ in range(60):
    m = np.zeros((240, 320), np.uint8)
    c = (float(rng.uniform(80, 240)), float(rng.uniform(60, 180)))
    size = (float(rng.uniform(60, 150)), float(rng.uniform(14, 40)))
    cv2.fillPoly(m, [cv2.boxPoints((c, size, float(rng.uniform(-90, 90)))).round().astype(np.int32)], 1)
    ys, xs = np.nonzero(m)
    rects = np.asarray(grasp_pair(m, (xs.min(), ys.min(), xs.max(), ys.max()), None, None, GraspParams())[0],
                       np.float64)
    h.update(rects.tobytes())
    a = np.deg2rad(rng.uniform(-5, 5))
    T = np.array([[np.cos(a), -np.sin(a), rng.uniform(-3, 3)], [np.sin(a), np.cos(a), rng.uniform(-3, 3)]])
    g = pd.DataFrame(rects, columns=["x", "y", "theta", "w", "h"])
    h.update(moved_rects(g, T, 320, 240)[["x", "y"]].to_numpy().tobytes())
    tf = make_transform(320, 240, 227, 200, rng.uniform(0, 360), rng.uniform(-20, 20, 2))
    h.update(warp_rects(rects, tf).tobytes())
print(len(rects), h.hexdigest())
"""


def _has_avx2() -> bool:
    try:
        return " avx2" in Path("/proc/cpuinfo").read_text()
    except OSError:
        return False


@pytest.mark.slow  # two subprocesses that import the labeller (a few seconds)
@pytest.mark.skipif(
    platform.machine() != "x86_64" or not _has_avx2(),
    reason="needs an x86-64 CPU with AVX2 (OpenBLAS's Haswell kernel) and /proc/cpuinfo",
)
def test_labels_do_not_depend_on_the_blas_kernel():
    out = {}
    for core in ("Nehalem", "Haswell"):
        env = {"OPENBLAS_CORETYPE": core, "PATH": "/usr/bin:/bin", "PYTHONHASHSEED": "0"}
        r = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, env=env, timeout=300)
        assert r.returncode == 0, r.stderr[-2000:]
        out[core] = r.stdout.strip()
    n, digest = out["Nehalem"].split()
    assert int(n) > 0  # the probe made rectangles
    assert out["Haswell"] == out["Nehalem"], out
