"""Which topics of a bag carry the colour, depth and camera-info streams.

Pure functions of the bag's ``{topic: message type}`` and a ``first(topic) -> (msgtype, msg)`` callable
that returns a topic's first deserialised message (``(None, None)`` on an empty topic), so they run on
any bag reader or on plain test doubles.

Rules (module docstring of :mod:`autograsp.io.bag`): colour and depth are found by message type and
encoding (:func:`~autograsp.io.bag.decode.stream_kind`); RealSense streams
(``/device_<d>/sensor_<s>/<Depth|Color>_<i>/image/data``) only when no plain ROS stream of that kind is
there; among several candidates a name containing ``color`` (colour) or ``aligned_depth_to_color``
(depth) wins; the camera info is the RealSense colour stream's own, else the one in the colour topic's
namespace. Anything still ambiguous is a :class:`BadInput` listing the candidates and the flag to pass.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from pathlib import Path

from autograsp.io.bag.decode import CAMERA_INFO, COMPRESSED, IMAGE, stream_kind
from autograsp.io.errors import BadInput

RS_IMAGE_RE = re.compile(r"^/device_(\d+)/sensor_(\d+)/(Depth|Color)_(\d+)/image/data$")

COLOR_PREFER = ("color",)
DEPTH_PREFER = ("aligned_depth_to_color",)

First = Callable[[str], tuple]


def choose_topic(path, what: str, cands: list[str], prefer: tuple[str, ...], flag: str) -> str:
    """The one topic among ``cands``, narrowed by the first ``prefer`` substring that any of them contains.

    >>> choose_topic("b.bag", "colour image", ["/a/color/raw", "/a/ir/raw"], ("color",), "--rgb-topic")
    '/a/color/raw'
    """
    if len(cands) == 1:
        return cands[0]
    if not cands:
        raise BadInput(f"{path}: no {what} topic found; pass {flag} TOPIC")
    for p in prefer:
        hits = [c for c in cands if p in c]
        if len(hits) == 1:
            return hits[0]
        if hits:
            cands = hits
            break
    raise BadInput(f"{path}: several {what} topics ({', '.join(sorted(cands))}); pass {flag} TOPIC to choose one")


def rs_prefix(topic: str) -> str:
    """``/device_0/sensor_1/Color_0/image/data`` -> ``/device_0/sensor_1/Color_0``."""
    return topic[: -len("/image/data")]


def check_given(path: Path, topics: Mapping[str, str], **given: str | None) -> None:
    """Refuse a topic passed by flag (``rgb_topic="/x"`` for ``--rgb-topic``) that the bag does not have."""
    for name, t in given.items():
        if t is not None and t not in topics:
            flag = "--" + name.replace("_", "-")
            raise BadInput(f"{path}: {flag} {t} is not in the bag (topics: {', '.join(sorted(topics))})")


def image_topics(
    path: Path, topics: Mapping[str, str], first: First, rgb_topic: str | None = None, depth_topic: str | None = None
) -> tuple[str, str]:
    """The ``(colour, depth)`` image topics: the ones given, else found by type and encoding."""
    rs = {t: m for t in topics if (m := RS_IMAGE_RE.match(t))}
    kinds: dict[str, str | None] = {}
    if rgb_topic is None or depth_topic is None:
        for t, mt in sorted(topics.items()):
            if mt in (IMAGE, COMPRESSED) and t not in rs:
                mtype, msg = first(t)
                if msg is not None:
                    kinds[t] = stream_kind(msg, mtype)
    if rgb_topic is None:
        cands = [t for t, k in kinds.items() if k == "color"] or [t for t, m in rs.items() if m.group(3) == "Color"]
        rgb_topic = choose_topic(path, "colour image", cands, COLOR_PREFER, "--rgb-topic")
    if depth_topic is None:
        cands = [t for t, k in kinds.items() if k == "depth"] or [t for t, m in rs.items() if m.group(3) == "Depth"]
        depth_topic = choose_topic(path, "depth image", cands, DEPTH_PREFER, "--depth-topic")
    for flag, t in (("--rgb-topic", rgb_topic), ("--depth-topic", depth_topic)):
        if topics[t] not in (IMAGE, COMPRESSED):
            raise BadInput(f"{path}: {flag} {t} carries {topics[t]}, not an image")
    return rgb_topic, depth_topic


def info_topic_for(path: Path, topics: Mapping[str, str], rgb_topic: str, info_topic: str | None = None) -> str:
    """The colour stream's ``CameraInfo`` topic: the one given, else found (module docstring).

    >>> info_topic_for("b.bag", {"/l/camera_info": "sensor_msgs/msg/CameraInfo",
    ...                          "/r/camera_info": "sensor_msgs/msg/CameraInfo"}, "/r/image")
    '/r/camera_info'
    """
    if info_topic is None:
        infos = sorted(t for t, mt in topics.items() if mt == CAMERA_INFO)
        if RS_IMAGE_RE.match(rgb_topic):
            infos = [t for t in infos if t == rs_prefix(rgb_topic) + "/info/camera_info"] or infos
        elif len(infos) > 1:
            ns = rgb_topic.rsplit("/", 1)[0] + "/"
            infos = [t for t in infos if t.startswith(ns)] or infos
        info_topic = choose_topic(path, "camera info", infos, (), "--info-topic")
    if topics[info_topic] != CAMERA_INFO:
        raise BadInput(f"{path}: --info-topic {info_topic} carries {topics[info_topic]}, not CameraInfo")
    return info_topic
