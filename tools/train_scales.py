"""The spread of a run's training scales: metres per network pixel of its training views, against the one scale
its checkpoint records (``DetectorConfig.input_m_per_px``, the scale ``predict(view="frame")`` cuts views at).

A detector trained with randomised camera heights (``sim.domain.height_m``), tilts and focal lengths has seen its
training objects over a range of metres per pixel, not at one. Views at a multiple of the recorded scale that
lies inside that range (``inference.view_scales``) show the network objects at sizes it was trained on; this
prints the range, so the multiple is read off the training data, not tuned on test frames.

Each training view's scale is its source frame's scene depth (the median valid reading, :func:`autograsp.model.
tiles.scene_depth_m`) / (fx x the view's ``scale``, view px per source px, from the augmentation shards): what one
network pixel spans at the frame's middle depth. With ``augment.zoom`` the views of one frame differ in scale; without
it they share it (size / crop_px). Where a run's shards are not in the cache, each train frame counts once at
size / crop_px (a zoomed run's range then reads too narrow, and says so). The factors printed are those scales'
percentiles over the checkpoint's recorded scale.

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
    """(frames table, raw-file reader: path relative to data/raw -> file path, checkpoint path, augment params,
    the train shards' files: a list, empty where they are not at hand)."""
    from reevaluate import cache_file, model_path, revision_outs

    if name == "workspace":
        p = load_params(ROOT / "params.yaml")
        return (
            pd.read_parquet(ROOT / "data" / "frames.parquet"),
            lambda rel: ROOT / "data" / "raw" / rel,
            ROOT / "models" / "final.pt",
            p.augment,
            sorted((ROOT / "data" / "augmented" / "train").glob("shard-*.parquet")),
        )
    from exp_table import exp_refs

    outs = revision_outs(name)
    listing = {e["relpath"]: e["md5"] for e in json.loads(cache_file(outs["data/raw"]).read_text())}
    ref = exp_refs().get(name, name)
    params = yaml.safe_load(subprocess.check_output(["git", "show", f"{ref}:params.yaml"], cwd=ROOT, text=True))
    keys = [k for k in ("size", "crop_px", "zoom") if k in params["augment"]]
    aug = load_params(ROOT / "params.yaml", [f"augment.{k}={params['augment'][k]}" for k in keys]).augment
    shards = []
    dir_file = cache_file(outs["data/augmented"]) if "data/augmented" in outs else None
    if dir_file is not None and dir_file.is_file():
        shards = [
            cache_file(e["md5"])
            for e in sorted(json.loads(dir_file.read_text()), key=lambda e: e["relpath"])
            if e["relpath"].startswith("train/shard-")
        ]
        shards = shards if all(f.is_file() for f in shards) else []
    return (
        pd.read_parquet(cache_file(outs["data/frames.parquet"])),
        lambda rel: cache_file(listing[rel]),
        model_path(name),
        aug,
        shards,
    )


def scales(name: str) -> tuple[np.ndarray, float | None, int]:
    """(each training view's metres per network pixel, the checkpoint's recorded ``input_m_per_px``, the number of
    train frames), the views' from the shards where at hand, else one per train frame at size / crop_px."""
    import pyarrow.parquet as pq

    from autograsp.core.keys import keys_of
    from autograsp.model.predict import Detector

    frames, raw, ckpt, aug, shards = sources(name)
    train = frames[frames["split"] == "train"]
    z_fx = {}
    for key, (_, r) in zip(keys_of(train), train.iterrows()):
        rel = str(r["depth_path"]).removeprefix("data/raw/")
        d = cv2.imread(str(raw(rel)), cv2.IMREAD_UNCHANGED)
        if d is None:
            continue
        d = d.astype(np.float64)
        z = T.scene_depth_m(np.where(d > 0, float(r["depth_offset_m"]) + d * float(r["depth_scale_m"]), 0.0))
        if z is not None:
            z_fx[key] = z / float(r["fx"])
    rec = Detector.load(ckpt).cfg.input_m_per_px
    if not shards:
        if tuple(aug.zoom) != (1.0, 1.0):
            print(
                f"{name}: no train shards in the cache; augment.zoom {list(aug.zoom)} is left out of the range",
                file=sys.stderr,
            )
        return np.array([v / (aug.size / aug.crop_px) for v in z_fx.values()]), rec, len(z_fx)
    views = pd.concat([pq.read_table(f, columns=["frame_key", "scale"]).to_pandas() for f in shards])
    views = views[views["frame_key"].isin(z_fx.keys())]
    return (views["frame_key"].map(z_fx).to_numpy(float) / views["scale"].to_numpy(float)), rec, len(z_fx)


def main(names: list[str]) -> int:
    if not names:
        print(__doc__)
        return 2
    cols = " | ".join(f"p{q}" for q in PERCENTILES)
    print(f"| run | train frames | views | recorded mm/px | {cols} (x recorded) |")
    print("|---|---|---|---|" + "---|" * len(PERCENTILES))
    for name in names:
        v, rec, n = scales(name)
        if not len(v) or rec is None:
            print(f"| {name} | {n} | {len(v)} | {rec} | " + " | ".join("" for _ in PERCENTILES) + " |")
            continue
        q = np.percentile(v, PERCENTILES) / rec
        print(f"| {name} | {n} | {len(v)} | {rec * 1000:.2f} | " + " | ".join(f"{x:.2f}" for x in q) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
