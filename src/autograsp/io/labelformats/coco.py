"""COCO detection JSON (``<out>/annotations.json``), export only.

``images``: ``id`` (from 1), ``file_name`` (the frame's ``rgb_path`` as stored in the grasps table, i.e.
relative to the repository root), ``width``, ``height`` (px, read from that PNG).
``annotations``: ``id`` (from 1), ``image_id``, ``category_id`` 1, ``bbox`` ``[x, y, w, h]``: the
axis-aligned box enclosing the rotated rectangle (left, top, width, height in px, not clipped to the
image), ``area`` = our ``w * h`` (the rotated rectangle's area, px^2), ``segmentation`` = the 4 Cornell
corners as one polygon ``[[x0, y0, ..., x3, y3]]``, ``iscrowd`` 0 and ``rbox = [cx, cy, rw, rh, angle]``
where ``cx, cy`` = our ``x, y``; ``rw`` = our ``h`` (the opening, the side along ``angle``); ``rh`` = our
``w`` (the jaws); ``angle`` = our ``theta`` in degrees from +x toward +y (clockwise on screen), in
[-90, 90). That is OpenCV's ``RotatedRect`` convention ``((cx, cy), (width, height), angle)`` (width runs
along the angle). ``categories``: ``[{"id": 1, "name": "grasp"}]``. Coordinates are ours, with no
half-pixel shift: tools that put the origin at the top-left pixel's outer corner should add 0.5 to x and
y (the CVAT and Label Studio formats do).
"""

from __future__ import annotations

import json

import numpy as np

from autograsp.core import rect as R
from autograsp.io.labelformats._base import DatasetFormat, FrameLabels, finite_rects


def coco_dataset(images: list[dict], rects: list[np.ndarray]) -> dict:
    """Build a COCO detection dataset (see the module docstring for every field).

    Parameters
    ----------
    images : list of dict
        ``file_name`` (str), ``width``, ``height`` (int px), one per image, in output order.
    rects : list of numpy.ndarray, each shape (N_i, 5)
        The rectangles of each image (ours: x, y, theta, w, h).

    Returns
    -------
    dict
        ``{"images", "annotations", "categories"}``; ids count from 1 in the given order.
    """
    if len(images) != len(rects):
        raise ValueError(f"{len(images)} images but {len(rects)} rectangle sets")
    imgs, anns = [], []
    for i, (im, rs) in enumerate(zip(images, rects), 1):
        imgs.append(
            {"id": i, "file_name": str(im["file_name"]), "width": int(im["width"]), "height": int(im["height"])}
        )
        r = finite_rects(rs, str(im["file_name"]))
        for rect, quad in zip(r, R.to_corners(r)):
            x0, y0 = quad.min(axis=0)
            x1, y1 = quad.max(axis=0)
            anns.append(
                {
                    "id": len(anns) + 1,
                    "image_id": i,
                    "category_id": 1,
                    "bbox": [float(x0), float(y0), float(x1 - x0), float(y1 - y0)],
                    "area": float(rect[3] * rect[4]),
                    "segmentation": [[float(v) for v in quad.reshape(-1)]],
                    "iscrowd": 0,
                    "rbox": [
                        float(rect[0]),
                        float(rect[1]),
                        float(rect[4]),
                        float(rect[3]),
                        float(R.wrap_angle(rect[2])),
                    ],
                }
            )
    return {"images": imgs, "annotations": anns, "categories": [{"id": 1, "name": "grasp"}]}


class Coco(DatasetFormat):
    name = "coco"
    summary = "COCO detection JSON with rotated boxes (export only)"
    filename = "annotations.json"

    def dumps(self, frames: list[FrameLabels]) -> str:
        images = [{"file_name": f.rgb_path, "width": f.width, "height": f.height} for f in frames]
        return json.dumps(coco_dataset(images, [f.rects for f in frames]), indent=1) + "\n"


FORMAT = Coco()
