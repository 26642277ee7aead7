"""Figures and overlays (matplotlib for figures, OpenCV for drawing on images)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from autograsp import rect as R


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams["svg.hashsalt"] = "autograsp"
    return plt


def depth_to_rgb(depth_m: np.ndarray) -> np.ndarray:
    """Colour-map a depth image (metres; 0 = no reading, drawn black)."""
    valid = depth_m > 0
    if not valid.any():
        return np.zeros((*depth_m.shape, 3), np.uint8)
    lo, hi = np.percentile(depth_m[valid], [1, 99])
    g = np.clip((depth_m - lo) / max(hi - lo, 1e-6), 0, 1)
    img = cv2.applyColorMap((255 * (1 - g)).astype(np.uint8), cv2.COLORMAP_VIRIDIS)[..., ::-1].copy()
    img[~valid] = 0
    return img


def draw_rects(rgb: np.ndarray, rects, color=(255, 60, 60), thickness: int = 1) -> np.ndarray:
    """Draw grasp rectangles: jaw sides (along w) in ``color``, closing sides thin and grey."""
    out = rgb.copy()
    for q in R.to_corners(rects):
        p = np.round(q).astype(np.int32)
        cv2.line(out, tuple(p[0]), tuple(p[1]), (200, 200, 200), 1, cv2.LINE_AA)
        cv2.line(out, tuple(p[2]), tuple(p[3]), (200, 200, 200), 1, cv2.LINE_AA)
        cv2.line(out, tuple(p[1]), tuple(p[2]), color, thickness + 1, cv2.LINE_AA)
        cv2.line(out, tuple(p[3]), tuple(p[0]), color, thickness + 1, cv2.LINE_AA)
    return out


def overlay_mask(rgb: np.ndarray, mask: np.ndarray, color=(0, 255, 255), alpha: float = 0.4) -> np.ndarray:
    out = rgb.copy()
    m = mask.astype(bool)
    out[m] = (out[m] * (1 - alpha) + np.array(color) * alpha).astype(np.uint8)
    return out


def sim_preview(raw_dir, out_png, per_split: int = 3) -> None:
    """Contact sheet: RGB and depth of a few frames of the first sequence of each split."""
    from autograsp.io.camera import read_camera
    from autograsp.io.images import read_depth, read_rgb

    plt = _plt()
    raw = Path(raw_dir)
    panels = []
    for split in ("train", "test"):
        seqs = sorted(p for p in (raw / split).glob("*") if p.is_dir())
        if not seqs:
            continue
        seq = seqs[0]
        cam = read_camera(seq / "camera.json")
        frames = sorted((seq / "rgb").glob("*.png"))
        for f in [frames[i] for i in np.linspace(0, len(frames) - 2, per_split).astype(int)]:
            panels.append((f"{split}/{seq.name}/{f.stem}", read_rgb(f),
                           depth_to_rgb(read_depth(seq / "depth" / f.name, cam.depth_scale_m))))
    fig, ax = plt.subplots(2, len(panels), figsize=(3.2 * len(panels), 5.2), squeeze=False)
    for i, (title, rgb, dep) in enumerate(panels):
        ax[0, i].imshow(rgb)
        ax[0, i].set_title(title, fontsize=8)
        ax[1, i].imshow(dep)
        for a in ax[:, i]:
            a.axis("off")
    fig.tight_layout()
    Path(out_png).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=80, metadata={"Software": None})
    plt.close(fig)
