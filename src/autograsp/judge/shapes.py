"""Object shapes of the simulated piles and the truth geometry a grasp needs, for any shape.

Every simulated object is one of :data:`KINDS`, described in its own local frame (metres), the frame its
pybullet body uses and ``truth/objects.parquet`` gives the pose of:

- ``log``: a frustum along local z, ``radius0_m`` at z = -length/2 and ``radius1_m`` at +length/2, drawn
  with :data:`FRUSTUM_SEGMENTS` sides (``sim.scene.frustum_mesh``; pybullet collides with its hull); the
  geometry takes it round (:data:`ROUND_SEGMENTS`), as the log rule of ``validity`` does.
- ``cylinder``: a log without taper (``radius0_m == radius1_m``); standing when local z points up.
- ``box``: ``size_m`` = full extents along local x, y, z, centred on the origin.
- ``bowl``: an open shell along local z, outer radius ``radius0_m`` at the bottom (z = -length/2) and
  ``radius1_m`` at the rim (+length/2), wall ``wall_m`` thick (horizontally), a bottom disc ``wall_m`` thick.
  A cup is a bowl taller than wide. Built from :data:`BOWL_SEGMENTS` oriented wall boxes and a cylinder
  (:func:`bowl_parts`), the same parts the simulator hands pybullet.

Every shape is a union of convex pieces, each a set of half-spaces ``A x <= b`` in the local frame
(:func:`pieces`), so a line's passage through it is a union of intervals (:func:`line_intervals`). The
grasp rule for any shape (:func:`grasp_geometry`) reads them: the object's width between the two contacts
of a parallel-jaw grasp, their normals against the closing axis (antipodal), and whether another part of
the same object stands inside the jaws (a bowl's far wall when the grasp sits in its hollow).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.spatial.transform import Rotation

KINDS = ("log", "cylinder", "box", "bowl")
FRUSTUM_SEGMENTS = 20  # sides of a log's or a cylinder's mesh (sim.scene.frustum_mesh)
OPEN_TO_CAMERA_COS = 0.7  # a bowl opens toward the camera when its axis is within 45 degrees of the view ray
ROUND_SEGMENTS = 180  # sides of the polygon standing for a round surface in the geometry (normals within 1 degree)
BOWL_SEGMENTS = 15  # wall boxes of a bowl (with its bottom, the 16 shapes a pybullet compound holds at most)


@dataclass(frozen=True)
class Shape:
    """One object's shape (metres); the fields a kind does not use are 0.

    ``log``/``cylinder``: radius0_m, radius1_m, length_m. ``box``: size_m. ``bowl``: radius0_m (bottom),
    radius1_m (rim), length_m (height), wall_m.
    """

    kind: str = "log"
    radius0_m: float = 0.0
    radius1_m: float = 0.0
    length_m: float = 0.0
    size_m: tuple = (0.0, 0.0, 0.0)
    wall_m: float = 0.0

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"shape kind {self.kind!r} is not one of {', '.join(KINDS)}")

    @property
    def extents_m(self) -> tuple[float, float, float]:
        """Full extents (m) of the shape's bounding box along local x, y, z."""
        if self.kind == "box":
            return tuple(float(v) for v in self.size_m)
        d = 2 * max(self.radius0_m, self.radius1_m)
        return (d, d, float(self.length_m))

    def volume_m3(self) -> float:
        """Volume (m^3) of the material: a bowl's shell and bottom, a solid for the others."""
        if self.kind == "box":
            return float(np.prod(self.size_m))
        r0, r1, L = self.radius0_m, self.radius1_m, self.length_m
        solid = np.pi * L * (r0 * r0 + r0 * r1 + r1 * r1) / 3
        if self.kind != "bowl":
            return float(solid)
        i0, i1 = max(r0 - self.wall_m, 0.0), max(r1 - self.wall_m, 0.0)
        return float(solid - np.pi * L * (i0 * i0 + i0 * i1 + i1 * i1) / 3 + np.pi * i0 * i0 * self.wall_m)


