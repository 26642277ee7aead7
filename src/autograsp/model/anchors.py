"""Anchors fitted to the label boxes (``model.anchors: fitted``).

Faster R-CNN regresses each grasp rectangle as the axis-aligned box of the angle-class convention
(x extent h, y extent w, px at the ``augment.size`` input: :mod:`autograsp.model.data`), starting from the
anchor that overlaps it most. Chu et al.'s anchors (8/16/24/28 px, ratios 0.5/1/2) were chosen for Cornell's
images; on a dataset whose boxes are 15-22 px with w / h 0.4-0.6, about 2 of those 12 anchors fit them.
Fitted anchors are quantiles of the training boxes' size sqrt(w h) and of their ratio w / h (torchvision's
aspect ratio, height over width): they follow a new camera, gripper or object set without a hand edit.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

#: quantiles (percent) of the training boxes giving the fitted sizes and ratios
QUANTILES = (10, 50, 90)


def fit_anchors(rects: np.ndarray, quantiles=QUANTILES) -> tuple[list[float], list[float]]:
    """Anchor sizes and aspect ratios from label rectangles.

    Parameters
    ----------
    rects : (N, 5) float ndarray
        ``x, y, theta, w, h`` at the network's input (px, degrees; :mod:`autograsp.core.rect`).
    quantiles : sequence of float
        Percentiles of sqrt(w h) (the sizes, px) and of w / h (the ratios).

    Returns
    -------
    sizes, ratios : list of float
        Ascending, rounded to 0.5 px and 0.01; a quantile equal to a lower one (after rounding) is left out.

    Raises
    ------
    ValueError
        No rectangle with a positive w and h.

    >>> r = np.array([[0, 0, 0, w, h] for w, h in [(10, 20), (12, 24), (9, 22), (11, 30), (10, 25)]], float)
    >>> fit_anchors(r)
    ([14.0, 16.0, 17.5], [0.38, 0.41, 0.5])
    """
    r = np.asarray(rects, float).reshape(-1, 5)
    r = r[(r[:, 3] > 0) & (r[:, 4] > 0) & np.isfinite(r[:, 3:5]).all(axis=1)]
    if not len(r):
        raise ValueError("model.anchors fitted: no label rectangle with a positive w and h to fit anchors to")
    size = np.round(np.percentile(np.sqrt(r[:, 3] * r[:, 4]), quantiles) * 2) / 2
    ratio = np.round(np.percentile(r[:, 3] / r[:, 4], quantiles), 2)
    return sorted({float(v) for v in size}), sorted({float(v) for v in ratio})


def shard_rects(folder, labels: str) -> np.ndarray:
    """Every ``labels`` rectangle (``auto`` | ``manual``) of the augmentation shards in ``folder``
    (``shard-*.parquet``), (N, 5) at the input scale; only that column is read."""
    import pyarrow.parquet as pq

    col = f"{labels}_rects"
    parts = []
    for p in sorted(Path(folder).glob("shard-*.parquet")):
        for rs in pq.read_table(p, columns=[col]).column(col).to_pylist():
            if rs:
                parts.append(np.asarray(rs, float).reshape(-1, 5))
    return np.concatenate(parts) if parts else np.zeros((0, 5))


def with_fitted_anchors(cfg, folder, labels: str, log=print):
    """``cfg`` (:class:`autograsp.model.detector.DetectorConfig`) with its anchors fitted to the ``labels``
    rectangles of the shards in ``folder`` when ``cfg.anchors`` is ``fitted`` and the family is Faster R-CNN;
    else ``cfg`` itself. The checkpoint keeps the fitted values, so evaluation and fine-tuning use them."""
    if cfg.family != "frcnn" or cfg.anchors != "fitted":
        return cfg
    sizes, ratios = fit_anchors(shard_rects(folder, labels))
    log(
        f"model.anchors fitted to the {labels} boxes of {folder}: sizes {sizes} px, aspect ratios {ratios} "
        f"(percentiles {'/'.join(map(str, QUANTILES))}; fixed: {list(cfg.anchor_sizes)}, {list(cfg.aspect_ratios)})"
    )
    return dataclasses.replace(cfg, anchor_sizes=sizes, aspect_ratios=ratios)
