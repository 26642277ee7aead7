"""Inference: ``Detector.load(path).predict(rgb, depth=None, camera=None)`` -> grasps for a robot."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from autograsp import rect as R
from autograsp.augment import centre_transform, unwarp_rects, warp_image
from autograsp.io.camera import Camera
from autograsp.model.data import image_tensor
from autograsp.model.detector import DetectorConfig, build_detector


def grasp_3d(g: np.ndarray, depth_m: np.ndarray, cam: Camera, win: int = 3) -> dict | None:
    """3-D centre (m, camera frame: x right, y down, z forward), unit closing axis and opening (m) of a grasp
    (x, y, theta, w, h in source pixels), from the median valid depth around its centre. None without a
    reading."""
    x, y, theta, w, h = g
    H, W = depth_m.shape
    xi, yi = int(round(x)), int(round(y))
    patch = depth_m[max(yi - win, 0):yi + win + 1, max(xi - win, 0):xi + win + 1]
    v = patch[patch > 0]
    if len(v) == 0:
        return None
    z = float(np.median(v))
    t = np.deg2rad(theta)
    a = np.array([np.cos(t), np.sin(t)]) * h / 2
    p0, p1 = cam.backproject(x - a[0], y - a[1], z), cam.backproject(x + a[0], y + a[1], z)
    axis = p1 - p0
    opening = float(np.linalg.norm(axis))
    return {"center_m": cam.backproject(x, y, z).tolist(), "axis": (axis / opening).tolist(), "opening_m": opening}


class Detector:
    def __init__(self, model, cfg: DetectorConfig, device="cpu"):
        self.model, self.cfg, self.device = model.eval(), cfg, torch.device(device)

    @classmethod
    def load(cls, path, device: str = "cpu") -> "Detector":
        ck = torch.load(Path(path), map_location=device, weights_only=False)
        cfg = DetectorConfig.from_dict(ck["config"])
        model = build_detector(cfg, pretrained=False, log=lambda *_: None)
        model.load_state_dict(ck["state_dict"])
        return cls(model.to(device), cfg, device)

    @torch.no_grad()
    def predict_resized(self, rgb: np.ndarray, depth_raw: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Raw detections on a size x size image: (rects (N, 5) in its pixels, scores, angle classes)."""
        x = image_tensor(rgb, depth_raw, self.cfg.input).to(self.device)
        out = self.model([x])[0]
        boxes = out["boxes"].cpu().numpy()
        cls = out["labels"].cpu().numpy() - 1
        return R.from_axis_boxes(boxes, cls, self.cfg.angle_bins), out["scores"].cpu().numpy(), cls

    def predict(self, rgb: np.ndarray, depth: np.ndarray | None = None, camera: Camera | None = None,
                score_threshold: float = 0.3, top_k: int = 10, nms_iou: float = 0.3) -> list[dict]:
        """Grasps on a full frame (H, W, 3 uint8 RGB). ``depth`` in metres, registered to rgb.

        Each grasp: x, y (px), theta (deg, closing axis from +x toward +y), w, h (px), score, angle_class;
        with depth and camera also center_m, axis (unit, camera frame) and opening_m.
        """
        H, W = rgb.shape[:2]
        tf = centre_transform(W, H, self.cfg.size, self.cfg.crop_px)
        small = warp_image(rgb, tf, self.cfg.size)
        d_small = None
        if self.cfg.input == "rgd":
            if depth is None:
                raise ValueError("this detector takes RGD input: pass depth")
            d_small = warp_image(np.round(depth * 1000).astype(np.uint16), tf, self.cfg.size, nearest=True)
        rects, scores, cls = self.predict_resized(small, d_small)
        sel = scores >= score_threshold
        rects, scores, cls = rects[sel], scores[sel], cls[sel]
        keep = R.rotated_nms(rects, scores, nms_iou)[:top_k]
        full = unwarp_rects(rects[keep], tf)
        out = []
        for g, s, c in zip(full, scores[keep], cls[keep]):
            d = dict(x=float(g[0]), y=float(g[1]), theta=float(g[2]), w=float(g[3]), h=float(g[4]), score=float(s),
                     angle_class=int(c))
            if depth is not None and camera is not None:
                d.update(grasp_3d(g, depth, camera) or {})
            out.append(d)
        return out
