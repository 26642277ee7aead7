"""ROS image and camera-info messages -> numpy: colour as (H, W, 3) uint8 RGB, depth as float32 metres.

Pure functions of deserialised messages (``rosbags`` message objects or anything with the same fields);
no bag access. ``where`` names the bag, topic and message in every error.

``rosbags-image`` (the ``rosbags`` project's cv_bridge) was weighed and not used: its ``image_to_cvimage``
reads ``msg.data`` as ``height x width`` and ignores ``step``, so a row-padded image comes out sheared
(:func:`image_rows` drops the padding, ``tests/test_bag.py`` checks it), and its compressed path neither
skips the 12-byte ``compressedDepth`` header nor names the frame when the payload is corrupt (it asserts).
What it would replace here is the four colour conversions of :data:`COLOR_ENCODINGS`.
"""

from __future__ import annotations

import cv2
import numpy as np

from autograsp.io.camera import Camera
from autograsp.io.errors import BadInput

IMAGE = "sensor_msgs/msg/Image"
COMPRESSED = "sensor_msgs/msg/CompressedImage"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
TRANSFORM = "geometry_msgs/msg/Transform"

#: Colour encodings understood, with the OpenCV conversion to RGB (None = already RGB).
COLOR_ENCODINGS = {"rgb8": None, "bgr8": cv2.COLOR_BGR2RGB, "rgba8": cv2.COLOR_RGBA2RGB, "bgra8": cv2.COLOR_BGRA2RGB}
#: Registered-depth encodings of ROS bags and their unit in metres (ROS REP 118).
DEPTH_ENCODINGS = {"16UC1": 0.001, "32FC1": 1.0}
#: Bytes of the ``compressed_depth_image_transport`` header before the PNG of a compressedDepth message.
COMPRESSED_DEPTH_HEADER = 12


def image_rows(msg, channels: int, itemsize: int, where: str) -> np.ndarray:
    """Image message bytes -> (H, W * channels * itemsize) uint8, dropping the row padding of ``step``.

    >>> from types import SimpleNamespace as M
    >>> m = M(height=2, width=2, step=3, data=[1, 2, 0, 3, 4, 0])   # 1 byte of padding per row
    >>> image_rows(m, 1, 1, "x").tolist()
    [[1, 2], [3, 4]]
    """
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
    img = image_rows(msg, c, 1, where).reshape(int(msg.height), int(msg.width), c)
    conv = COLOR_ENCODINGS[enc]
    return np.ascontiguousarray(img) if conv is None else cv2.cvtColor(np.ascontiguousarray(img), conv)


def decode_depth(msg, msgtype: str, where: str, unit_16_m: float | None = None) -> np.ndarray:
    """A depth ``Image`` (16UC1, 32FC1; mono16 with ``unit_16_m``) or compressedDepth PNG -> (H, W)
    float32 metres, 0 = no reading.

    ``unit_16_m`` overrides the metres per unit of 16-bit depth (RealSense "Depth Units"). 32FC1 NaN,
    infinite and negative values become 0.
    """
    if msgtype == COMPRESSED:
        fmt = str(msg.format)
        if "compresseddepth" not in fmt.lower() or not fmt.startswith("16UC1"):
            raise BadInput(f"{where}: compressed depth format {fmt!r} not supported (only 16UC1 compressedDepth PNG)")
        raw = cv2.imdecode(np.asarray(msg.data, np.uint8)[COMPRESSED_DEPTH_HEADER:], cv2.IMREAD_UNCHANGED)
        if raw is None or raw.dtype != np.uint16 or raw.ndim != 2:
            raise BadInput(f"{where}: compressedDepth payload is not a 16-bit PNG")
        return raw.astype(np.float32) * np.float32(unit_16_m or DEPTH_ENCODINGS["16UC1"])
    enc = msg.encoding
    h, w = int(msg.height), int(msg.width)
    order = ">" if msg.is_bigendian else "<"
    if enc in ("16UC1", "mono16") and (enc == "16UC1" or unit_16_m is not None):
        raw = image_rows(msg, 1, 2, where).copy().view(order + "u2").reshape(h, w)
        return raw.astype(np.float32) * np.float32(unit_16_m or DEPTH_ENCODINGS["16UC1"])
    if enc == "32FC1":
        d = image_rows(msg, 1, 4, where).copy().view(order + "f4").reshape(h, w).astype(np.float32)
        d[~np.isfinite(d) | (d < 0)] = 0.0
        return d
    raise BadInput(f"{where}: depth encoding {enc!r} not supported (expected 16UC1 = mm or 32FC1 = m)")


def stream_kind(msg, msgtype: str) -> str | None:
    """'color', 'depth' or None (another image, e.g. infrared) from a stream's first message."""
    if msgtype == COMPRESSED:
        return "depth" if "compresseddepth" in str(msg.format).lower() else "color"
    if msg.encoding in COLOR_ENCODINGS:
        return "color"
    if msg.encoding in DEPTH_ENCODINGS:
        return "depth"
    return None


def stamp_ns(msg) -> int:
    """A message's header stamp in integer nanoseconds."""
    st = msg.header.stamp
    return int(st.sec) * 1_000_000_000 + int(st.nanosec)


def info_K(msg) -> np.ndarray:
    """A ``CameraInfo``'s (3, 3) intrinsics (ROS 2 ``k`` or ROS 1 ``K``), pixels."""
    k = getattr(msg, "k", None)
    if k is None:
        k = msg.K
    return np.asarray(k, np.float64).reshape(3, 3)


def camera_from_info(info, size: tuple[int, int], where: str, images: str) -> Camera:
    """The colour stream's :class:`Camera` from its ``CameraInfo`` and its first image's ``(width, height)``.

    ``where`` names the bag and the info topic, ``images`` the colour topic. An info of
    another size (0 x 0 = unset is accepted) or with no focal length is refused. ``depth_scale_m`` is a
    placeholder (frames carry metres).
    """
    w, h = size
    K = info_K(info)
    if (int(info.width), int(info.height)) not in ((w, h), (0, 0)):
        raise BadInput(
            f"{where} is for {info.width}x{info.height} images, {images} has {w}x{h}; "
            f"pass --info-topic of the colour stream"
        )
    if K[0, 0] <= 0 or K[1, 1] <= 0:
        raise BadInput(f"{where} has no intrinsics (fx, fy must be positive)")
    return Camera(w, h, float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2]))
