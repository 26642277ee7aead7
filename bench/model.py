"""Detector speed per backbone: training images per second and inference milliseconds per image.

Rows: each backbone with the params' RoI settings, and ResNet-18 with heavier RoI settings (RoI batch 128,
RoIAlign sampling 2, 600/300 proposals) to show what those settings cost on a CPU.

Synthetic 227x227 images with a few rectangles each (the numbers do not depend on content), the params'
head and proposal settings, torch threads as train.threads. Prints a table.
"""

import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from autograsp.config import load_params
from autograsp.io.images import encode_png
from autograsp.model.detector import DetectorConfig
from autograsp.model.predict import Detector
from autograsp.model.train import train

ROOT = Path(__file__).resolve().parents[1]


def table(n: int, size: int) -> pd.DataFrame:
    rng = np.random.default_rng(0)
    rows = []
    for _ in range(n):
        img = (rng.random((size, size, 3)) * 255).astype(np.uint8)
        rects = [[rng.uniform(40, size - 40), rng.uniform(40, size - 40), rng.uniform(-90, 90), 6.0, 22.0]
                 for _ in range(8)]
        rows.append(dict(rgb_png=encode_png(img), depth_png=b"", auto_rects=rects, manual_rects=rects))
    return pd.DataFrame(rows)


HEAVY_ROI = dict(roi_batch=128, roi_sampling=2, rpn_pre_nms_train=600, rpn_post_nms_train=300)


def main(backbones=("resnet18", "resnet50"), steps: int = 12) -> None:
    p = load_params(ROOT / "params.yaml")
    torch.set_num_threads(p.train.threads)
    size = p.augment.size
    dev = "cuda" if torch.cuda.is_available() else "cpu"
    print(f"{'backbone':>9} {'RoI settings':>22} {'batch':>5} {'train img/s':>12} {'infer ms/img':>13}  (device {dev}, "
          f"{torch.get_num_threads()} threads, {size}x{size})")
    rows = [(bb, "params.yaml", {}) for bb in backbones] + [(backbones[0], "128/sampling 2/600-300", HEAVY_ROI)]
    for bb, label, extra in rows:
        batch = p.train.batch_size
        cfg = DetectorConfig.from_dict({**DetectorConfig.from_params(p.model, p.augment, 0.001).to_dict(),
                                        "backbone": bb, "crop_px": size, **extra})
        with tempfile.TemporaryDirectory() as tmp:
            s = train(table(batch * steps, size), cfg, "auto", steps + 2, batch, 1e-4, 0, schedule="constant",
                      warmup_steps=0, device=dev,
                      out_path=Path(tmp) / "d.pt", progress=False, log=lambda *_: None)
            det = Detector.load(Path(tmp) / "d.pt", device=dev)
        img = (np.random.default_rng(1).random((size, size, 3)) * 255).astype(np.uint8)
        det.predict_resized(img)
        t = time.perf_counter()
        for _ in range(10):
            det.predict_resized(img)
        ms = (time.perf_counter() - t) / 10 * 1000
        print(f"{bb:>9} {label:>22} {batch:>5} {s['images_per_s']:>12.2f} {ms:>13.1f}")


if __name__ == "__main__":
    main(tuple(sys.argv[1:]) or ("resnet18", "resnet50"))
