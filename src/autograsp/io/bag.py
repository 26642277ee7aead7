"""ROS 1 / ROS 2 bags and RealSense ``.bag`` recordings -> the recording layout of docs/design.md section 3.

Reading goes through ``rosbags.highlevel.AnyReader``: a ROS 1 ``.bag`` file or a ROS 2 bag folder
(``metadata.yaml`` with ``.db3`` or ``.mcap`` storage). Two kinds of bag are understood:

* A ROS bag with a colour stream (``sensor_msgs/Image`` in ``rgb8``, ``bgr8``, ``rgba8``, ``bgra8``
  or ``sensor_msgs/CompressedImage``), a depth stream already registered to colour (``Image`` in
  ``16UC1`` = millimetres or ``32FC1`` = metres, or ``CompressedImage`` in ``compressedDepth`` PNG,
  16UC1) and the colour stream's ``sensor_msgs/CameraInfo``. Topics are found by message type and
  encoding when not given; among several candidates a name containing ``aligned_depth_to_color``
  (depth) or ``color`` (colour), or sharing the colour topic's namespace (camera info), is preferred,
  and anything still ambiguous is an error that lists the candidates.
* A RealSense ``.bag`` written by librealsense (``/device_<d>/sensor_<s>/<Stream>_<i>/...``): the
  depth stream (``Depth_<i>/image/data``, ``mono16`` in the units of the sensor's
  ``option/Depth Units/value``) is *not* registered to colour; it is registered here with both
  streams' ``info/camera_info`` intrinsics and their ``tf/<group>`` extrinsics (see
  :func:`register_depth_to_color`). Lens distortion in the camera info is ignored (the D400 colour
  and depth streams are recorded rectified or with negligible distortion).

Colour and depth are paired by nearest timestamp (header stamps when every message has one, else
the bag's record times), one depth frame per colour frame at most, within ``max_pair_dt_s``.
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile
import warnings
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path

import cv2
import numpy as np

from autograsp.io.camera import Camera, write_camera
from autograsp.io.images import BadInput, write_depth, write_rgb
from autograsp.io.keyframes import CHANGE_THRESH_M, MIN_CHANGED_SHARE, NOISE_K, KeyframeSelector

IMAGE = "sensor_msgs/msg/Image"
COMPRESSED = "sensor_msgs/msg/CompressedImage"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
TRANSFORM = "geometry_msgs/msg/Transform"

#: Colour encodings understood, with the OpenCV conversion to RGB (None = already RGB).
COLOR_ENCODINGS = {"rgb8": None, "bgr8": cv2.COLOR_BGR2RGB, "rgba8": cv2.COLOR_RGBA2RGB,
                   "bgra8": cv2.COLOR_BGRA2RGB}
#: Registered-depth encodings of ROS bags and their unit in metres (ROS REP 118).
DEPTH_ENCODINGS = {"16UC1": 0.001, "32FC1": 1.0}
#: Default pairing tolerance between a colour frame and its depth frame, seconds.
MAX_PAIR_DT_S = 0.02
#: librealsense's Z16 unit when a bag does not record the "Depth Units" option (its documented default).
REALSENSE_DEFAULT_DEPTH_UNITS_M = 0.001

RS_IMAGE_RE = re.compile(r"^/device_(\d+)/sensor_(\d+)/(Depth|Color)_(\d+)/image/data$")

_COLOR_PREFER = ("color",)
_DEPTH_PREFER = ("aligned_depth_to_color",)


# ---------------------------------------------------------------------------------------------
# pure functions


def register_depth_to_color(depth_m: np.ndarray, K_depth: np.ndarray, K_color: np.ndarray,
                            T_color_depth: np.ndarray, color_size: tuple[int, int]) -> np.ndarray:
    """Register a depth image to the colour camera: depth seen from the colour camera's pixels.

    Each valid depth pixel is back-projected with ``K_depth``, moved into the colour camera's frame
    with ``T_color_depth`` and projected with ``K_color``. A depth pixel covers the square
    ``[u - 0.5, u + 0.5) x [v - 0.5, v + 0.5)``; it is splatted onto every colour pixel whose centre
    falls inside the projection of that square (at least the pixel nearest to the projected centre,
    at most 8 x 8 pixels), so a colour camera of higher resolution gets no pinholes. Where several
    depth pixels land on one colour pixel, the nearest wins (z-buffer); colour pixels that receive
    nothing are 0.

    Parameters
    ----------
    depth_m : (Hd, Wd) float array
        Depth along the depth camera's optical axis, metres; 0 or non-finite = no reading.
    K_depth, K_color : (3, 3) float array
        Pinhole intrinsics (fx, fy, cx, cy in pixels; x right, y down, origin at the top-left
        pixel's centre).
    T_color_depth : (4, 4) float array
        Rigid transform taking a point in the depth camera's frame to the colour camera's frame,
        metres (``p_color = R @ p_depth + t``).
    color_size : (int, int)
        ``(width, height)`` of the colour image, pixels.

    Returns
    -------
    (Hc, Wc) float32 array
        Depth along the colour camera's optical axis, metres; 0 = no reading.

    Examples
    --------
    >>> K = np.array([[100.0, 0, 4], [0, 100.0, 3], [0, 0, 1]])
    >>> T = np.eye(4); T[0, 3] = 0.02          # 2 cm along x: 100 * 0.02 / 1.0 = 2 px at 1 m
    >>> out = register_depth_to_color(np.ones((6, 8)), K, K, T, (8, 6))
    >>> out[0].tolist()
    [0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    """
    d = np.asarray(depth_m, np.float64)
    if d.ndim != 2:
        raise ValueError(f"depth must be (H, W), got shape {d.shape}")
    Kd = np.asarray(K_depth, np.float64)
    Kc = np.asarray(K_color, np.float64)
    T = np.asarray(T_color_depth, np.float64)
    if Kd.shape != (3, 3) or Kc.shape != (3, 3) or T.shape != (4, 4):
        raise ValueError("K_depth and K_color must be 3x3, T_color_depth 4x4")
    wc, hc = int(color_size[0]), int(color_size[1])
    v, u = np.nonzero((d > 0) & np.isfinite(d))
    z = d[v, u]
    R, t = T[:3, :3], T[:3, 3]

    def to_color(uu, vv):
        p = np.stack([(uu - Kd[0, 2]) / Kd[0, 0] * z, (vv - Kd[1, 2]) / Kd[1, 1] * z, z])
        q = R @ p + t[:, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            return Kc[0, 0] * q[0] / q[2] + Kc[0, 2], Kc[1, 1] * q[1] / q[2] + Kc[1, 2], q[2]

    xa, ya, _ = to_color(u - 0.5, v - 0.5)
    xb, yb, _ = to_color(u + 0.5, v + 0.5)
    xc, yc, zc = to_color(u.astype(np.float64), v.astype(np.float64))
    ok = (zc > 0) & np.isfinite(xa) & np.isfinite(xb) & np.isfinite(ya) & np.isfinite(yb)
    xa, xb, ya, yb, xc, yc, zc = (a[ok] for a in (xa, xb, ya, yb, xc, yc, zc))
    out = np.full(hc * wc, np.inf)
    if zc.size:
        spans = []
        for lo_f, hi_f, c in ((np.minimum(xa, xb), np.maximum(xa, xb), xc),
                              (np.minimum(ya, yb), np.maximum(ya, yb), yc)):
            lo = np.ceil(lo_f)
            hi = np.ceil(hi_f) - 1
            empty = hi < lo
            lo = np.where(empty, np.round(c), lo)
            hi = np.where(empty, lo, np.minimum(hi, lo + 7))
            spans.append((lo.astype(np.int64), (hi - lo).astype(np.int64)))
        (x0, nx), (y0, ny) = spans
        for dy in range(int(ny.max()) + 1):
            for dx in range(int(nx.max()) + 1):
                x = x0 + dx
                y = y0 + dy
                m = (dx <= nx) & (dy <= ny) & (x >= 0) & (x < wc) & (y >= 0) & (y < hc)
                np.minimum.at(out, y[m] * wc + x[m], zc[m])
    out[~np.isfinite(out)] = 0.0
    return out.reshape(hc, wc).astype(np.float32)


def pair_by_time(t_color: np.ndarray, t_depth: np.ndarray, max_dt: float) -> list[tuple[int, int]]:
    """Pair each colour frame with the nearest depth frame in time, one to one, within ``max_dt``.

    Parameters
    ----------
    t_color, t_depth : (Nc,), (Nd,) arrays
        Times in any one unit (the bag's nanoseconds), in any order.
    max_dt : float
        Largest accepted time difference, same unit.

    Returns
    -------
    list of (int, int)
        ``(colour index, depth index)`` sorted by colour time; a depth frame nearest to several
        colour frames goes to the closest one (the earliest on a tie).

    Examples
    --------
    >>> pair_by_time(np.array([0, 33, 66, 99]), np.array([1, 34, 70]), 5)
    [(0, 0), (1, 1), (2, 2)]
    """
    tc = np.asarray(t_color, np.float64)
    td = np.asarray(t_depth, np.float64)
    if tc.size == 0 or td.size == 0:
        return []
    order = np.argsort(td, kind="stable")
    ts = td[order]
    k = np.clip(np.searchsorted(ts, tc), 1, len(ts) - 1) if len(ts) > 1 else np.zeros(len(tc), np.int64)
    if len(ts) > 1:
        left_closer = np.abs(tc - ts[k - 1]) <= np.abs(ts[k] - tc)
        k = np.where(left_closer, k - 1, k)
    j = order[k]
    dt = np.abs(tc - td[j])
    best: dict[int, int] = {}
    for i in np.argsort(tc, kind="stable"):
        if dt[i] > max_dt:
            continue
        jj = int(j[i])
        if jj not in best or dt[i] < dt[best[jj]]:
            best[jj] = int(i)
    pairs = sorted(((i, jj) for jj, i in best.items()), key=lambda p: (tc[p[0]], p[0]))
    return pairs


def quaternion_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    """Unit quaternion (x, y, z, w) -> (3, 3) rotation matrix (normalised first)."""
    q = np.array([x, y, z, w], np.float64)
    n = np.linalg.norm(q)
    if n == 0:
        raise ValueError("zero quaternion")
    x, y, z, w = q / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


# ---------------------------------------------------------------------------------------------
# message decoding


def _rows(msg, channels: int, itemsize: int, where: str) -> np.ndarray:
    """Image message bytes -> (H, W*channels*itemsize) uint8, dropping the row padding of ``step``."""
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    need = w * channels * itemsize
    data = np.asarray(msg.data, np.uint8)
    if h <= 0 or w <= 0 or step < need or data.size < h * step:
        raise BadInput(f"{where}: image of {w}x{h} with step {step} has {data.size} bytes, expected {h * step}")
    return data[: h * step].reshape(h, step)[:, :need]


def decode_color(msg, msgtype: str, where: str) -> np.ndarray:
    """A colour ``Image`` or ``CompressedImage`` -> (H, W, 3) uint8 RGB."""
    if msgtype == COMPRESSED:
        img = cv2.imdecode(np.asarray(msg.data, np.uint8), cv2.IMREAD_COLOR)
        if img is None:
            raise BadInput(f"{where}: compressed colour image ({msg.format!r}) could not be decoded")
        return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
    enc = msg.encoding
    if enc not in COLOR_ENCODINGS:
        raise BadInput(f"{where}: colour encoding {enc!r} not supported (expected one of {sorted(COLOR_ENCODINGS)})")
    c = 4 if enc.endswith("a8") else 3
    img = _rows(msg, c, 1, where).reshape(int(msg.height), int(msg.width), c)
    conv = COLOR_ENCODINGS[enc]
    return np.ascontiguousarray(img) if conv is None else cv2.cvtColor(np.ascontiguousarray(img), conv)


def decode_depth(msg, msgtype: str, where: str, unit_16_m: float | None = None) -> np.ndarray:
    """A depth ``Image`` (16UC1, 32FC1; mono16 with ``unit_16_m``) or compressedDepth PNG -> (H, W)
    float32 metres, 0 = no reading.

    ``unit_16_m`` overrides the metres per unit of 16-bit depth (RealSense "Depth Units").
    """
    if msgtype == COMPRESSED:
        fmt = str(msg.format)
        if "compresseddepth" not in fmt.lower() or not fmt.startswith("16UC1"):
            raise BadInput(f"{where}: compressed depth format {fmt!r} not supported (only 16UC1 compressedDepth PNG)")
        raw = cv2.imdecode(np.asarray(msg.data, np.uint8)[12:], cv2.IMREAD_UNCHANGED)
        if raw is None or raw.dtype != np.uint16 or raw.ndim != 2:
            raise BadInput(f"{where}: compressedDepth payload is not a 16-bit PNG")
        return raw.astype(np.float32) * np.float32(unit_16_m or DEPTH_ENCODINGS["16UC1"])
    enc = msg.encoding
    h, w = int(msg.height), int(msg.width)
    order = ">" if msg.is_bigendian else "<"
    if enc in ("16UC1", "mono16") and (enc == "16UC1" or unit_16_m is not None):
        raw = _rows(msg, 1, 2, where).copy().view(order + "u2").reshape(h, w)
        return raw.astype(np.float32) * np.float32(unit_16_m or DEPTH_ENCODINGS["16UC1"])
    if enc == "32FC1":
        d = _rows(msg, 1, 4, where).copy().view(order + "f4").reshape(h, w).astype(np.float32)
        d[~np.isfinite(d) | (d < 0)] = 0.0
        return d
    raise BadInput(f"{where}: depth encoding {enc!r} not supported (expected 16UC1 = mm or 32FC1 = m)")


def _stream_kind(msg, msgtype: str) -> str | None:
    """'color', 'depth' or None (another image, e.g. infrared) from a first message."""
    if msgtype == COMPRESSED:
        return "depth" if "compresseddepth" in str(msg.format).lower() else "color"
    if msg.encoding in COLOR_ENCODINGS:
        return "color"
    if msg.encoding in DEPTH_ENCODINGS:
        return "depth"
    return None


def _stamp_ns(msg) -> int:
    st = msg.header.stamp
    return int(st.sec) * 1_000_000_000 + int(st.nanosec)


def _info_K(msg) -> np.ndarray:
    k = getattr(msg, "k", None)
    if k is None:
        k = msg.K
    return np.asarray(k, np.float64).reshape(3, 3)


# ---------------------------------------------------------------------------------------------
# reading a bag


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


def _bag_errors() -> tuple[type[BaseException], ...]:
    """The exceptions rosbags raises on a corrupt or unreadable bag."""
    from rosbags.highlevel import AnyReaderError
    from rosbags.rosbag1 import ReaderError as ReaderError1
    from rosbags.rosbag2 import ReaderError as ReaderError2
    from rosbags.serde import SerdeError

    return AnyReaderError, ReaderError1, ReaderError2, SerdeError


def _open(path: Path):
    from rosbags.highlevel import AnyReader

    try:
        reader = AnyReader([path])
        reader.open()
    except (*_bag_errors(), FileNotFoundError, OSError, ValueError, KeyError) as e:
        raise BadInput(f"{path}: not a readable ROS 1 / ROS 2 bag ({e})") from e
    return reader


def _first(reader, topic: str):
    cons = [c for c in reader.connections if c.topic == topic]
    for con, _, raw in reader.messages(connections=cons):
        return con.msgtype, reader.deserialize(raw, con.msgtype)
    return None, None


def _choose(path: Path, what: str, cands: list[str], prefer: tuple[str, ...], flag: str) -> str:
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


def _rs_prefix(topic: str) -> str:
    return topic[: -len("/image/data")]


def _rs_transform(reader, path: Path, prefix: str) -> tuple[str, np.ndarray]:
    """The (group, T_ref_stream 4x4) recorded on ``<prefix>/tf/<group>``."""
    tfs = sorted(c.topic for c in reader.connections
                 if c.topic.startswith(prefix + "/tf/") and c.msgtype == TRANSFORM)
    if not tfs:
        raise BadInput(f"{path}: RealSense stream {prefix} has no extrinsics ({prefix}/tf/N)")
    _, m = _first(reader, tfs[0])
    T = np.eye(4)
    r = m.rotation
    T[:3, :3] = quaternion_matrix(r.x, r.y, r.z, r.w)
    T[:3, 3] = [m.translation.x, m.translation.y, m.translation.z]
    return tfs[0].rsplit("/", 1)[1], T


def read_bag_streams(bag_path, rgb_topic: str | None = None, depth_topic: str | None = None,
                     info_topic: str | None = None, max_pair_dt_s: float = MAX_PAIR_DT_S) -> BagStreams:
    """Find the colour, depth and camera-info streams of a bag and pair colour with depth by time.

    Parameters
    ----------
    bag_path : path
        A ROS 1 ``.bag`` file (a RealSense ``.bag`` included) or a ROS 2 bag folder.
    rgb_topic, depth_topic, info_topic : str, optional
        Topics to use; found by message type and encoding when not given (module docstring).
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
    reader = _open(path)
    try:
        topics = {c.topic: c.msgtype for c in reader.connections}
        for flag, t in (("--rgb-topic", rgb_topic), ("--depth-topic", depth_topic), ("--info-topic", info_topic)):
            if t is not None and t not in topics:
                raise BadInput(f"{path}: {flag} {t} is not in the bag (topics: {', '.join(sorted(topics))})")
        rs = {t: RS_IMAGE_RE.match(t) for t in topics if RS_IMAGE_RE.match(t)}
        kinds: dict[str, tuple[str | None, str, object]] = {}
        if rgb_topic is None or depth_topic is None:
            for t, mt in sorted(topics.items()):
                if mt in (IMAGE, COMPRESSED) and t not in rs:
                    mtype, msg = _first(reader, t)
                    if msg is not None:
                        kinds[t] = (_stream_kind(msg, mtype), mtype, msg)
        rs_color = [t for t, m in rs.items() if m.group(3) == "Color"]
        rs_depth = [t for t, m in rs.items() if m.group(3) == "Depth"]
        if rgb_topic is None:
            cands = [t for t, k in kinds.items() if k[0] == "color"] or rs_color
            rgb_topic = _choose(path, "colour image", cands, _COLOR_PREFER, "--rgb-topic")
        if depth_topic is None:
            cands = [t for t, k in kinds.items() if k[0] == "depth"] or rs_depth
            depth_topic = _choose(path, "depth image", cands, _DEPTH_PREFER, "--depth-topic")
        for flag, t in (("--rgb-topic", rgb_topic), ("--depth-topic", depth_topic)):
            if topics[t] not in (IMAGE, COMPRESSED):
                raise BadInput(f"{path}: {flag} {t} carries {topics[t]}, not an image")
        realsense = RS_IMAGE_RE.match(depth_topic) is not None
        plan: dict = {"realsense": realsense}

        if info_topic is None:
            infos = sorted(t for t, mt in topics.items() if mt == CAMERA_INFO)
            if RS_IMAGE_RE.match(rgb_topic):
                infos = [t for t in infos if t == _rs_prefix(rgb_topic) + "/info/camera_info"] or infos
            elif len(infos) > 1:
                ns = rgb_topic.rsplit("/", 1)[0] + "/"
                infos = [t for t in infos if t.startswith(ns)] or infos
            info_topic = _choose(path, "camera info", infos, (), "--info-topic")
        if topics[info_topic] != CAMERA_INFO:
            raise BadInput(f"{path}: --info-topic {info_topic} carries {topics[info_topic]}, not CameraInfo")
        _, info = _first(reader, info_topic)
        K = _info_K(info)
        cmt, cmsg = _first(reader, rgb_topic)
        dmt, dmsg = _first(reader, depth_topic)
        if cmsg is None or dmsg is None:
            raise BadInput(f"{path}: no message on {rgb_topic if cmsg is None else depth_topic}")
        rgb0 = decode_color(cmsg, cmt, f"{path}:{rgb_topic}")
        h, w = rgb0.shape[:2]
        if (int(info.width), int(info.height)) not in ((w, h), (0, 0)):
            raise BadInput(f"{path}: {info_topic} is for {info.width}x{info.height} images, "
                           f"{rgb_topic} has {w}x{h}; pass --info-topic of the colour stream")
        if K[0, 0] <= 0 or K[1, 1] <= 0:
            raise BadInput(f"{path}: {info_topic} has no intrinsics (fx, fy must be positive)")
        camera = Camera(w, h, float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2]))

        if realsense:
            dprefix = _rs_prefix(depth_topic)
            dinfo_t = dprefix + "/info/camera_info"
            if dinfo_t not in topics:
                raise BadInput(f"{path}: RealSense depth stream has no intrinsics ({dinfo_t})")
            _, dinfo = _first(reader, dinfo_t)
            m = RS_IMAGE_RE.match(depth_topic)
            units_t = f"/device_{m.group(1)}/sensor_{m.group(2)}/option/Depth Units/value"
            if units_t in topics:
                units = float(_first(reader, units_t)[1].data)
            else:
                warnings.warn(f"{path}: no {units_t}; using librealsense's default depth unit "
                              f"{REALSENSE_DEFAULT_DEPTH_UNITS_M} m", stacklevel=2)
                units = REALSENSE_DEFAULT_DEPTH_UNITS_M
            if not units > 0:
                raise BadInput(f"{path}: {units_t} = {units}, must be positive")
            if not RS_IMAGE_RE.match(rgb_topic):
                raise BadInput(f"{path}: RealSense depth {depth_topic} needs a RealSense colour stream, got {rgb_topic}")
            gd, T_ref_depth = _rs_transform(reader, path, dprefix)
            gc, T_ref_color = _rs_transform(reader, path, _rs_prefix(rgb_topic))
            if gd != gc:
                raise BadInput(f"{path}: depth and colour extrinsics refer to different groups ({gd} vs {gc})")
            plan.update(units=units, K_depth=_info_K(dinfo),
                        T_color_depth=np.linalg.inv(T_ref_color) @ T_ref_depth)
            decode_depth(dmsg, dmt, f"{path}:{depth_topic}", units)
        else:
            d0 = decode_depth(dmsg, dmt, f"{path}:{depth_topic}")
            if d0.shape != (h, w):
                raise BadInput(f"{path}: depth {depth_topic} is {d0.shape[1]}x{d0.shape[0]} but colour {rgb_topic} "
                               f"is {w}x{h}; record depth registered to colour (aligned_depth_to_color)")

        cons = {t: [c for c in reader.connections if c.topic == t] for t in (rgb_topic, depth_topic)}
        stamps = {}
        for t in (rgb_topic, depth_topic):
            hdr, log = [], []
            for con, tlog, raw in reader.messages(connections=cons[t]):
                hdr.append(_stamp_ns(reader.deserialize(raw, con.msgtype)))
                log.append(tlog)
            stamps[t] = (np.asarray(hdr, np.int64), np.asarray(log, np.int64))
        use_hdr = all((s[0] > 0).all() for s in stamps.values())
        tc, td = (stamps[t][0 if use_hdr else 1] for t in (rgb_topic, depth_topic))
        pairs = pair_by_time(tc, td, max_pair_dt_s * 1e9)
        if not pairs:
            raise BadInput(f"{path}: no colour frame of {rgb_topic} has a depth frame of {depth_topic} "
                           f"within {max_pair_dt_s} s")
        plan.update(t_color=tc)
    except _bag_errors() as e:
        raise BadInput(f"{path}: corrupt bag ({e})") from e
    finally:
        reader.close()
    return BagStreams(path, camera, rgb_topic, depth_topic, info_topic, pairs, realsense, plan)


def _iter_frames(s: BagStreams) -> Iterator[tuple[float, np.ndarray, np.ndarray]]:
    plan = s._plan
    want_c = {i: k for k, (i, _) in enumerate(s.pairs)}
    want_d = {j: k for k, (_, j) in enumerate(s.pairs)}
    got_c: dict[int, np.ndarray] = {}
    got_d: dict[int, np.ndarray] = {}
    n = {s.rgb_topic: 0, s.depth_topic: 0}
    nxt = 0
    reader = _open(s.path)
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
                d = decode_depth(reader.deserialize(raw, con.msgtype), con.msgtype, where, plan.get("units"))
                if plan["realsense"]:
                    d = register_depth_to_color(d, plan["K_depth"], s.camera.K(), plan["T_color_depth"],
                                                (s.camera.width, s.camera.height))
                elif d.shape != (s.camera.height, s.camera.width):
                    raise BadInput(f"{where}: size {d.shape[1]}x{d.shape[0]} differs from the colour frames'")
                got_d[want_d[idx]] = d
            while nxt in got_c and nxt in got_d:
                t = float(plan["t_color"][s.pairs[nxt][0]]) * 1e-9
                yield t, got_c.pop(nxt), got_d.pop(nxt)
                nxt += 1
    except _bag_errors() as e:
        raise BadInput(f"{s.path}: corrupt bag ({e})") from e
    finally:
        reader.close()


# ---------------------------------------------------------------------------------------------
# writing a recording


def _check_out(out: Path, force: bool) -> None:
    if out.exists() and not out.is_dir():
        raise BadInput(f"{out}: exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not force:
        raise BadInput(f"{out}: folder is not empty; pass --force to replace it")


def import_bag(bag_path, out_seq_dir, settle_s: float | None, rgb_topic: str | None = None,
               depth_topic: str | None = None, info_topic: str | None = None, depth_scale_m: float = 0.001,
               force: bool = False, *, change_thresh_m: float = CHANGE_THRESH_M,
               min_changed_share: float = MIN_CHANGED_SHARE, noise_k: float = NOISE_K,
               max_pair_dt_s: float = MAX_PAIR_DT_S) -> int:
    """Convert a bag into ``out_seq_dir/{camera.json, rgb/NNNN.png, depth/NNNN.png}``.

    With ``settle_s`` only the keyframes are written (one per stable state of the pile, see
    :mod:`autograsp.io.keyframes`); with ``settle_s=None`` every colour/depth pair is. The sequence
    is written into a temporary sibling folder and renamed into place at the end, so a failure leaves
    nothing half-written; an existing non-empty ``out_seq_dir`` is refused unless ``force`` (then it
    is replaced).

    Parameters
    ----------
    bag_path : path
        ROS 1 ``.bag`` file (RealSense included) or ROS 2 bag folder.
    out_seq_dir : path
        The sequence folder to write, e.g. ``data/mine/train/seq01``.
    settle_s : float or None
        Seconds the depth must stay unchanged for a state to count as stable; None = all frames.
    rgb_topic, depth_topic, info_topic : str, optional
        As in :func:`read_bag_streams`.
    depth_scale_m : float
        Metres per unit of the written uint16 depth PNGs (> 0).
    force : bool
        Replace a non-empty ``out_seq_dir``.
    change_thresh_m, min_changed_share, noise_k
        Keyframe rule, see :class:`~autograsp.io.keyframes.KeyframeSelector`.
    max_pair_dt_s : float
        Colour/depth pairing tolerance, seconds.

    Returns
    -------
    int
        Number of frames written.
    """
    out = Path(out_seq_dir)
    if not depth_scale_m > 0:
        raise BadInput(f"depth_scale_m must be positive, got {depth_scale_m}")
    _check_out(out, force)
    try:
        sel = (KeyframeSelector(settle_s, change_thresh_m, min_changed_share, noise_k)
               if settle_s is not None else None)
    except ValueError as e:
        raise BadInput(str(e)) from e
    streams = read_bag_streams(bag_path, rgb_topic, depth_topic, info_topic, max_pair_dt_s)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent))
    old = None
    try:
        n = 0
        for t, rgb, depth in streams.frames():
            if sel is not None and not sel.update(t, depth):
                continue
            write_rgb(tmp / "rgb" / f"{n:04d}.png", rgb)
            write_depth(tmp / "depth" / f"{n:04d}.png", depth, depth_scale_m)
            n += 1
        if n == 0:
            raise BadInput(f"{streams.path}: the depth never stayed unchanged for {settle_s} s; "
                           f"no keyframe (try a shorter --settle)")
        write_camera(tmp / "camera.json", replace(streams.camera, depth_scale_m=float(depth_scale_m)))
        _check_out(out, force)
        if out.is_dir():
            if any(out.iterdir()):
                old = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".old", dir=out.parent))
                os.replace(out, old / out.name)
            else:
                out.rmdir()
        os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        if old is not None and not out.exists():
            os.replace(old / out.name, out)
        raise
    finally:
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    return n