def shape_of(row) -> Shape:
    """The :class:`Shape` of one row of ``truth/objects.parquet`` (a dict, Series or namedtuple). Rows of
    recordings from before ``sim.objects`` (no ``kind`` column) are logs. A mixed pile's rows state the
    grasp axis in ``radius*_m``/``length_m`` (``sim.record.grasp_axis``) and the shape's own sizes in
    ``shape_radius0_m, shape_radius1_m, shape_length_m``."""
    get = (lambda k, d=0.0: row.get(k, d)) if hasattr(row, "get") else (lambda k, d=0.0: getattr(row, k, d))
    kind = str(get("kind", "log") or "log")
    own = "shape_" if kind != "log" and get("shape_length_m", None) is not None else ""
    return Shape(
        kind=kind,
        radius0_m=float(get(own + "radius0_m")),
        radius1_m=float(get(own + "radius1_m")),
        length_m=float(get(own + "length_m")),
        size_m=(float(get("size_x_m")), float(get("size_y_m")), float(get("size_z_m"))),
        wall_m=float(get("wall_m")),
    )


def _box_planes(half, pos=(0.0, 0.0, 0.0), R=np.eye(3)):
    """Half-spaces (A, b) of a box of half extents ``half`` at ``pos`` with rotation ``R`` (local frame)."""
    axes = np.asarray(R, float).T  # rows: the box's axes
    A = np.concatenate([axes, -axes])
    p = np.asarray(pos, float)
    h = np.asarray(half, float)
    return A, np.concatenate([axes @ p + h, -(axes @ p) + h])


def _prism_planes(r0: float, r1: float, z0: float, z1: float, n: int, phase: float = 0.0):
    """Half-spaces of an n-sided frustum along z from z0 (radius r0 at the vertices) to z1 (radius r1)."""
    a = phase + 2 * np.pi * np.arange(n) / n
    v0 = np.stack([r0 * np.cos(a), r0 * np.sin(a), np.full(n, z0)], 1)
    v1 = np.stack([r1 * np.cos(a), r1 * np.sin(a), np.full(n, z1)], 1)
    A, b = [[0, 0, -1.0], [0, 0, 1.0]], [-z0, z1]
    for i in range(n):
        j = (i + 1) % n
        nrm = np.cross(v0[j] - v0[i], v1[i] - v0[i])
        nrm /= np.linalg.norm(nrm)
        if nrm @ v0[i] < 0:
            nrm = -nrm
        A.append(nrm)
        b.append(float(nrm @ v0[i]))
    return np.asarray(A, float), np.asarray(b, float)


def bowl_parts(shape: Shape) -> list[dict]:
    """The rigid parts of a bowl in its local frame: ``BOWL_SEGMENTS`` wall boxes and a bottom cylinder.

    Each part: ``type`` ("box" with ``half`` extents, or "cylinder" with ``radius`` and ``length``, along
    its z; the other type's fields are 0), ``pos`` (m) and ``quat`` (x, y, z, w). The walls lean out by atan((r1 - r0) / length); each box
    is as wide as the rim's segment, so neighbours overlap a little lower down.
    """
    r0, r1, L, t = shape.radius0_m, shape.radius1_m, shape.length_m, shape.wall_m
    lean = np.arctan2(r1 - r0, L)
    slant = L / np.cos(lean)
    r_mid = (r0 + r1) / 2 - t / 2
    half = (t * np.cos(lean) / 2, r1 * np.tan(np.pi / BOWL_SEGMENTS) * 1.02, slant / 2)
    parts = []
    for i in range(BOWL_SEGMENTS):
        a = 2 * np.pi * i / BOWL_SEGMENTS
        R = Rotation.from_euler("ZY", [a, lean]).as_matrix()  # turn about z, then lean about its own tangent
        parts.append(
            dict(
                type="box",
                half=half,
                radius=0.0,
                length=0.0,
                pos=(r_mid * np.cos(a), r_mid * np.sin(a), 0.0),
                quat=tuple(Rotation.from_matrix(R).as_quat()),
            )
        )
    parts.append(
        dict(
            type="cylinder",
            half=(0.0, 0.0, 0.0),
            radius=max(r0 - t / 2, t),
            length=t,
            pos=(0.0, 0.0, -L / 2 + t / 2),
            quat=(0.0, 0.0, 0.0, 1.0),
        )
    )
    return parts


