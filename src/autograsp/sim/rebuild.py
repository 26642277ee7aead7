"""Rebuild a recorded frame's pile from the truth, so grasp trials run on the scene the detector saw.

``truth/objects.parquet`` (written by ``sim.record``) holds one row per frame and log present: the log's
pose (``x_m, y_m, z_m`` metres; quaternion ``qx, qy, qz, qw``, local z = the log's axis) and its shape
(``radius0_m, radius1_m, length_m``; a mixed pile's other kinds also ``kind`` and their shape columns). ``rebuild_scene`` puts the same bodies (``scene.create_body``)
at those poses on the same ground in a fresh DIRECT client and lets them settle briefly;
``render_ids`` draws the instance mask with the recording's camera, and ``instance_iou`` compares it with
the recorded ``truth/seg/NNNN.png``. ``RebuiltPile`` is a rebuilt frame that renders like the recording
(``scene.LogPile.render``: the same lighting and the bark and soil textures that ``pile_textures`` draws
again from the recording's seed), so a pile can be re-rendered after each pick of a clearing run.
Lengths in metres, angles in radians.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pybullet as pb

from autograsp.io.camera import read_camera
from autograsp.io.images import BadInput
from autograsp.io.tables import read_table
from autograsp.core.seeding import rng_for
from autograsp.sim.camera import SimCamera
from autograsp.sim.scene import LogPile, LogSpec, create_body
from autograsp.sim.texture import BarkTexture, GroundTexture, PlainTexture


def spec_of(r) -> LogSpec:
    """The :class:`~autograsp.sim.scene.LogSpec` of one truth row (a namedtuple of ``itertuples``): a log
    from ``radius0_m, radius1_m, length_m``, any other kind from its ``kind`` and shape columns."""
    kind = str(getattr(r, "kind", "log") or "log")
    if kind == "log":
        return LogSpec(int(r.log_id), float(r.radius0_m), float(r.radius1_m), float(r.length_m))
    return LogSpec(
        int(r.log_id),
        float(r.shape_radius0_m),
        float(r.shape_radius1_m),
        float(r.shape_length_m),
        kind=kind,
        size_m=(float(r.size_x_m), float(r.size_y_m), float(r.size_z_m)),
        wall_m=float(r.wall_m),
        upright=bool(r.upright),
    )


POSE_COLUMNS = ("frame", "log_id", "x_m", "y_m", "z_m", "qx", "qy", "qz", "qw", "radius0_m", "radius1_m", "length_m")


@dataclass(frozen=True)
class PileDynamics:
    """Physics of a rebuilt pile; the defaults are the values ``sim.scene.LogPile`` simulates with.

    Attributes
    ----------
    log_friction, ground_friction : float
        Lateral friction coefficients of the logs and of the ground.
    rolling_friction, spinning_friction : float
        The logs' rolling and spinning friction.
    linear_damping, angular_damping : float
        The logs' velocity damping.
    density_kg_m3 : float
        Wood density (kg/m^3); a log's mass is density x pi r^2 x length with r its mean radius.
    settle_s : float
        Simulated time (s) stepped after placing the logs.
    time_step_s : float
        Physics time step (s).
    """

    log_friction: float = 0.8
    ground_friction: float = 0.9
    rolling_friction: float = 0.002
    spinning_friction: float = 0.002
    linear_damping: float = 0.1
    angular_damping: float = 0.3
    density_kg_m3: float = 600.0
    settle_s: float = 0.25
    time_step_s: float = 1 / 240

    def __post_init__(self):
        if not (self.density_kg_m3 > 0 and self.time_step_s > 0 and self.settle_s >= 0):
            raise ValueError("PileDynamics: density_kg_m3 and time_step_s must be positive, settle_s >= 0")


def frame_rows(objects: pd.DataFrame, frame: int, source: str = "truth/objects.parquet") -> pd.DataFrame:
    """The rows of one frame of an objects table, checked, sorted by ``log_id``.

    Raises BadInput naming ``source`` when a column of ``POSE_COLUMNS`` is missing, when the frame has no
    row, when a log appears twice or when a pose or a size is not finite and positive where it must be.
    """
    missing = [c for c in POSE_COLUMNS if c not in objects.columns]
    if missing:
        raise BadInput(f"{source}: missing column(s) {', '.join(missing)}")
    rows = objects[objects["frame"] == frame].sort_values("log_id").reset_index(drop=True)
    if rows.empty:
        raise BadInput(f"{source}: no log in frame {frame}")
    if rows["log_id"].duplicated().any():
        raise BadInput(f"{source}: frame {frame} lists a log twice")
    vals = rows[list(POSE_COLUMNS[2:])].to_numpy(float)
    if not np.all(np.isfinite(vals)):
        raise BadInput(f"{source}: frame {frame} has a non-finite pose or size")
    if (rows[["radius0_m", "radius1_m", "length_m"]].to_numpy() <= 0).any():
        raise BadInput(f"{source}: frame {frame} has a non-positive radius or length")
    return rows


def rebuild_scene(rows: pd.DataFrame, dyn: PileDynamics) -> tuple[int, dict[int, int]]:
    """A fresh DIRECT pybullet client with the ground and the logs of one frame at their recorded poses.

    Parameters
    ----------
    rows : DataFrame
        One frame's rows of ``truth/objects.parquet`` (see ``frame_rows``), columns ``POSE_COLUMNS``.
    dyn : PileDynamics
        Friction, damping, density, settling time and time step.

    Returns
    -------
    client : int
        The pybullet client id; the caller disconnects it (``pybullet.disconnect(client)``).
    bodies : dict
        ``{log_id: body id}``.
    """
    c = pb.connect(pb.DIRECT)
    pb.setGravity(0, 0, -9.81, physicsClientId=c)
    pb.setTimeStep(dyn.time_step_s, physicsClientId=c)
    pb.setPhysicsEngineParameter(deterministicOverlappingPairs=1, physicsClientId=c)
    # the ground of scene.LogPile: a 3 m x 3 m slab whose top face is z = 0
    ground_col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[1.5, 1.5, 0.05], physicsClientId=c)
    ground_vis = pb.createVisualShape(
        pb.GEOM_BOX, halfExtents=[1.5, 1.5, 0.05], rgbaColor=[1, 1, 1, 1], physicsClientId=c
    )
    ground = pb.createMultiBody(0, ground_col, ground_vis, basePosition=[0, 0, -0.05], physicsClientId=c)
    pb.changeDynamics(ground, -1, lateralFriction=dyn.ground_friction, physicsClientId=c)
    bodies: dict[int, int] = {}
    for r in rows.itertuples(index=False):
        spec = spec_of(r)
        b = create_body(
            c,
            spec,
            [r.x_m, r.y_m, r.z_m],
            [r.qx, r.qy, r.qz, r.qw],
            density=dyn.density_kg_m3 if spec.kind == "log" else None,
        )
        pb.changeDynamics(
            b,
            -1,
            lateralFriction=dyn.log_friction,
            rollingFriction=dyn.rolling_friction,
            spinningFriction=dyn.spinning_friction,
            linearDamping=dyn.linear_damping,
            angularDamping=dyn.angular_damping,
            physicsClientId=c,
        )
        bodies[int(r.log_id)] = b
    for _ in range(int(round(dyn.settle_s / dyn.time_step_s))):
        pb.stepSimulation(physicsClientId=c)
    return c, bodies


def render_ids(client: int, camera: SimCamera, bodies: dict[int, int]) -> np.ndarray:
    """Instance mask (H, W) uint16 of the client's scene seen by ``camera``: log id, 0 elsewhere.

    Uses ER_TINY_RENDERER and the camera's OpenGL matrices, as ``scene.LogPile.render`` does.
    """
    view, proj = camera.gl_matrices()
    W, H = camera.intr.width, camera.intr.height
    _, _, _, _, seg = pb.getCameraImage(
        W, H, viewMatrix=view, projectionMatrix=proj, renderer=pb.ER_TINY_RENDERER, shadow=0, physicsClientId=client
    )
    seg = np.asarray(seg, np.int64).reshape(H, W)
    # without the ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX flag the mask holds body ids, -1 for background
    ids = np.zeros((H, W), np.uint16)
    for lid, b in bodies.items():
        ids[seg == b] = lid
    return ids


def instance_iou(rendered: np.ndarray, truth: np.ndarray) -> dict[int, float]:
    """Per-log intersection over union of two instance masks of the same shape.

    Parameters
    ----------
    rendered, truth : ndarray (H, W), integer
        Instance ids, 0 = background.

    Returns
    -------
    dict
        ``{log_id: IoU in [0, 1]}`` for every id visible in ``truth``.

    Examples
    --------
    >>> a = np.array([[1, 1, 0], [2, 2, 0]]); b = np.array([[1, 0, 0], [2, 2, 0]])
    >>> instance_iou(a, b)
    {1: 0.5, 2: 1.0}
    """
    rendered, truth = np.asarray(rendered), np.asarray(truth)
    if rendered.shape != truth.shape:
        raise ValueError(f"instance masks differ in shape: {rendered.shape} vs {truth.shape}")
    out = {}
    for lid in np.unique(truth):
        if lid == 0:
            continue
        a, b = rendered == lid, truth == lid
        out[int(lid)] = float(np.logical_and(a, b).sum() / np.logical_or(a, b).sum())
    return out


def load_frame(seq_dir, frame: int) -> tuple[pd.DataFrame, SimCamera, np.ndarray]:
    """Read what a rebuild of ``frame`` of a simulated sequence needs.

    Returns the frame's rows of ``truth/objects.parquet`` (``frame_rows``), the recording's camera
    (``camera.json`` with its ``T_world_camera``; its near/far planes are SimCamera's, as in ``sim.record``)
    and the recorded instance mask ``truth/seg/NNNN.png`` (H, W) uint16. Raises BadInput naming the file
    on a missing or unusable input. A frame recorded after a ``camera_bumped`` fault was seen from a camera
    that camera.json does not hold: its pose is read from ``truth/camera_poses.json``
    (``sim.record.read_camera_pose``).
    """
    seq = Path(seq_dir)
    obj_path = seq / "truth" / "objects.parquet"
    if not obj_path.is_file():
        raise BadInput(f"{obj_path}: missing truth table (not a simulated recording?)")
    rows = frame_rows(read_table(obj_path), frame, str(obj_path))
    cam_path = seq / "camera.json"
    intr = read_camera(cam_path)
    if intr.T_world_camera is None:
        raise BadInput(f"{cam_path}: no T_world_camera (not a simulated recording?)")
    T = np.asarray(intr.T_world_camera, float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise BadInput(f"{cam_path}: T_world_camera must be a finite 4x4 matrix")
    from autograsp.sim.record import read_camera_pose  # the frame's own pose where the camera was bumped

    T = read_camera_pose(seq, frame, T)
    seg_path = seq / "truth" / "seg" / f"{frame:04d}.png"
    if not seg_path.is_file():
        raise BadInput(f"{seg_path}: missing truth instance mask")
    seg = cv2.imread(str(seg_path), cv2.IMREAD_UNCHANGED)
    if seg is None or seg.ndim != 2 or seg.dtype != np.uint16:
        raise BadInput(f"{seg_path}: truth instance mask must be a single-channel uint16 PNG")
    if seg.shape != (intr.height, intr.width):
        raise BadInput(f"{seg_path}: size {seg.shape[::-1]} differs from camera.json's {intr.width}x{intr.height}")
    return rows, SimCamera(intr, T), seg


def rebuild_iou(seq_dir, frame: int, dyn: PileDynamics) -> dict[int, float]:
    """Rebuild ``frame`` of a simulated sequence, render it and return ``instance_iou`` against its truth."""
    rows, cam, seg = load_frame(seq_dir, frame)
    client, bodies = rebuild_scene(rows, dyn)
    try:
        return instance_iou(render_ids(client, cam, bodies), seg)
    finally:
        pb.disconnect(client)


def pile_textures(
    seed: int, split: str, sequence: str, n_logs: int, kinds: dict[int, str] | None = None
) -> tuple[GroundTexture, dict[int, BarkTexture]]:
    """The textures ``sim.record.simulate_sequence`` drew for a pile: the ground, then logs 1..n_logs.

    ``LogPile`` draws them from ``rng_for(seed, split, sequence, "texture")`` in that order, so with the
    recording's top-level ``seed`` (params ``seed``) they are the recording's textures exactly; with another
    seed they are other bark of the same kind (the RGB then differs from the recorded frames').

    Parameters
    ----------
    seed : int
        The simulation's top-level seed.
    split, sequence : str
        The recording's split and sequence folder name.
    n_logs : int
        Logs in the pile (its frame 0): ids 1..n_logs.
    kinds : dict, optional
        ``{id: kind}`` of a mixed pile (its truth's ``kind`` column): the objects that are not logs get the
        plain textures ``LogPile`` drew for them.
    """
    trng = rng_for(seed, split, sequence, "texture")
    ground = GroundTexture(trng)
    kinds = kinds or {}
    return ground, {
        i: BarkTexture(trng) if kinds.get(i, "log") == "log" else PlainTexture(trng, kinds[i])
        for i in range(1, n_logs + 1)
    }


class RebuiltPile(LogPile):
    """A frame rebuilt from the truth (``rebuild_scene``) that renders, removes and settles like ``LogPile``.

    Parameters
    ----------
    rows : DataFrame
        One frame's rows of ``truth/objects.parquet`` (``frame_rows``).
    dyn : PileDynamics
        Physics of the rebuild.
    ground_texture : GroundTexture
    textures : dict
        ``{log_id: BarkTexture}`` covering every log of ``rows`` (``pile_textures``).

    ``client`` is its own DIRECT pybullet client (``close()`` disconnects it); ``body_of`` maps log ids to
    bodies, as ``execute_grasp`` takes them.
    """

    def __init__(
        self, rows: pd.DataFrame, dyn: PileDynamics, ground_texture: GroundTexture, textures: dict[int, BarkTexture]
    ):
        missing = sorted(set(int(i) for i in rows["log_id"]) - set(textures))
        if missing:
            raise ValueError(f"no texture for log(s) {missing}")
        self.client, bodies = rebuild_scene(rows, dyn)
        self.ground = None  # LogPile keeps its ground's id; nothing here needs it
        self.ground_texture = ground_texture
        self.specs = {int(r.log_id): spec_of(r) for r in rows.itertuples(index=False)}
        self.textures = {i: textures[i] for i in self.specs}
        self.body_of = dict(bodies)
        self.log_of = {b: i for i, b in bodies.items()}
        self.surround = {}  # a rebuilt pile renders with the fixed look: no surroundings, as no tray
