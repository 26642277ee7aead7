"""ROS 1 / ROS 2 bags and RealSense ``.bag`` recordings -> the recording layout of docs/design.md section 3.

Reading goes through ``rosbags.highlevel.AnyReader``: a ROS 1 ``.bag`` file, a ROS 2 bag folder
(``metadata.yaml`` with ``.db3`` or ``.mcap`` storage) or a bare ``.mcap`` file (ROS 2's default storage
since Iron; rosbags >= 0.11). Two kinds of bag are understood:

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


The package, one job per module (``autograsp.io.bag`` keeps every public name):

================  ===========================================================================
``decode``        image / camera-info messages -> numpy (pure)
``topics``        which topics carry colour, depth and camera info (pure)
``realsense``     RealSense intrinsics, extrinsics, depth units; depth registered to colour
``pairing``       colour and depth frames paired by time (pure)
``streams``       the bag reader: :func:`read_bag_streams`, :class:`BagStreams`
``write``         :func:`import_bag`: a bag -> a recording folder, all or nothing
================  ===========================================================================

Examples
--------
>>> pair_by_time(np.array([0, 33, 66]), np.array([2, 70]), 5)      # 33 has no depth within 5
[(0, 0), (2, 1)]
>>> K = np.array([[100.0, 0, 1.5], [0, 100.0, 1.5], [0, 0, 1]])
>>> register_depth_to_color(np.full((4, 4), 0.5), K, K, np.eye(4), (4, 4)).min()
np.float32(0.5)
"""

from __future__ import annotations

import numpy as np  # noqa: F401  (the examples above)

from autograsp.io.bag.decode import (
    CAMERA_INFO,
    COLOR_ENCODINGS,
    COMPRESSED,
    DEPTH_ENCODINGS,
    IMAGE,
    TRANSFORM,
    decode_color,
    decode_depth,
)
from autograsp.io.bag.pairing import MAX_PAIR_DT_S, pair_by_time
from autograsp.io.bag.realsense import REALSENSE_DEFAULT_DEPTH_UNITS_M, quaternion_matrix, register_depth_to_color
from autograsp.io.bag.streams import BagStreams, read_bag_streams
from autograsp.io.bag.topics import RS_IMAGE_RE
from autograsp.io.bag.write import import_bag

__all__ = [
    "BagStreams",
    "CAMERA_INFO",
    "COLOR_ENCODINGS",
    "COMPRESSED",
    "DEPTH_ENCODINGS",
    "IMAGE",
    "MAX_PAIR_DT_S",
    "REALSENSE_DEFAULT_DEPTH_UNITS_M",
    "RS_IMAGE_RE",
    "TRANSFORM",
    "decode_color",
    "decode_depth",
    "import_bag",
    "pair_by_time",
    "quaternion_matrix",
    "read_bag_streams",
    "register_depth_to_color",
]
