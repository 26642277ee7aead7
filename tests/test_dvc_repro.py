"""`dvc repro` is never stale: with ingest.raw_dir pointing at a copied recording, changing one depth PNG
makes DVC rerun masks and what follows (the recording's pixels are a dep, not only frames.parquet's paths)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from autograsp.config import Params, to_dict
from autograsp.io.camera import Camera, write_camera
from autograsp.io.images import write_depth, write_rgb
from conftest import REPO

pytestmark = pytest.mark.slow


def _dvc(cwd: Path, *args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "DVC_NO_ANALYTICS": "1", "PATH": f"{Path(sys.executable).parent}:{os.environ['PATH']}"}
    return subprocess.run(
        [str(Path(sys.executable).parent / "dvc"), *args], cwd=cwd, env=env, text=True, capture_output=True, timeout=300
    )


def _recording(seq: Path, boxes: list[tuple[int, int, int, int]]) -> None:
    """Frames of a table at 0.8 m with boxes 6 cm high; frame k has the first k boxes removed."""
    H, W = 120, 160
    for k in range(len(boxes) + 1):
        d = np.full((H, W), 0.8, np.float32)
        rgb = np.full((H, W, 3), 120, np.uint8)
        for x0, y0, x1, y1 in boxes[k:]:
            d[y0:y1, x0:x1] = 0.74
            rgb[y0:y1, x0:x1] = (200, 120, 40)
        write_depth(seq / "depth" / f"{k:04d}.png", d, 0.001)
        write_rgb(seq / "rgb" / f"{k:04d}.png", rgb)
    write_camera(seq / "camera.json", Camera(W, H, 150.0, 150.0, 79.5, 59.5, 0.001))


def test_changed_depth_png_reruns_masks_and_after(tmp_path):
    work = tmp_path / "proj"
    work.mkdir()
    for item in ("dvc.yaml", "stages", "src", "qa"):
        src = REPO / item
        if src.is_dir():
            shutil.copytree(src, work / item, ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
        elif src.exists():
            shutil.copy(src, work / item)
    (work / "qa").mkdir(exist_ok=True)
    (work / "qa/rejects.csv").touch()
    p = to_dict(Params())  # the defaults (= params.yaml, tests/test_config.py)
    p["ingest"]["raw_dir"] = "rec"
    (work / "params.yaml").write_text(yaml.safe_dump(p, sort_keys=False))
    _recording(work / "rec/train/seq01", [(20, 30, 70, 45), (90, 60, 140, 76)])
    assert _dvc(work, "init", "--no-scm").returncode == 0
    for key in ("core.analytics", "core.check_update"):
        _dvc(work, "config", key, "false")
    run = _dvc(work, "repro", "masks")
    assert run.returncode == 0, run.stderr[-3000:]
    st = _dvc(work, "status", "masks", "--json")
    assert json.loads(st.stdout or "{}") == {}, st.stdout  # up to date
    before = (work / "data/pairs.parquet").read_bytes()

    # change the pixels of one depth frame: paths in frames.parquet stay the same
    _recording(work / "rec/train/seq01", [(20, 30, 70, 45), (90, 60, 150, 80)])
    st = json.loads(_dvc(work, "status", "masks", "--with-deps", "--json").stdout)
    assert {"masks", "ingest"} <= set(st), st
    assert st["masks"] == [{"changed deps": {"rec": "modified"}}], st["masks"]
    dry = _dvc(work, "repro", "--dry", "masks")
    assert "Running stage 'masks'" in dry.stdout, dry.stdout
    run = _dvc(work, "repro", "masks")
    assert run.returncode == 0, run.stderr[-3000:]
    assert (work / "data/pairs.parquet").read_bytes() != before
