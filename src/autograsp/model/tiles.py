"""Views of a frame at the detector's trained metric scale: tiles that cover the whole frame.

Scale. The network was trained on ``size`` x ``size`` views cut as ``crop_px`` source pixels; at the
training scenes' depth one view pixel spans ``input_m_per_px`` metres (``DetectorConfig.input_m_per_px``,
recorded by the train stage, :func:`training_input_m_per_px`). A frame with depth and a camera has its own
scale: at its scene depth z (the median valid reading, :func:`scene_depth_m`) one source pixel spans
z / fx metres, so a view of ``side = size * input_m_per_px * fx / z`` source pixels shows the scene at the
trained scale (:func:`view_side_px`). Without depth, a camera or a recorded training scale, the side is the
stated pixel scale ``crop_px``.

Tiles. Square views of that side, no rotation, laid on a grid whose first and last tiles touch the frame's
edges and whose neighbours overlap by at least ``overlap`` of a side (:func:`tile_centres`); a side
larger than the frame gives one view centred on it (the outside is black, no depth, as in training).
A detection belongs to the tile that owns its centre (:func:`frame_cells`), the rest are dropped,
then rotated NMS merges what neighbours still share. Each view is an :class:`autograsp.augment.Transform`
(source px -> view px, ``scale = size / side``), so :func:`autograsp.augment.unwarp_rects` puts its
detections back in the full frame.

Pixels: x right, y down, the origin at the centre of the top-left pixel (as :mod:`autograsp.augment`).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from autograsp.core.views import Transform, make_transform, warp_image
from autograsp.io.images import decode_png, read_depth_raw

MIN_VALID_SHARE = 0.01  # a depth with fewer valid readings gives no scene depth


def scene_depth_m(depth_m: np.ndarray | None) -> float | None:
    """The scene's depth: median of the valid readings (finite, > 0) in metres; None without depth or with
    fewer than :data:`MIN_VALID_SHARE` valid.

    >>> scene_depth_m(np.array([[0.0, 0.9], [1.0, 1.1]]))
    1.0
    """
    if depth_m is None:
        return None
    d = np.asarray(depth_m, dtype=np.float64)
    v = d[np.isfinite(d) & (d > 0)]
    if v.size == 0 or v.size < MIN_VALID_SHARE * d.size:
        return None
    return float(np.median(v))


def view_side_px(size: int, input_m_per_px: float, z_m: float, fx: float) -> float:
    """Side (source px) of a view that shows a scene at depth ``z_m`` with the trained metres per view pixel.

    >>> round(view_side_px(227, 0.002, 1.0, 600.0), 6)  # 227 px * 2 mm = 0.454 m; 600 px per m at 1 m
    272.4
    """
    return size * input_m_per_px * fx / z_m


def input_m_per_px(tf: Transform, z_m: float, fx: float) -> float:
    """Metres per view pixel of the view ``tf`` of a frame whose scene is at ``z_m`` (camera ``fx``, px)."""
    return z_m / (fx * tf.scale)


def tile_centres(length: int, side: float, overlap: float = 0.25) -> np.ndarray:
    """Centres (px) of the tiles along one image axis of ``length`` px.

    One tile at the axis centre when ``side >= length``; else n = ceil((length - side) / (side (1 -
    overlap))) + 1 tiles evenly spaced, the first covering from the first pixel's outer edge (-0.5), the last
    up to the last one's (length - 0.5).

    >>> tile_centres(640, 480).tolist(), tile_centres(480, 480).tolist()
    ([239.5, 399.5], [239.5])
    """
    if side >= length:
        return np.array([(length - 1) / 2])
    n = math.ceil((length - side) / (side * (1 - overlap))) + 1
    return np.linspace((side - 1) / 2, length - 1 - (side - 1) / 2, n)


def frame_views(
    width: int,
    height: int,
    size: int,
    side: float,
    overlap: float = 0.25,
    region: tuple[int, int, int, int] | None = None,
) -> list[Transform]:
    """Transforms of the tiles of side ``side`` (source px) covering a ``width`` x ``height`` frame, row by
    row from the top-left; each maps source px to its ``size`` x ``size`` view. ``region``: ``(x0, y0, x1,
    y1)`` px (ends exclusive), the part of the frame the tiles cover instead of the whole (the workspace,
    :mod:`autograsp.scene.workspace`).

    >>> tf, = frame_views(640, 480, 100, 200.0, region=(100, 0, 300, 200))  # one view, on the region's centre
    >>> ((49.5 - tf.M[:, 2]) / tf.scale).tolist()
    [199.5, 99.5]
    """
    x0, y0, x1, y1 = (0, 0, width, height) if region is None else region
    views = []
    for cy in y0 + tile_centres(y1 - y0, side, overlap):
        for cx in x0 + tile_centres(x1 - x0, side, overlap):
            views.append(make_transform(width, height, size, side, 0.0, (cx - (width - 1) / 2, cy - (height - 1) / 2)))
    return views


def _cells_1d(length: int, side: float, overlap: float) -> list[tuple[float, float]]:
    c = tile_centres(length, side, overlap)
    edges = np.concatenate([[-0.5], (c[1:] + c[:-1]) / 2, [length - 0.5]])
    return list(zip(edges[:-1], edges[1:]))


def frame_cells(
    width: int, height: int, side: float, overlap: float = 0.25, region: tuple[int, int, int, int] | None = None
) -> np.ndarray:
    """(n, 4) ``x0, x1, y0, y1`` (px) of the part of the frame each tile of :func:`frame_views` owns (same
    order, the same ``region``): the points nearer its centre than any other tile's, bounded by the frame's
    (the region's) outer edges. A detection counts for the tile owning its centre, so a log cut by one tile's
    edge is taken from the tile that sees it whole (when it is shorter than the overlap band) and none lies
    outside the frame."""
    x0, y0, x1, y1 = (0, 0, width, height) if region is None else region
    return np.array(
        [
            (x0 + a, x0 + b, y0 + c, y0 + d)
            for c, d in _cells_1d(y1 - y0, side, overlap)
            for a, b in _cells_1d(x1 - x0, side, overlap)
        ]
    )


def in_cell(xy: np.ndarray, cell) -> np.ndarray:
    """(N,) bool: points ``xy`` (N, 2) px inside ``cell`` (x0, x1, y0, y1), lower edges included."""
    x0, x1, y0, y1 = cell
    return (xy[:, 0] >= x0) & (xy[:, 0] < x1) & (xy[:, 1] >= y0) & (xy[:, 1] < y1)


def training_input_m_per_px(table, frame_of, sample: int = 200, depth_of=None) -> float | None:
    """Metres per view pixel of the training views at their scenes' depth, for ``DetectorConfig``.

    Parameters
    ----------
    table : pandas.DataFrame
        Augmentation shard rows with ``depth_png`` (uint16 PNG of the source's raw depth units, 0 = no
        reading), ``scale`` (view px per source px) and ``frame_key``.
    frame_of : callable
        ``frame_key`` -> (fx px, depth_scale_m, depth_offset_m) of the source frame (metres = offset +
        value x scale for a non-zero value).
    sample : int
        Rows looked at, evenly spaced over the table (deterministic).
    depth_of : callable, optional
        A row -> the view's raw depth units, where ``depth_png`` holds something else (``model.input: rgh``:
        the height above the support); default: ``depth_png`` decoded.

    Returns
    -------
    float or None
        The median over the sampled views of (median valid depth, m) / (fx * scale); None when no view has
        depth (RGB-only shards).
    """
    if len(table) == 0:
        return None
    rows = np.unique(np.linspace(0, len(table) - 1, min(sample, len(table))).round().astype(int))
    vals = []
    for i in rows:
        r = table.iloc[int(i)]
        if r["depth_png"] is None or len(r["depth_png"]) == 0:
            continue
        fx, unit, offset = frame_of(r["frame_key"])
        raw = (decode_png(r["depth_png"]) if depth_of is None else depth_of(r)).astype(np.float64)
        z = scene_depth_m(np.where(raw > 0, offset + raw * unit, 0.0))
        if z is not None:
            vals.append(z / (float(fx) * float(r["scale"])))
    return float(np.median(vals)) if vals else None


def training_input_m_per_px_of_shards(
    folder, frames, files: int = 8, rows_per_file: int = 25, root=None
) -> float | None:
    """:func:`training_input_m_per_px` of the augmentation shards in ``folder`` (``shard-*.parquet``):
    ``rows_per_file`` rows of up to ``files`` shards evenly spaced (only the columns it needs are read);
    ``frames`` (the frames table: split, sequence, frame, fx, depth_scale_m, depth_offset_m) describes each
    view's source frame. None without shards.

    With ``root`` (the folder the frames table's ``depth_path`` is relative to), each view's depth is the
    source frame's depth PNG warped with the row's ``transform``, not the shard's depth column: for shards
    whose depth column holds the height above the support (``model.input: rgh``)."""
    import pyarrow.parquet as pq

    from autograsp.core.keys import keys_of

    paths = sorted(Path(folder).glob("shard-*.parquet"))
    if not paths:
        return None
    pick = np.unique(np.linspace(0, len(paths) - 1, min(files, len(paths))).round().astype(int))
    parts = []
    cols = ["depth_png", "scale", "frame_key"] + ([] if root is None else ["transform", "angle_deg"])
    for i in pick:
        t = pq.read_table(paths[int(i)], columns=cols).to_pandas()
        parts.append(t.iloc[np.unique(np.linspace(0, len(t) - 1, min(rows_per_file, len(t))).round().astype(int))])
    keys = keys_of(frames)
    info = dict(
        zip(
            keys,
            zip(
                frames["fx"].astype(float),
                frames["depth_scale_m"].astype(float),
                frames["depth_offset_m"].astype(float),
            ),
        )
    )
    depth_of = None
    if root is not None:
        where = dict(zip(keys, frames["depth_path"]))

        def depth_of(r):
            size = decode_png(r["depth_png"]).shape[0]
            tf = Transform(np.asarray(r["transform"], float).reshape(2, 3), float(r["angle_deg"]), float(r["scale"]))
            return warp_image(read_depth_raw(Path(root) / where[r["frame_key"]]), tf, size, nearest=True)

    return training_input_m_per_px(
        pd.concat(parts, ignore_index=True), info.__getitem__, sample=files * rows_per_file, depth_of=depth_of
    )