@lru_cache(maxsize=4096)
def pieces(shape: Shape) -> tuple:
    """The shape as convex pieces: a tuple of ``(A (m, 3), b (m,))`` half-space sets, ``A x <= b`` inside,
    in the local frame (m). A log, cylinder or box is one piece; a bowl is ``BOWL_SEGMENTS + 1``."""
    if shape.kind in ("log", "cylinder"):
        L = shape.length_m
        return (_prism_planes(shape.radius0_m, shape.radius1_m, -L / 2, L / 2, ROUND_SEGMENTS),)
    if shape.kind == "box":
        return (_box_planes(np.asarray(shape.size_m, float) / 2),)
    out = []
    for p in bowl_parts(shape):
        R = Rotation.from_quat(p["quat"]).as_matrix()
        if p["type"] == "box":
            out.append(_box_planes(p["half"], p["pos"], R))
        else:
            z = p["pos"][2]
            out.append(
                _prism_planes(p["radius"], p["radius"], z - p["length"] / 2, z + p["length"] / 2, ROUND_SEGMENTS)
            )
    return tuple(out)


@lru_cache(maxsize=4096)
def _stacked(shape: Shape) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`pieces` as one plane array: A (P, 3), b (P,), and each piece's first row (for reduceat)."""
    parts = pieces(shape)
    starts = np.cumsum([0] + [len(b) for _, b in parts[:-1]])
    return np.concatenate([A for A, _ in parts]), np.concatenate([b for _, b in parts]), starts


def line_intervals(shape: Shape, origin, direction) -> list[tuple[float, float, np.ndarray, np.ndarray]]:
    """Where the line ``origin + s direction`` (local frame, m) runs inside ``shape``'s pieces, merged into
    connected intervals.

    Returns a list sorted by ``s_lo`` of ``(s_lo, s_hi, n_lo, n_hi)``: the interval (in units of
    ``direction``'s length) and the outward unit normals (local frame) of the faces it enters and leaves
    by. Empty when the line misses.

    >>> box = Shape("box", size_m=(0.2, 0.1, 0.1))
    >>> [(round(lo, 3), round(hi, 3), n_lo.tolist()) for lo, hi, n_lo, _ in line_intervals(box, [-1, 0, 0], [1, 0, 0])]
    [(0.9, 1.1, [-1.0, -0.0, -0.0])]
    """
    A, b, starts = _stacked(shape)
    o = np.asarray(origin, float)
    d = np.asarray(direction, float)
    num, den = b - A @ o, A @ d
    with np.errstate(divide="ignore", invalid="ignore"):
        s = num / den
    enter, leave = den < -1e-12, den > 1e-12
    parallel_out = (~enter & ~leave) & (num < 0)
    s_in = np.where(enter, s, -np.inf)
    s_out = np.where(leave, s, np.inf)
    lo = np.maximum.reduceat(s_in, starts)
    hi = np.minimum.reduceat(s_out, starts)
    out_par = np.logical_or.reduceat(parallel_out, starts)
    ok = (lo < hi) & np.isfinite(lo) & np.isfinite(hi) & ~out_par
    raw = []
    ends = np.append(starts[1:], len(b))
    for k in np.flatnonzero(ok):
        a0, a1 = starts[k], ends[k]
        n_lo = A[a0 + int(np.argmax(s_in[a0:a1]))]
        n_hi = A[a0 + int(np.argmin(s_out[a0:a1]))]
        raw.append((float(lo[k]), float(hi[k]), _unit(n_lo), _unit(n_hi)))
    raw.sort(key=lambda t: t[0])
    merged: list[list] = []
    for lo_k, hi_k, n_lo, n_hi in raw:
        if merged and lo_k <= merged[-1][1] + 1e-9:
            if hi_k > merged[-1][1]:
                merged[-1][1], merged[-1][3] = hi_k, n_hi
        else:
            merged.append([lo_k, hi_k, n_lo, n_hi])
    return [tuple(m) for m in merged]


@dataclass(frozen=True)
class GraspGeometry:
    """What the truth says of one grasp on one object (:func:`grasp_geometry`).

    Attributes
    ----------
    width_px : float
        The object's width between the two contacts, measured along their mean normal, in px at the
        contacts' depth: the opening a grasp there needs (NaN where the ray misses the object).
    angle_err_deg : float
        The larger angle (degrees, 0..90) between the closing axis and a contact's normal (0: antipodal).
    blocked : bool
        Another part of the same object lies inside the open jaws at or above the contacts' depth.
    depth_m : float
        Camera depth (m) of the contacts' midpoint.
    """

    width_px: float
    angle_err_deg: float
    blocked: bool
    depth_m: float


