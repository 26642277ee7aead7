"""Reading a bag through ``rosbags.highlevel.AnyReader``: the streams found, their pairs, the frames.

The I/O edge of the package: it opens the bag, hands the topic table and first messages to
:mod:`~autograsp.io.bag.topics` and :mod:`~autograsp.io.bag.realsense`, the stamps to
:mod:`~autograsp.io.bag.pairing`, and each message to :mod:`~autograsp.io.bag.decode`.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from autograsp.io.bag.decode import camera_from_info, decode_color, decode_depth, stamp_ns
from autograsp.io.bag.pairing import MAX_PAIR_DT_S, frame_times, pair_by_time
from autograsp.io.bag.realsense import realsense_plan, register_depth_to_color
from autograsp.io.bag.topics import RS_IMAGE_RE, check_given, image_topics, info_topic_for
from autograsp.io.camera import Camera
from autograsp.io.errors import BadInput


@dataclass
class BagStreams:
    """What :func:`read_bag_streams` found; ``frames()`` yields the paired frames.

    ``camera`` describes the colour stream (depth is registered to it); its ``depth_scale_m`` is
    a placeholder, frames carry depth in metres.
    """

    path: Path
    camera: Camera
    rgb_topic: str
    depth_topic: str
    info_topic: str
    pairs: list[tuple[int, int]]
    registered: bool = False
    _plan: dict = field(default_factory=dict, repr=False)

    def __len__(self) -> int:
        return len(self.pairs)

    def frames(self) -> Iterator[tuple[float, np.ndarray, np.ndarray]]:
        """Yield ``(t_seconds, rgb (H, W, 3) uint8, depth (H, W) float32 metres)`` by colour time."""
        return _iter_frames(self)


def bag_errors() -> tuple[type[BaseException], ...]:
    """The exceptions rosbags raises on a corrupt or unreadable bag."""
    from rosbags.highlevel import AnyReaderError
    from rosbags.rosbag1 import ReaderError as ReaderError1
    from rosbags.rosbag2 import ReaderError as ReaderError2
    from rosbags.serde import SerdeError

    return AnyReaderError, ReaderError1, ReaderError2, SerdeError


def open_bag(path: Path):
    """An open ``AnyReader`` on ``path``; BadInput naming the bag when it cannot be read."""
    from rosbags.highlevel import AnyReader

    try:
        reader = AnyReader([path])
        reader.open()
    except (*bag_errors(), FileNotFoundError, OSError, ValueError, KeyError) as e:
        raise BadInput(f"{path}: not a readable ROS 1 / ROS 2 bag ({e})") from e
    return reader


def first_messages(reader):
    """``first(topic) -> (msgtype, message)``, the topic's first message deserialised (memoised);
    ``(None, None)`` for a topic with no message."""
    memo: dict[str, tuple] = {}

    def first(topic: str):
        if topic not in memo:
            memo[topic] = (None, None)
            cons = [c for c in reader.connections if c.topic == topic]
            for con, _, raw in reader.messages(connections=cons):
                memo[topic] = (con.msgtype, reader.deserialize(raw, con.msgtype))
                break
        return memo[topic]

    return first


def _stamps(reader, topic: str) -> tuple[np.ndarray, np.ndarray]:
    """(header stamps, record times) of every message on ``topic``, int64 ns."""
    hdr, log = [], []
    for con, tlog, raw in reader.messages(connections=[c for c in reader.connections if c.topic == topic]):
        hdr.append(stamp_ns(reader.deserialize(raw, con.msgtype)))
        log.append(tlog)
    return np.asarray(hdr, np.int64), np.asarray(log, np.int64)


def _find(path: Path, reader, rgb_topic, depth_topic, info_topic) -> tuple[str, str, str, Camera, dict]:
    """Topics, the colour camera and the registration plan, from the topic table and first messages."""
    topics = {c.topic: c.msgtype for c in reader.connections}
    first = first_messages(reader)
    check_given(path, topics, rgb_topic=rgb_topic, depth_topic=depth_topic, info_topic=info_topic)
    rgb_topic, depth_topic = image_topics(path, topics, first, rgb_topic, depth_topic)
    realsense = RS_IMAGE_RE.match(depth_topic) is not None
    info_topic = info_topic_for(path, topics, rgb_topic, info_topic)
    _, info = first(info_topic)
    (cmt, cmsg), (dmt, dmsg) = first(rgb_topic), first(depth_topic)
    if cmsg is None or dmsg is None:
        raise BadInput(f"{path}: no message on {rgb_topic if cmsg is None else depth_topic}")
    rgb0 = decode_color(cmsg, cmt, f"{path}:{rgb_topic}")
    h, w = rgb0.shape[:2]
    camera = camera_from_info(info, (w, h), f"{path}: {info_topic}", rgb_topic)
    plan: dict = {"realsense": realsense}
    if realsense:
        plan.update(realsense_plan(path, topics, first, rgb_topic, depth_topic))
    else:
        d0 = decode_depth(dmsg, dmt, f"{path}:{depth_topic}")
        if d0.shape != (h, w):
            raise BadInput(
                f"{path}: depth {depth_topic} is {d0.shape[1]}x{d0.shape[0]} but colour {rgb_topic} "
                f"is {w}x{h}; record depth registered to colour (aligned_depth_to_color)"
            )
    return rgb_topic, depth_topic, info_topic, camera, plan


def read_bag_streams(
    bag_path,
    rgb_topic: str | None = None,
    depth_topic: str | None = None,
    info_topic: str | None = None,
    max_pair_dt_s: float = MAX_PAIR_DT_S,
) -> BagStreams:
    """Find the colour, depth and camera-info streams of a bag and pair colour with depth by time.

    Parameters
    ----------
    bag_path : path
        A ROS 1 ``.bag`` file (a RealSense ``.bag`` included) or a ROS 2 bag folder.
    rgb_topic, depth_topic, info_topic : str, optional
        Topics to use; found by message type and encoding when not given (:mod:`autograsp.io.bag.topics`).
    max_pair_dt_s : float
        Largest time difference between a colour frame and its depth frame, seconds.

    Returns
    -------
    BagStreams
        The colour stream's :class:`~autograsp.io.camera.Camera`, the topics used, the frame
        pairs, and ``frames()``, which yields ``(t_seconds, rgb (H, W, 3) uint8, depth (H, W)
        float32 metres registered to the colour image, 0 = no reading)`` in colour-time order.

    Raises
    ------
    BadInput
        Unreadable bag, missing or ambiguous topics, unsupported encodings, sizes that do not match,
        no pair within the tolerance; the message names the bag and the reason.
    """
    path = Path(bag_path)
    if not max_pair_dt_s > 0:
        raise BadInput(f"max_pair_dt_s must be positive, got {max_pair_dt_s}")
    reader = open_bag(path)
    try:
        rgb_topic, depth_topic, info_topic, camera, plan = _find(path, reader, rgb_topic, depth_topic, info_topic)
        tc, td = frame_times([_stamps(reader, rgb_topic), _stamps(reader, depth_topic)])
        pairs = pair_by_time(tc, td, max_pair_dt_s * 1e9)
        if not pairs:
            raise BadInput(
                f"{path}: no colour frame of {rgb_topic} has a depth frame of {depth_topic} within {max_pair_dt_s} s"
            )
        plan.update(t_color=tc)
    except bag_errors() as e:
        raise BadInput(f"{path}: corrupt bag ({e})") from e
    finally:
        reader.close()
    return BagStreams(path, camera, rgb_topic, depth_topic, info_topic, pairs, plan["realsense"], plan)


def _depth_frame(s: BagStreams, msg, msgtype: str, where: str) -> np.ndarray:
    """One depth message -> (H, W) float32 metres in the colour camera (registered when RealSense)."""
    plan = s._plan
    d = decode_depth(msg, msgtype, where, plan.get("units"))
    if plan["realsense"]:
        return register_depth_to_color(
            d, plan["K_depth"], s.camera.K(), plan["T_color_depth"], (s.camera.width, s.camera.height)
        )
    if d.shape != (s.camera.height, s.camera.width):
        raise BadInput(f"{where}: size {d.shape[1]}x{d.shape[0]} differs from the colour frames'")
    return d


def _iter_frames(s: BagStreams) -> Iterator[tuple[float, np.ndarray, np.ndarray]]:
    want_c = {i: k for k, (i, _) in enumerate(s.pairs)}
    want_d = {j: k for k, (_, j) in enumerate(s.pairs)}
    got_c: dict[int, np.ndarray] = {}
    got_d: dict[int, np.ndarray] = {}
    n = {s.rgb_topic: 0, s.depth_topic: 0}
    nxt = 0
    reader = open_bag(s.path)
    try:
        cons = [c for c in reader.connections if c.topic in (s.rgb_topic, s.depth_topic)]
        for con, _, raw in reader.messages(connections=cons):
            idx = n[con.topic]
            n[con.topic] += 1
            where = f"{s.path}:{con.topic} message {idx}"
            if con.topic == s.rgb_topic and idx in want_c:
                rgb = decode_color(reader.deserialize(raw, con.msgtype), con.msgtype, where)
                if rgb.shape[:2] != (s.camera.height, s.camera.width):
                    raise BadInput(f"{where}: size {rgb.shape[1]}x{rgb.shape[0]} differs from the first frame's")
                got_c[want_c[idx]] = rgb
            elif con.topic == s.depth_topic and idx in want_d:
                got_d[want_d[idx]] = _depth_frame(s, reader.deserialize(raw, con.msgtype), con.msgtype, where)
            while nxt in got_c and nxt in got_d:
                t = float(s._plan["t_color"][s.pairs[nxt][0]]) * 1e-9
                yield t, got_c.pop(nxt), got_d.pop(nxt)
                nxt += 1
    except bag_errors() as e:
        raise BadInput(f"{s.path}: corrupt bag ({e})") from e
    finally:
        reader.close()
