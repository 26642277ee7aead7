"""RealSense ``.bag`` geometry: the depth stream registered to the colour stream.

librealsense records the depth stream unregistered, with each stream's ``info/camera_info`` intrinsics
and ``tf/<group>`` extrinsics to the group's reference stream, and the depth unit as the option
``Depth Units``. :func:`realsense_plan` reads these from the bag's first messages;
:func:`register_depth_to_color` (pure) moves each depth frame into the colour camera. Lens distortion is
ignored (the D400 colour and depth streams are recorded rectified or with negligible distortion).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from autograsp.io.bag.decode import TRANSFORM, decode_depth, info_K
from autograsp.io.bag.topics import RS_IMAGE_RE, First, rs_prefix
from autograsp.io.errors import BadInput

#: librealsense's Z16 unit when a bag does not record the "Depth Units" option (its documented default).
REALSENSE_DEFAULT_DEPTH_UNITS_M = 0.001


def _pixel_span(lo_f: np.ndarray, hi_f: np.ndarray, centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Integer pixel centres inside ``[lo_f, hi_f)`` along one axis: ``(first, count - 1)``, int64.

    At least the pixel nearest ``centre`` (an interval that holds no centre), at most 8 pixels.
    """
    lo = np.ceil(lo_f)
    hi = np.ceil(hi_f) - 1
    empty = hi < lo
    lo = np.where(empty, np.round(centre), lo)
    hi = np.where(empty, lo, np.minimum(hi, lo + 7))
    return lo.astype(np.int64), (hi - lo).astype(np.int64)


def register_depth_to_color(
    depth_m: np.ndarray,
    K_depth: np.ndarray,
    K_color: np.ndarray,
    T_color_depth: np.ndarray,
    color_size: tuple[int, int],
) -> np.ndarray:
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
        (x0, nx), (y0, ny) = (
            _pixel_span(np.minimum(a, b), np.maximum(a, b), c) for a, b, c in ((xa, xb, xc), (ya, yb, yc))
        )
        for dy in range(int(ny.max()) + 1):
            for dx in range(int(nx.max()) + 1):
                x = x0 + dx
                y = y0 + dy
                m = (dx <= nx) & (dy <= ny) & (x >= 0) & (x < wc) & (y >= 0) & (y < hc)
                np.minimum.at(out, y[m] * wc + x[m], zc[m])
    out[~np.isfinite(out)] = 0.0
    return out.reshape(hc, wc).astype(np.float32)


def quaternion_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    """Quaternion (x, y, z, w), normalised first -> (3, 3) rotation matrix (``scipy.spatial.transform``).

    >>> np.round(quaternion_matrix(0, 0, 1, 1), 6).tolist()      # 90 degrees about z
    [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    """
    try:
        return Rotation.from_quat([x, y, z, w]).as_matrix()
    except ValueError as e:
        raise ValueError(f"quaternion ({x}, {y}, {z}, {w}): {e}") from e


def transform_matrix(msg) -> np.ndarray:
    """A ``geometry_msgs/Transform`` -> (4, 4) rigid transform, metres."""
    T = np.eye(4)
    r = msg.rotation
    T[:3, :3] = quaternion_matrix(r.x, r.y, r.z, r.w)
    T[:3, 3] = [msg.translation.x, msg.translation.y, msg.translation.z]
    return T


def stream_transform(path: Path, topics, first: First, prefix: str) -> tuple[str, np.ndarray]:
    """The ``(group, T_ref_stream 4x4)`` recorded on ``<prefix>/tf/<group>`` (the first such topic)."""
    tfs = sorted(t for t, mt in topics.items() if t.startswith(prefix + "/tf/") and mt == TRANSFORM)
    if not tfs:
        raise BadInput(f"{path}: RealSense stream {prefix} has no extrinsics ({prefix}/tf/N)")
    return tfs[0].rsplit("/", 1)[1], transform_matrix(first(tfs[0])[1])


def depth_units(path: Path, topics, first: First, depth_topic: str) -> float:
    """Metres per unit of the RealSense depth stream (its sensor's ``Depth Units`` option, else 1 mm)."""
    m = RS_IMAGE_RE.match(depth_topic)
    units_t = f"/device_{m.group(1)}/sensor_{m.group(2)}/option/Depth Units/value"
    if units_t in topics:
        units = float(first(units_t)[1].data)
    else:
        warnings.warn(
            f"{path}: no {units_t}; using librealsense's default depth unit {REALSENSE_DEFAULT_DEPTH_UNITS_M} m",
            stacklevel=4,
        )
        units = REALSENSE_DEFAULT_DEPTH_UNITS_M
    if not units > 0:
        raise BadInput(f"{path}: {units_t} = {units}, must be positive")
    return units


def realsense_plan(path: Path, topics, first: First, rgb_topic: str, depth_topic: str) -> dict:
    """What registering a RealSense depth stream needs: ``units`` (m), ``K_depth`` (3x3, px) and
    ``T_color_depth`` (4x4, depth camera frame -> colour camera frame, metres).

    The first depth message is decoded once, so an unsupported encoding fails here, before any frame.
    """
    dprefix = rs_prefix(depth_topic)
    dinfo_t = dprefix + "/info/camera_info"
    if dinfo_t not in topics:
        raise BadInput(f"{path}: RealSense depth stream has no intrinsics ({dinfo_t})")
    dinfo = first(dinfo_t)[1]
    units = depth_units(path, topics, first, depth_topic)
    if not RS_IMAGE_RE.match(rgb_topic):
        raise BadInput(f"{path}: RealSense depth {depth_topic} needs a RealSense colour stream, got {rgb_topic}")
    gd, T_ref_depth = stream_transform(path, topics, first, dprefix)
    gc, T_ref_color = stream_transform(path, topics, first, rs_prefix(rgb_topic))
    if gd != gc:
        raise BadInput(f"{path}: depth and colour extrinsics refer to different groups ({gd} vs {gc})")
    dmt, dmsg = first(depth_topic)
    decode_depth(dmsg, dmt, f"{path}:{depth_topic}", units)
    return {"units": units, "K_depth": info_K(dinfo), "T_color_depth": np.linalg.inv(T_ref_color) @ T_ref_depth}
