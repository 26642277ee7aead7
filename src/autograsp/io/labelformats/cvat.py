"""CVAT for images 1.1 XML (``annotations.xml``), export and import, one rotated ``<box>`` per grasp.

The file, as CVAT exports it and loads it back ("CVAT 1.1" in Upload / Export annotations)::

    <annotations>
      <version>1.1</version>
      <meta><task>... <labels><label><name>grasp</name>...</label></labels></task></meta>
      <image id="0" name="data/raw/train/s1/rgb/0000.png" width="640" height="480">
        <box label="grasp" source="auto" occluded="0" xtl=".." ytl=".." xbr=".." ybr=".." rotation=".."
             z_order="0"/>
      </image>
    </annotations>

CVAT's convention (its XML format page, and its own box-to-polygon transform in
``cvat/apps/dataset_manager``, which maps a corner ``p`` of the unrotated box to ``c + R(rotation) (p - c)``
with ``R`` the usual rotation matrix applied to x-right / y-down pixels): ``xtl, ytl, xbr, ybr`` are the
box *before* rotation, in pixels with the origin at the image's top-left outer corner; ``rotation`` is in
degrees, clockwise on screen, about the box centre ``c = ((xtl + xbr) / 2, (ytl + ybr) / 2)``, [0, 360).

=======================  ============================================  ===============================
CVAT                     ours                                          meaning
=======================  ============================================  ===============================
(xtl + xbr) / 2          x + 0.5                                       centre, px (origin shift)
(ytl + ybr) / 2          y + 0.5
xbr - xtl                h                                             the opening, along ``rotation``
ybr - ytl                w                                             the jaw extent
rotation                 theta mod 360 (import: wrapped to [-90, 90))  closing axis, deg clockwise
=======================  ============================================  ===============================

So in CVAT the box's *width* (its side along the rotation, horizontal before rotating) is the gripper's
opening: widen it to open the gripper, rotate it to turn the closing axis. Example: our
``x=320, y=240, theta=30, w=50, h=100`` is ``xtl=270.5 ytl=215.5 xbr=370.5 ybr=265.5 rotation=30``.

Image names are the frames' ``rgb_path`` (relative to the repository root); import reads each image's
recording and frame from the last parts of its name (``<split>/<seq>/rgb/NNNN.png``). Import is strict:
XML that does not parse, a root that is not ``<annotations>``, a ``<track>`` (CVAT for video), a shape
other than ``<box>``, a label other than ``grasp``, a missing or non-finite coordinate or an empty box
raise BadInput naming the file and the image. Every box of an image comes back, the untouched
pre-annotations too: CVAT records no per-image review, so export only frames you will review.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from autograsp.io.images import BadInput
from autograsp.io.labelformats._base import (
    DatasetFormat,
    FrameLabels,
    ImageLabels,
    fmt_num,
    from_tool_boxes,
    number,
    to_tool_boxes,
)

LABEL = "grasp"
_SHAPES = ("polygon", "polyline", "points", "cuboid", "ellipse", "mask", "skeleton", "tag")


def _meta(n_images: int) -> ET.Element:
    meta = ET.Element("meta")
    task = ET.SubElement(meta, "task")
    ET.SubElement(task, "name").text = "autograsp auto labels"
    ET.SubElement(task, "size").text = str(n_images)
    ET.SubElement(task, "mode").text = "annotation"
    label = ET.SubElement(ET.SubElement(task, "labels"), "label")
    ET.SubElement(label, "name").text = LABEL
    ET.SubElement(label, "type").text = "rectangle"
    ET.SubElement(label, "attributes")
    return meta


def cvat_xml(frames: list[FrameLabels]) -> str:
    """Frames -> CVAT for images 1.1 XML text (image ids from 0 in the given order; see module doc)."""
    root = ET.Element("annotations")
    ET.SubElement(root, "version").text = "1.1"
    root.append(_meta(len(frames)))
    for i, fr in enumerate(frames):
        im = ET.SubElement(
            root, "image", id=str(i), name=fr.rgb_path, width=str(int(fr.width)), height=str(int(fr.height))
        )
        for cx, cy, bw, bh, rot in to_tool_boxes(fr.rects):
            ET.SubElement(
                im,
                "box",
                label=LABEL,
                source="auto",
                occluded="0",
                xtl=fmt_num(cx - bw / 2),
                ytl=fmt_num(cy - bh / 2),
                xbr=fmt_num(cx + bw / 2),
                ybr=fmt_num(cy + bh / 2),
                rotation=fmt_num(rot),
                z_order="0",
            )
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="utf-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _box(el: ET.Element, where: str) -> list[float]:
    if el.get("label") != LABEL:
        raise BadInput(f"{where}: a box labelled {el.get('label')!r}; only {LABEL!r} boxes are grasps")
    v = {}
    for k in ("xtl", "ytl", "xbr", "ybr", "rotation"):
        tok = el.get(k, "0" if k == "rotation" else None)
        if tok is None:
            raise BadInput(f"{where}: a <box> without {k}")
        v[k] = number(tok, f"{where}: box {k}")
    if v["xbr"] <= v["xtl"] or v["ybr"] <= v["ytl"]:
        raise BadInput(f"{where}: an empty box (xtl={v['xtl']:g} xbr={v['xbr']:g} ytl={v['ytl']:g} ybr={v['ybr']:g})")
    return [
        (v["xtl"] + v["xbr"]) / 2,
        (v["ytl"] + v["ybr"]) / 2,
        v["xbr"] - v["xtl"],
        v["ybr"] - v["ytl"],
        v["rotation"],
    ]


def _image(el: ET.Element, path: Path) -> ImageLabels:
    name = el.get("name")
    if not name:
        raise BadInput(f"{path}: an <image> (id {el.get('id')!r}) without a name")
    where = f"{path}: image {name!r}"
    size = []
    for k in ("width", "height"):
        tok = el.get(k)
        if tok is None or not tok.strip().isdigit() or int(tok) <= 0:
            raise BadInput(f"{where}: {k} must be a positive whole number of px, got {tok!r}")
        size.append(int(tok))
    boxes = []
    for child in el:
        if child.tag in _SHAPES:
            raise BadInput(f"{where}: a <{child.tag}>; only <box> shapes (rotated rectangles) are grasps")
        if child.tag == "box":
            boxes.append(_box(child, where))
    rects = from_tool_boxes(boxes) if boxes else np.zeros((0, 5))
    return ImageLabels(name, rects, size[0], size[1], where)


def read_cvat(path) -> list[ImageLabels]:
    """Read a CVAT for images 1.1 XML file into the labels of each image (ours; see the module doc)."""
    path = Path(path)
    if not path.is_file():
        raise BadInput(f"{path}: missing CVAT annotations file")
    try:
        root = ET.parse(path).getroot()  # expat: no external entities, bounded entity expansion
    except ET.ParseError as e:
        raise BadInput(f"{path}: not well-formed XML ({e})") from e
    if root.tag != "annotations":
        raise BadInput(f"{path}: root element <{root.tag}>, expected CVAT's <annotations>")
    version = (root.findtext("version") or "").strip()
    if version and not version.startswith("1."):
        raise BadInput(f"{path}: CVAT XML version {version!r}, expected 1.1")
    if root.find("track") is not None:
        raise BadInput(f"{path}: <track> elements are CVAT for video; export as 'CVAT for images 1.1'")
    return [_image(el, path) for el in root.findall("image")]


class Cvat(DatasetFormat):
    name = "cvat"
    summary = "CVAT for images 1.1 XML, rotated boxes"
    filename = "annotations.xml"

    def dumps(self, frames: list[FrameLabels]) -> str:
        return cvat_xml(frames)

    def read(self, path) -> list[ImageLabels]:
        return read_cvat(path)


FORMAT = Cvat()
