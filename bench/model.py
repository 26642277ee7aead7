"""Detector speed per network family, backbone and runtime (torch; onnxruntime on the CPU, the file of
``autograsp export model``): training images per second, parameters, and inference
milliseconds per image, for one network view (size x size) and for a whole 640x480 frame.

Rows: Faster R-CNN on each backbone with the params' RoI settings, ResNet-18 with heavier RoI settings (RoI
batch 128, RoIAlign sampling 2, 600/300 proposals) to show what those settings cost on a CPU, and the pixel-wise
family (``model.family: grconv``) at the params' width and blocks and at GR-ConvNet's own (32 channels, 5 blocks).

Synthetic images with a few rectangles each and a synthetic depth (the numbers do not depend on content),
the params' model (RG-D input by default), head and proposal settings, torch threads as train.threads.
``view ms``: ``Detector.predict_resized`` on one size x size view; ``centre ms``: ``Detector.predict`` on a
640x480 RGB + depth (m) frame, its default centre view (warps, depth conversion and candidate selection
included); ``frame ms``: the same with ``view="frame"``, tiles covering the whole frame (``views`` of them:
no camera here, so at the pixel scale ``augment.crop_px``, two 480 px tiles). Runtimes: torch, onnxruntime
(``autograsp export model``) and onnxruntime int8 (``--int8``: 8-bit convolutions, calibrated here on the
synthetic training images). Prints a table.

A random-init network on synthetic images passes other candidates to the ridge scan and the NMS than a trained
one on a pile, so a second table times the pipeline's own detector (``models/detector.pt``, after ``dvc repro``)
on real test frames with their camera (the scan's length in metres, the 3-D fields), the median over 20 frames,
each runtime: the numbers a robot cell sees.
"""

import logging
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from autograsp.config import TrainParams, load_params
from autograsp.io.images import encode_png
from autograsp.model.detector import DetectorConfig
from autograsp.model.onnx import calibration_images, export_onnx
from autograsp.model.predict import Detector
from autograsp.model.train import train

ROOT = Path(__file__).resolve().parents[1]
FRAME_W, FRAME_H = 640, 480


def synthetic_depth(rng: np.random.Generator, h: int, w: int) -> np.ndarray:
    """(h, w) uint16 depth in mm: a ground plane near 950 mm with a few raised blobs, a few holes."""
    d = np.full((h, w), 950.0) + rng.normal(0, 2, (h, w))
    for _ in range(6):
        y, x, r = rng.uniform(0, h), rng.uniform(0, w), rng.uniform(10, 40)
        yy, xx = np.mgrid[:h, :w]
        d[(yy - y) ** 2 + (xx - x) ** 2 < r * r] -= 40
    d[rng.random((h, w)) < 0.01] = 0
    return d.astype(np.uint16)


def table(n: int, size: int) -> pd.DataFrame:
    rng = np.random.default_rng(0)
    rows = []
    for _ in range(n):
        img = (rng.random((size, size, 3)) * 255).astype(np.uint8)
        rects = [
            [rng.uniform(40, size - 40), rng.uniform(40, size - 40), rng.uniform(-90, 90), 6.0, 22.0] for _ in range(8)
        ]
        rows.append(
            dict(
                rgb_png=encode_png(img),
                depth_png=encode_png(synthetic_depth(rng, size, size)),
                auto_rects=rects,
                manual_rects=rects,
            )
        )
    return pd.DataFrame(rows)


def ms_per_call(fn, n: int = 5) -> float:
    fn()
    t = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t) / n * 1000


HEAVY_ROI = dict(roi_batch=128, roi_sampling=2, rpn_pre_nms_train=600, rpn_post_nms_train=300)


