"""Label Studio tasks JSON (``tasks.json``), export and import, one rotated rectangle result per grasp.

Export writes a list of tasks, our rectangles as *predictions* (Label Studio's pre-annotations)::

    [{"data": {"image": "/data/local-files/?d=data/raw/train/s1/rgb/0000.png",
               "split": "train", "sequence": "s1", "frame": 0},
      "predictions": [{"model_version": "autograsp auto labels", "result": [
          {"id": "g0", "type": "rectanglelabels", "from_name": "label", "to_name": "image",
           "original_width": 640, "original_height": 480, "image_rotation": 0,
           "value": {"x": .., "y": .., "width": .., "height": .., "rotation": ..,
                     "rectanglelabels": ["grasp"]}}]}]}]

for a project with this labelling config (``from_name`` / ``to_name`` must match it)::

    <View>
      <Image name="image" value="$image"/>
      <RectangleLabels name="label" toName="image" canRotate="true"><Label value="grasp"/></RectangleLabels>
    </View>

and the images served from the repository root (Label Studio's local files:
``LABEL_STUDIO_LOCAL_FILES_SERVING_ENABLED=true``, ``LABEL_STUDIO_LOCAL_FILES_DOCUMENT_ROOT=<repo>``).

Label Studio's convention (its RectangleLabels tag and Object Detection template pages, and its own
converter to YOLO OBB corners): ``x, y`` are the box's top-left corner *before rotation*, in percent of
the image width and height; ``width`` is in percent of the image width and ``height`` of the image height
(also when rotated); ``rotation`` is in degrees, clockwise on screen, about that top-left corner. In
pixels (origin at the image's outer corner) the corners are ``p``, ``p + W u``, ``p + W u + H v``,
``p + H v`` with ``p = (x X, y Y) / 100``, ``W = width X / 100``, ``H = height Y / 100``,
``u = (cos r, sin r)``, ``v = (-sin r, cos r)`` for an image of ``X x Y`` px.

==================  ===============================================  ==============================
Label Studio        ours                                             meaning
==================  ===============================================  ==============================
x, y                100 (c - h/2 a - w/2 b + 0.5) / (X, Y)           top-left corner = our p0 + 0.5
width               100 h / X                                        the opening, along ``rotation``
height              100 w / Y                                        the jaw extent
rotation            theta mod 360 (import: wrapped to [-90, 90))     closing axis, deg clockwise
==================  ===============================================  ==============================

with ``c = (x, y)`` ours, ``a = (cos theta, sin theta)``, ``b = (-sin theta, cos theta)``. Example: our
``x=320, y=240, theta=30, w=50, h=100`` on a 640 x 480 image has its top-left corner at
``(320.5 - 50 cos 30 + 25 sin 30, 240.5 - 50 sin 30 - 25 cos 30) = (289.69873, 193.84936)`` px, so
``x = 45.265427, y = 40.385284, width = 15.625, height = 10.416667, rotation = 30``.

Import reads Label Studio's JSON export (a list of tasks): of each task the last *annotation* that was
not cancelled, i.e. what a person submitted; predictions are ignored and a task without an annotation
is skipped. The frame is named by our ``data`` fields ``split``, ``sequence``, ``frame`` when present,
else by the image path (``?d=`` of a local-files URL, or the URL's path). Strict: JSON that does not
parse, a task without ``data``, a result that is not a rectangle, a label other than ``grasp``, a
rotated image (``image_rotation``), a missing ``original_width`` / ``original_height`` or a non-finite
value raise BadInput naming the file and the task.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from urllib.parse import parse_qs, quote, unquote, urlparse

import numpy as np

from autograsp.io.images import BadInput
from autograsp.io.jsonsafe import check_size, loads
from autograsp.io.labelformats._base import (
    DatasetFormat,
    FrameLabels,
    ImageLabels,
    from_tool_boxes,
    json_number,
    read_text,
    to_tool_boxes,
)

LABEL = "grasp"
FROM_NAME, TO_NAME = "label", "image"
#: where Label Studio's local-files storage serves a file relative to its document root
IMAGE_URL_PREFIX = "/data/local-files/?d="
_RECT_TYPES = ("rectanglelabels", "rectangle")


def ls_result(rect_box, width: int, height: int, rid: str) -> dict:
    """One tool box ``cx, cy, bw, bh, rot`` (px, :func:`to_tool_boxes`) -> a rectanglelabels result."""
    cx, cy, bw, bh, rot = (float(v) for v in rect_box)
    c, s = math.cos(math.radians(rot)), math.sin(math.radians(rot))
    px, py = cx - bw / 2 * c + bh / 2 * s, cy - bw / 2 * s - bh / 2 * c
    return {
        "id": rid,
        "type": "rectanglelabels",
        "from_name": FROM_NAME,
        "to_name": TO_NAME,
        "original_width": int(width),
        "original_height": int(height),
        "image_rotation": 0,
        "value": {
            "x": 100 * px / width,
            "y": 100 * py / height,
            "width": 100 * bw / width,
            "height": 100 * bh / height,
            "rotation": rot,
            "rectanglelabels": [LABEL],
        },
    }


def ls_tasks(frames: list[FrameLabels]) -> list[dict]:
    """Frames (with ``width``, ``height``) -> Label Studio tasks with our rectangles as predictions."""
    tasks = []
    for fr in frames:
        result = [ls_result(b, fr.width, fr.height, f"g{i}") for i, b in enumerate(to_tool_boxes(fr.rects))]
        tasks.append(
            {
                "data": {
                    "image": IMAGE_URL_PREFIX + quote(fr.rgb_path),
                    "split": fr.split,
                    "sequence": fr.sequence,
                    "frame": int(fr.frame),
                },
                "predictions": [{"model_version": "autograsp auto labels", "result": result}],
            }
        )
    return tasks


def _image_name(data, where: str) -> str:
    if not isinstance(data, dict):
        raise BadInput(f"{where}: no 'data' object")
    keys = ("split", "sequence", "frame")
    if all(k in data for k in keys):
        k = data["frame"]
        if isinstance(k, bool) or not isinstance(k, int) or k < 0:
            raise BadInput(f"{where}: data.frame must be a whole number >= 0, got {json.dumps(k)}")
        for part in ("split", "sequence"):
            if not isinstance(data[part], str) or not data[part] or "/" in data[part] or "\\" in data[part]:
                raise BadInput(f"{where}: data.{part} must be a folder name, got {json.dumps(data[part])}")
        return f"{data['split']}/{data['sequence']}/rgb/{k:04d}.png"
    url = data.get(TO_NAME)
    if not isinstance(url, str) or not url:
        raise BadInput(f"{where}: data has neither split/sequence/frame nor an {TO_NAME!r} URL")
    u = urlparse(url)
    d = parse_qs(u.query).get("d")
    return d[0] if d else unquote(u.path)


def _box(r, where: str) -> tuple[list[float], tuple[int, int]]:
    if not isinstance(r, dict) or r.get("type") not in _RECT_TYPES:
        kind = r.get("type") if isinstance(r, dict) else type(r).__name__
        raise BadInput(f"{where}: a {kind!r} result; only rectangles (rectanglelabels) are grasps")
    v = r.get("value")
    if not isinstance(v, dict):
        raise BadInput(f"{where}: a result without 'value'")
    labels = v.get("rectanglelabels", [LABEL])
    if labels != [LABEL]:
        raise BadInput(f"{where}: a rectangle labelled {labels!r}; only [{LABEL!r}] rectangles are grasps")
    if r.get("image_rotation", 0) not in (0, 0.0):
        raise BadInput(f"{where}: image_rotation {r['image_rotation']!r}; rotate the image back to 0 first")
    size = []
    for k in ("original_width", "original_height"):
        n = r.get(k)
        if isinstance(n, bool) or not isinstance(n, int) or n <= 0:
            raise BadInput(f"{where}: {k} must be a positive whole number of px, got {n!r}")
        size.append(n)
    x, y, w, h = (json_number(v.get(k), f"{where}: value.{k}") for k in ("x", "y", "width", "height"))
    rot = json_number(v.get("rotation", 0), f"{where}: value.rotation")
    if w <= 0 or h <= 0:
        raise BadInput(f"{where}: width and height must be > 0, got {w:g} and {h:g}")
    X, Y = size
    px, py, bw, bh = x * X / 100, y * Y / 100, w * X / 100, h * Y / 100
    c, s = math.cos(math.radians(rot)), math.sin(math.radians(rot))
    return [px + bw / 2 * c - bh / 2 * s, py + bw / 2 * s + bh / 2 * c, bw, bh, rot], (X, Y)


def _task(task, i: int, path: Path) -> ImageLabels:
    tid = task.get("id", i) if isinstance(task, dict) else i
    where = f"{path}: task {tid}"
    if not isinstance(task, dict):
        raise BadInput(f"{where}: not a JSON object")
    name = _image_name(task.get("data"), where)
    where = f"{where} (image {name!r})"
    anns = task.get("annotations", [])
    if anns is None:
        anns = []
    if not isinstance(anns, list):
        raise BadInput(f"{where}: 'annotations' must be a list, got {json.dumps(anns)[:40]}")
    anns = [a for a in anns if isinstance(a, dict) and not a.get("was_cancelled")]
    if not anns:
        return ImageLabels(name, np.zeros((0, 5)), None, None, where)
    results = anns[-1].get("result") or []
    if not isinstance(results, list):
        raise BadInput(f"{where}: annotation result is not a list")
    boxes, sizes = zip(*(_box(r, where) for r in results)) if results else ((), ())
    if len(set(sizes)) > 1:
        raise BadInput(f"{where}: results give several image sizes {sorted(set(sizes))}")
    size = sizes[0] if sizes else (None, None)
    rects = from_tool_boxes(list(boxes)) if boxes else np.zeros((0, 5))
    return ImageLabels(name, rects, size[0], size[1], where)


def read_labelstudio(path) -> list[ImageLabels]:
    """Read a Label Studio JSON export into the labels of each task's image (see the module doc)."""
    path = Path(path)
    if path.is_file():
        check_size(path)
    tasks = loads(read_text(path), path)  # BadInput: not JSON, nested too deep, a number of too many digits
    if not isinstance(tasks, list):
        raise BadInput(f"{path}: expected Label Studio's JSON export, a list of tasks, got a {type(tasks).__name__}")
    return [_task(t, i, path) for i, t in enumerate(tasks)]


class LabelStudio(DatasetFormat):
    name = "labelstudio"
    summary = "Label Studio tasks JSON, rotated rectanglelabels"
    filename = "tasks.json"

    def dumps(self, frames: list[FrameLabels]) -> str:
        return json.dumps(ls_tasks(frames), indent=1) + "\n"

    def read(self, path) -> list[ImageLabels]:
        return read_labelstudio(path)


FORMAT = LabelStudio()
