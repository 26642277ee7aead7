"""Training samples from augmentation shards: image tensors and the targets of each detector family."""

from __future__ import annotations

import cv2
import numpy as np
import torch

from autograsp.core import rect as R
from autograsp.config.model import DEPTH_INPUTS
from autograsp.scene.height import network_channel
from autograsp.io.images import decode_png


def image_tensor(rgb: np.ndarray, depth_raw: np.ndarray | None, mode: str) -> torch.Tensor:
    """(H, W, 3) uint8 RGB (+ (H, W) uint16 depth for ``rgd``, height units for ``rgh``) -> (3, H, W) float32
    in [0, 1].

    RGD (Chu et al.): the blue channel replaced by depth, min-max normalised over valid readings (the 1st
    and 99th percentiles of the non-zero values, in the depth's own units; 0 stays 0 = no reading).
    RGH: the blue channel replaced by the height above the support on a fixed metric scale
    (:func:`autograsp.scene.height.network_channel`; 0 = no reading).
    """
    x = rgb.astype(np.float32) / np.float32(255.0)
    if mode in DEPTH_INPUTS and (depth_raw is None or depth_raw.size == 0):
        raise ValueError(f"model.input={mode} needs depth; run augment with augment.with_depth: true")
    if mode == "rgh":
        x = np.dstack([x[..., 0], x[..., 1], network_channel(depth_raw)])
    elif mode == "rgd":
        d = depth_raw.astype(np.float32)
        v = d[d > 0]
        if len(v):
            lo, hi = (float(q) for q in np.percentile(v, [1, 99]))
            d = np.where(d > 0, np.clip((d - lo) / max(hi - lo, 1.0), 0, 1), 0).astype(np.float32)
        x = np.dstack([x[..., 0], x[..., 1], d])
    return torch.from_numpy(np.ascontiguousarray(x.transpose(2, 0, 1), dtype=np.float32))


def targets(rects, bins: int, family: str = "frcnn", size: int | None = None) -> dict:
    """A training target of rectangles (x, y, theta, w, h in the image's px, degrees): ``frcnn``: ``boxes`` and
    ``labels`` (angle class + 1, :func:`autograsp.core.rect.to_axis_boxes`); ``grconv``: ``maps``, (5, size, size)
    (:func:`autograsp.model.grconv.target_maps`)."""
    r = R.as_rects(rects)
    if family == "grconv":
        from autograsp.model.grconv import target_maps

        return {"maps": torch.from_numpy(target_maps(r, size))}
    boxes, cls = R.to_axis_boxes(r, bins)
    return {
        "boxes": torch.as_tensor(boxes, dtype=torch.float32).reshape(-1, 4),
        "labels": torch.as_tensor(cls + 1, dtype=torch.int64),
    }


class ShardDataset(torch.utils.data.Dataset):
    """Rows of the augmentation shards with the chosen label set (``auto`` or ``manual``); images without a
    rectangle of that set are left out, but for the rows of split ``background`` (the cleared frames'
    views, ``augment.cleared_views``): those are kept, with no rectangle, and trained as background."""

    def __init__(self, table, labels: str, bins: int, mode: str = "rgb", family: str = "frcnn"):
        col = f"{labels}_rects"
        keep = table[col].apply(len) > 0
        if "split" in table and len(table):
            keep |= table["split"] == "background"
        self.t = table[keep].reset_index(drop=True)
        if (
            mode in DEPTH_INPUTS
            and len(self.t)
            and (self.t["depth_png"].apply(lambda b: 0 if b is None else len(b)) == 0).any()
        ):
            raise ValueError(
                f"model.input={mode} needs depth, and augmentation images without it were found: run "
                "augment with augment.with_depth: true, or train with model.input: rgb"
            )
        self.col, self.bins, self.mode, self.family = col, bins, mode, family

    def __len__(self):
        return len(self.t)

    def __getitem__(self, i):
        row = self.t.iloc[i]
        rgb = cv2.cvtColor(decode_png(row["rgb_png"]), cv2.COLOR_BGR2RGB)
        dep = decode_png(row["depth_png"]) if self.mode in DEPTH_INPUTS else None
        rects = np.array([list(r) for r in row[self.col]], dtype=np.float64)
        return image_tensor(rgb, dep, self.mode), targets(rects, self.bins, self.family, rgb.shape[0])


def collate(batch):
    return tuple(zip(*batch))