def grasp_geometry(
    shape: Shape,
    R_cam_obj,
    t_cam_obj,
    intr: tuple[float, float, float, float],
    x: float,
    y: float,
    theta_deg: float,
    h_px: float,
    samples: int = 25,
) -> GraspGeometry:
    """Truth geometry of an image grasp ``(x, y, theta, h)`` on one object, for any shape.

    A bowl or cup that opens toward the camera (its axis within 45 degrees of the ray) is judged as a shell
    (``_bowl_geometry``: by its wall or around its rim); on its side or upside down, as the solid frustum
    of its outer surface (the jaws close around it). Otherwise the approach follows the camera ray through
    (x, y); the closing axis c is the camera-frame direction
    (cos theta, sin theta, 0) (x right, y down, as the image). Over ``samples`` depths through the first
    stretch of the ray inside the object, the line through the ray point along c crosses the object in
    intervals; the one holding the ray point is the material the jaws close on, and the depth where it is
    widest is the grasp's (the jaws must straddle the widest part: a log's axis, a box's whole side).
    There the width is the interval's length times |c . n| with n the unit mean of the two contact normals
    in the image plane (a log's diameter at any closing angle, a box's side), ``angle_err_deg`` the larger
    angle between c and either normal in the image plane (the lean of a bowl's wall along the approach
    does not count), and ``blocked`` whether another interval of the object comes within the jaws' half
    opening ``h_px / 2`` (at that depth's scale) at any depth from the object's top down to the grasp's.

    Parameters
    ----------
    shape : Shape
    R_cam_obj, t_cam_obj : (3, 3), (3,)
        The object's pose in the camera frame: x_cam = R x_obj + t (m).
    intr : (fx, fy, cx, cy)
        Pinhole intrinsics, px.
    x, y, theta_deg, h_px : float
        The grasp's centre (px), closing angle (degrees, image) and opening (px).
    samples : int
        Depths sampled through the ray's first interval.

    Examples
    --------
    A box 4 cm x 10 cm x 3 cm 0.5 m in front of the camera: closing across its 4 cm side at its centre
    needs 4 cm = 40 px at fx 500 (top at 0.485 m, contacts at 0.5 m); closing along it needs 10 cm.

    >>> box = Shape("box", size_m=(0.04, 0.10, 0.03))
    >>> g = grasp_geometry(box, np.eye(3), [0, 0, 0.5], (500.0, 500.0, 100.0, 100.0), 100, 100, 0.0, 52)
    >>> round(g.width_px, 1), round(g.angle_err_deg, 1), g.blocked
    (40.0, 0.0, False)
    >>> round(grasp_geometry(box, np.eye(3), [0, 0, 0.5], (500.0, 500.0, 100.0, 100.0), 100, 100, 90.0, 130).width_px)
    100
    """
    fx, fy, cx, cy = intr
    R = np.asarray(R_cam_obj, float)
    t = np.asarray(t_cam_obj, float)
    ray = np.array([(x - cx) / fx, (y - cy) / fy, 1.0])  # z-depth parameter: the point at depth s is s * ray
    th = np.deg2rad(theta_deg)
    c_cam = np.array([np.cos(th), np.sin(th), 0.0])
    # the ray in the object's frame
    o_l = R.T @ (-t)
    ray_l = R.T @ ray
    c_l = R.T @ c_cam
    along = line_intervals(shape, o_l, ray_l)
    nan = GraspGeometry(float("nan"), float("nan"), False, float("nan"))
    along = [a for a in along if a[1] > 1e-6]
    if not along:
        return nan
    if shape.kind == "bowl":
        if float(R[:, 2] @ _unit(ray)) < -OPEN_TO_CAMERA_COS:
            return _bowl_geometry(shape, R, t, o_l + max(along[0][0], 1e-6) * ray_l, c_cam, fx, h_px)
        # a bowl or cup on its side or upside down is taken around its outside, as the frustum it fills
        return grasp_geometry(
            Shape("log", shape.radius0_m, shape.radius1_m, shape.length_m), R, t, intr, x, y, theta_deg, h_px, samples
        )
    z_in, z_out = max(along[0][0], 1e-6), along[0][1]
    found = []
    for z in z_in + (np.arange(samples) + 0.5) / samples * (z_out - z_in):
        p = o_l + z * ray_l
        for lo, hi, n_lo, n_hi in line_intervals(shape, p, c_l):
            if lo <= 0 <= hi:
                found.append((lo, hi, n_lo, n_hi, z))
                break
    if not found:
        return nan
    # the widest crossing; where it is as wide over a range of depths (a box's side), the middle of that range
    widths = np.array([f[1] - f[0] for f in found])
    wide = np.flatnonzero(widths >= widths.max() * (1 - 1e-3))
    best = found[int(wide[len(wide) // 2])]
    best = (*best[:4], float(np.mean([found[i][4] for i in wide])))
    lo, hi, n_lo, n_hi, z = best
    # the contact normals seen in the image (a wall that leans along the approach still pinches)
    flat = [_image_dir(R @ (o_l + z * ray_l + sv * c_l) + t, R @ m, fx) for sv, m in ((lo, n_lo), (hi, n_hi))]
    n = _unit(flat[1] - flat[0])
    width_m = (hi - lo) * abs(float(c_cam @ n))
    z_mid = z
    ang = [np.degrees(np.arccos(min(1.0, abs(float(c_cam @ m))))) for m in flat]
    # another part of the object inside the open jaws, from above the object down to the grasp's depth:
    # a line crosses a convex shape once, so two crossings within the jaws are two parts (a hollow's walls)
    blocked = False
    top = z - float(np.linalg.norm(shape.extents_m))
    for zz in np.linspace(max(top, 1e-3), z, samples):
        half_m = h_px / 2 * zz / fx
        inside = [
            1 for a_lo, a_hi, _, _ in line_intervals(shape, o_l + zz * ray_l, c_l) if a_hi > -half_m and a_lo < half_m
        ]
        if len(inside) >= 2:
            blocked = True
            break
    return GraspGeometry(float(width_m * fx / z_mid), float(max(ang)), blocked, float(z_mid))


def _bowl_geometry(
    shape: Shape, R: np.ndarray, t: np.ndarray, p: np.ndarray, c_cam: np.ndarray, fx: float, h_px: float
) -> GraspGeometry:
    """:func:`grasp_geometry` of a bowl or cup, from the point ``p`` (local frame) where the ray meets it,
    taken as the round shell it stands for (its wall boxes only locate the point).

    On the wall or the rim (``p`` within a wall's thickness of the outer surface): the jaws pinch the wall,
    width = ``wall_m``, normal = the radial direction at ``p`` (seen in the image plane). In the hollow: the
    jaws must close around the whole rim, width = its outer diameter, and they are ``blocked`` unless they
    open wider than it (their half opening at the rim's depth is more than the rim's radius).
    """
    r0, r1, L, wall = shape.radius0_m, shape.radius1_m, shape.length_m, shape.wall_m
    r_out = r0 + (r1 - r0) * (float(np.clip(p[2] / L + 0.5, 0, 1)))
    rho = float(np.hypot(p[0], p[1]))
    z = float((R @ p + t)[2])
    if rho >= r_out - wall - 1e-3:
        flat = _image_dir(R @ p + t, R @ np.array([p[0], p[1], 0.0]), fx)
        ang = float(np.degrees(np.arccos(min(1.0, abs(float(c_cam @ flat))))))
        return GraspGeometry(float(wall * fx / z), ang, False, z)
    rim = float((R @ np.array([0.0, 0.0, L / 2]) + t)[2])
    return GraspGeometry(float(2 * r1 * fx / rim), 0.0, bool(h_px / 2 * rim / fx <= r1), rim)


def _image_dir(P: np.ndarray, v: np.ndarray, fx: float) -> np.ndarray:
    """Unit image direction (x right, y down; square pixels) of the 3-D direction ``v`` at the camera-frame
    point ``P``: the derivative of the pinhole projection, as (cos, sin, 0) so that it compares with c."""
    du = v[0] * P[2] - P[0] * v[2]
    dv = v[1] * P[2] - P[1] * v[2]
    return _unit(np.array([du, dv, 0.0]))


def _unit(v: np.ndarray) -> np.ndarray:
    return v / max(float(np.linalg.norm(v)), 1e-12)


def pose_in_camera(row, T_world_camera) -> tuple[np.ndarray, np.ndarray]:
    """(R, t) of an object in the camera frame from its truth row (``x_m, y_m, z_m``, quaternion ``qx, qy,
    qz, qw`` in the world) and the frame's 4x4 ``T_world_camera``."""
    get = row.get if hasattr(row, "get") else (lambda k: getattr(row, k))
    Rw = Rotation.from_quat([get("qx"), get("qy"), get("qz"), get("qw")]).as_matrix()
    tw = np.array([get("x_m"), get("y_m"), get("z_m")], float)
    T = np.asarray(T_world_camera, float)
    Rc, tc = T[:3, :3], T[:3, 3]
    return Rc.T @ Rw, Rc.T @ (tw - tc)