def main(backbones=("resnet18", "resnet50"), steps: int = 12) -> None:
    p = load_params(ROOT / "params.yaml")
    torch.set_num_threads(p.train.threads)
    size = p.augment.size
    dev = "cuda" if torch.cuda.is_available() else "cpu"
    rng = np.random.default_rng(1)
    view = (rng.random((size, size, 3)) * 255).astype(np.uint8)
    view_d = synthetic_depth(rng, size, size)
    frame = (rng.random((FRAME_H, FRAME_W, 3)) * 255).astype(np.uint8)
    frame_d = synthetic_depth(rng, FRAME_H, FRAME_W) * 0.001
    logging.getLogger("autograsp.predict").setLevel(logging.ERROR)  # random-init: no grasp, every call
    print(
        f"{'network':>9} {'settings':>22} {'params M':>8} {'batch':>5} {'train img/s':>12} {'runtime':>11} "
        f"{'view ms':>8} {'centre ms':>9} {'frame ms':>9} {'views':>5}  (device {dev}, "
        f"{torch.get_num_threads()} threads, input {p.model.input}, view {size}x{size}, frame {FRAME_W}x{FRAME_H})"
    )
    rows = [(bb, "params.yaml", {}) for bb in backbones] + [(backbones[0], "128/sampling 2/600-300", HEAVY_ROI)]
    rows += [
        ("grconv", f"width {w}, {b} blocks", dict(family="grconv", grconv_width=w, grconv_blocks=b))
        for w, b in ((p.model.grconv_width, p.model.grconv_blocks), (32, 5))
    ]
    for bb, label, extra in rows:
        batch = p.train.batch_size
        cfg = DetectorConfig.from_dict(
            {
                **DetectorConfig.from_params(p.model, p.augment, 0.001).to_dict(),
                **({} if bb == "grconv" else {"backbone": bb}),
                **extra,
            }
        )
        with tempfile.TemporaryDirectory() as tmp:
            run = TrainParams(
                labels="auto",
                iterations=steps + 2,
                batch_size=batch,
                lr=1e-4,
                schedule="constant",
                warmup_steps=0,
                device=dev,
            )
            s = train(
                table(batch * steps, size),
                cfg,
                run,
                0,
                out_path=Path(tmp) / "d.pt",
                progress=False,
                log=lambda *_: None,
            )
            dets = {"torch": Detector.load(Path(tmp) / "d.pt", device=dev)}
            export_onnx(dets["torch"], Path(tmp) / "d.onnx")
            dets["onnxruntime"] = Detector.load(Path(tmp) / "d.onnx")  # CPU, train.threads intra-op threads
            (Path(tmp) / "shards").mkdir()
            table(16, size).to_parquet(Path(tmp) / "shards" / "shard-00000.parquet")
            cal = calibration_images(Path(tmp) / "shards", 16, cfg.input)
            export_onnx(dets["torch"], Path(tmp) / "q.onnx", calibration=cal)
            dets["ort int8"] = Detector.load(Path(tmp) / "q.onnx")
        n_par = sum(q.numel() for q in dets["torch"].model.parameters()) / 1e6
        d_view = view_d if cfg.input == "rgd" else None
        d_frame = frame_d if cfg.input == "rgd" else None
        n_views = len(dets["torch"].views(FRAME_W, FRAME_H, view="frame")[0])
        for rt, det in dets.items():
            v_ms = ms_per_call(lambda: det.predict_resized(view, d_view))
            c_ms = ms_per_call(lambda: det.predict(frame, d_frame))
            f_ms = ms_per_call(lambda: det.predict(frame, d_frame, view="frame"))
            ips = s["timing"]["images_per_s"]
            print(
                f"{bb:>9} {label:>22} {n_par:>8.2f} {batch:>5} {ips:>12.2f} {rt:>11} {v_ms:>8.1f} "
                f"{c_ms:>9.1f} {f_ms:>9.1f} {n_views:>5}"
            )


def trained(n_frames: int = 20) -> None:
    """The second table (module docstring): models/detector.pt on the test frames, each runtime."""
    from autograsp.core.views import centre_transform, warp_image
    from autograsp.io.camera import Camera
    from autograsp.io.images import read_depth, read_rgb
    from autograsp.model.predict import depth_units

    ckpt, fpath = ROOT / "models/detector.pt", ROOT / "data/frames.parquet"
    if not (ckpt.is_file() and fpath.is_file() and (ROOT / "data/augmented/train").is_dir()):
        print("\n(no trained detector: run `dvc repro` for the table of models/detector.pt on test frames)")
        return
    frames = pd.read_parquet(fpath)
    frames = frames[frames["split"] == "test"]
    frames = frames[frames["frame"] < frames.groupby("sequence")["frame"].transform("max")]  # not the bare floor
    logging.getLogger("autograsp.predict").setLevel(logging.ERROR)
    frames = frames.iloc[:: max(1, len(frames) // n_frames)][:n_frames]
    ims = [
        (
            read_rgb(ROOT / r.rgb_path),
            read_depth(ROOT / r.depth_path, r.depth_scale_m, r.depth_offset_m),
            Camera(fx=r.fx, fy=r.fy, cx=r.cx, cy=r.cy, width=int(r.width), height=int(r.height)),
        )
        for r in frames.itertuples()
    ]
    torch_det = Detector.load(ckpt)
    cfg = torch_det.cfg
    print(
        f"\nmodels/detector.pt ({cfg.family}, {cfg.backbone}, {cfg.rpn_post_nms_test} proposals) on {len(ims)} "
        f"test frames {ims[0][0].shape[1]}x{ims[0][0].shape[0]}, median ms per call:"
    )
    print(f"{'runtime':>11} {'view ms':>8} {'centre ms':>9} {'frame ms':>9} {'views':>5}")
    with tempfile.TemporaryDirectory() as tmp:
        export_onnx(torch_det, Path(tmp) / "d.onnx")
        cal = calibration_images(ROOT / "data/augmented/train", 32, cfg.input)
        export_onnx(torch_det, Path(tmp) / "q.onnx", calibration=cal)
        dets = {
            "torch": torch_det,
            "onnxruntime": Detector.load(Path(tmp) / "d.onnx"),
            "ort int8": Detector.load(Path(tmp) / "q.onnx"),
        }
    for rt, det in dets.items():
        tf = det.views(*ims[0][0].shape[1::-1], ims[0][1], ims[0][2], view="frame")[0]
        row = [rt]
        for view in ("view", "centre", "frame"):
            ts = []
            for rgb, d, cam in ims:
                if view == "view":
                    c = centre_transform(cam.width, cam.height, cfg.size, cfg.crop_px)
                    args = (
                        warp_image(rgb, c, cfg.size),
                        warp_image(depth_units(d, cfg.depth_scale_m), c, cfg.size, nearest=True),
                    )
                    call = lambda: det.predict_resized(*args)  # noqa: E731
                else:
                    call = lambda: det.predict(rgb, d, cam, view=view)  # noqa: E731
                call()
                t = time.perf_counter()
                call()
                ts.append(time.perf_counter() - t)
            row.append(f"{1e3 * np.median(ts):.1f}")
        print(f"{row[0]:>11} {row[1]:>8} {row[2]:>9} {row[3]:>9} {len(tf):>5}")


if __name__ == "__main__":
    main(tuple(sys.argv[1:]) or ("resnet18", "resnet50"))
    trained()
