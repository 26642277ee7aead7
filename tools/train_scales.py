"""The spread of a run's training scales: metres per network pixel of its training views, against the one scale
its checkpoint records (``DetectorConfig.input_m_per_px``, the scale ``predict(view="frame")`` cuts views at).

A detector trained with randomised camera heights (``sim.domain.height_m``), tilts and focal lengths has seen its
training objects over a range of metres per pixel, not at one. Views at a multiple of the recorded scale that
lies inside that range (``evaluate.view_scales``) show the network objects at sizes it was trained on; this
prints the range, so the multiple is read off the training data, not tuned on test frames.

Each train frame's scale is its scene depth (the median valid reading, :func:`autograsp.model.tiles.
scene_depth_m`) / (fx x augment.size / augment.crop_px): what one network pixel spans at the frame's middle
depth in an unshifted, unrotated view (augment's views are cut at one pixel scale, so the frames' spread is the
views'). The factors printed are those scales' percentiles over the checkpoint's recorded scale.

Usage: python tools/train_scales.py NAME [NAME ...]   (NAME: a DVC experiment or git revision whose frames,
raw data and checkpoint are in the DVC cache; ``workspace``: this checkout's data/ and models/final.pt)
Prints one table row per NAME.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "tools"))

from autograsp.config import load_params  # noqa: E402
from autograsp.model import tiles as T  # noqa: E402

PERCENTILES = (10, 25, 50, 75, 90)


def sources(name: str):
    """(frames table, raw-file reader: path relative to data/raw -> file path, checkpoint path, augment params)."""
    from reevaluate import cache_file, model_path, revision_outs

    if name == "workspace":
        p = load_params(ROOT / "params.yaml")
        return (pd.read_parquet(ROOT / "data" / "frames.parquet"), lambda rel: ROOT / "data" / "raw" / rel,
                ROOT / "models" / "final.pt", p.augment)
    from exp_table import exp_refs

    outs = revision_outs(name)
    listing = {e["relpath"]: e["md5"] for e in json.loads(cache_file(outs["data/raw"]).read_text())}
    ref = exp_refs().get(name, name)
    params = yaml.safe_load(subprocess.check_output(["git", "show", f"{ref}:params.yaml"], cwd=ROOT, text=True))
    aug = load_params(ROOT / "params.yaml", [f"augment.{k}={params['augment'][k]}" for k in ("size", "crop_px")]).augment
    return (pd.read_parquet(cache_file(outs["data/frames.parquet"])), lambda rel: cache_file(listing[rel]),
            model_path(name), aug)


def scales(name: str) -> tuple[np.ndarray, float | None]:
    """(each train frame's metres per network pixel, the checkpoint's recorded ``input_m_per_px``)."""
    from autograsp.model.predict import Detector

    frames, raw, ckpt, aug = sources(name)
    vals = []
    for _, r in frames[frames["split"] == "train"].iterrows():
        rel = str(r["depth_path"]).removeprefix("data/raw/")
        d = cv2.imread(str(raw(rel)), cv2.IMREAD_UNCHANGED)
        if d is None:
            continue
        d = d.astype(np.float64)
        z = T.scene_depth_m(np.where(d > 0, float(r["depth_offset_m"]) + d * float(r["depth_scale_m"]), 0.0))
        if z is not None:
            vals.append(z / (float(r["fx"]) * aug.size / aug.crop_px))
    return np.array(vals), Detector.load(ckpt).cfg.input_m_per_px


def main(names: list[str]) -> int:
    if not names:
        print(__doc__)
        return 2
    cols = " | ".join(f"p{q}" for q in PERCENTILES)
    print(f"| run | train frames | recorded mm/px | {cols} (x recorded) |")
    print("|---|---|---|" + "---|" * len(PERCENTILES))
    for name in names:
        v, rec = scales(name)
        if not len(v) or rec is None:
            print(f"| {name} | {len(v)} | {rec} | " + " | ".join("" for _ in PERCENTILES) + " |")
            continue
        q = np.percentile(v, PERCENTILES) / rec
        print(f"| {name} | {len(v)} | {rec * 1000:.2f} | " + " | ".join(f"{x:.2f}" for x in q) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
