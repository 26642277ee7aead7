"""Simulate one recording: build a pile, clear it one free log at a time, write the DESIGN.md layout.

The pile is ``SimConfig.pile`` (``sim.pile``): ``scatter``, ``logs_min``..``logs_max`` logs dropped over a
square of half-width ``spread_m``, or ``heap``, a heap of ``heap.logs_min``..``heap.logs_max`` logs most of
which lie on another (``build_pile``, ``scene.LogPile``).

Faults injected at the rates given (train split only): ``two_removed`` (two logs taken in one step),
``nothing_removed`` (a frame saved with nothing taken), ``camera_bumped`` (the camera shifts or turns a
little before the frame is saved, and stays there). ``truth/steps.parquet`` has one row per frame with the
fault of the step that produced it; ``truth/objects.parquet`` one row per frame and log present.
camera.json's ``T_world_camera`` is the camera of frame 0; a sequence whose camera was bumped also has
``truth/camera_poses.json``, the pose of every frame (:func:`write_camera_poses`, read by
``sim.rebuild.load_frame``).

The depth sensor is ``SimConfig.sensor`` (see ``sim/sensor.py``): ``d435``, ``tof`` and ``ideal`` write
uint16 depth at ``depth_scale_m``; ``normalised8`` writes 16-bit PNGs holding 0..255 and marks camera.json
with ``"depth_encoding": "linear8"``, ``depth_min_m``, ``depth_max_m`` (``io/depthcodec.py``), its
``depth_scale_m`` being the step.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from autograsp.core import rect as R
from autograsp.judge import reference
from autograsp.config import DomainParams, HeapParams, MixedParams, RGBDriftParams
from autograsp.config.sensor import SensorBlocks
from autograsp.io.atomic import write_text_atomic
from autograsp.io.camera import Camera
from autograsp.io.truth import CAMERA_POSES, read_camera_pose, visible_axis_positions  # noqa: F401 (sim.rebuild)
from autograsp.io.depthcodec import encode_depth
from autograsp.io.images import write_png, write_rgb
from autograsp.io.labelformats import write_cornell
from autograsp.io.tables import write_table
from autograsp.core.seeding import rng_for
from autograsp.sim.camera import SimCamera, look_at
from autograsp.sim.domain import apply_camera, draw_look, look_dict, randomised
from autograsp.sim.scene import LogPile, LogSpec, resting_share
from autograsp.sim import sensor as S
from autograsp.sim.sensor import SENSORS, NoiseModel

FAULTS = ("none", "two_removed", "nothing_removed", "camera_bumped")
PILES = ("scatter", "heap")


@dataclass(frozen=True)
class SimConfig(SensorBlocks):
    """One split's simulator settings, built from the ``sim`` params block by
    :func:`autograsp.sim.pipeline.config_from_params`.

    The fields down to ``heap`` are the block's keys, without defaults here (theirs are
    :class:`~autograsp.config.SimParams`', written nowhere else); the split decides ``eye`` (``sim.train_eye`` / ``sim.test_eye``), the fault
    rates (``sim.faults.*`` on the train split, 0 on the test split) and ``manual_logs`` (``next`` on the test
    split). The fields after ``heap`` are the simulator's own, not params keys: the camera's size and
    intrinsics (px), what it looks at (m, world), the bump magnitudes and manual labels per log.
    """

    seed: int
    pile: str  # scatter (logs_min..logs_max over spread_m) | heap (``heap``, sim.heap)
    logs_min: int
    logs_max: int
    radius_m: tuple
    length_m: tuple
    taper: float  # largest relative radius loss from one end to the other
    spread_m: float
    depth_scale_m: float
    eye: tuple
    p_two_removed: float
    p_nothing_removed: float
    p_camera_bumped: float
    jaw_width_m: float
    manual_open_factor: float
    manual_logs: str  # next: the log(s) removed next | free: every visible free log (sim.manual_logs)
    sensor: str  # d435 | tof | normalised8 | ideal (sim.sensor)
    noise: NoiseModel  # the ideal sensor (sim.noise_sigma0_m, noise_k_per_m, random_dropout)
    # d435, tof, normalised8 ...: the per-profile blocks, from SensorBlocks (config/sensor.py)
    rgb_drift: RGBDriftParams
    heap: HeapParams
    objects: str  # logs | mixed (sim.objects)
    mixed: MixedParams  # sim.mixed
    domain: DomainParams  # sim.domain: a look drawn per pile (sim/domain.py)
    width: int = 640
    height: int = 480
    fx: float = 615.0
    fy: float = 615.0
    target: tuple = (0.0, 0.0, 0.0)
    bump_shift_m: tuple = (0.006, 0.02)
    bump_rot_deg: tuple = (0.5, 2.0)
    manual_per_object: int = 5

    def __post_init__(self):
        if self.sensor not in SENSORS:
            raise ValueError(f"sensor {self.sensor!r} is not one of {', '.join(SENSORS)}")
        if self.pile not in PILES:
            raise ValueError(f"pile {self.pile!r} is not one of {', '.join(PILES)}")

    def depth_encoding(self) -> dict:
        """The camera.json fields that say how depth/NNNN.png encodes metres (io/depthcodec.py)."""
        return S.depth_encoding(self)

    def camera(self) -> SimCamera:
        intr = Camera(
            self.width, self.height, self.fx, self.fy, (self.width - 1) / 2, (self.height - 1) / 2, self.depth_scale_m
        )
        return SimCamera(intr, look_at(self.eye, self.target))


def sense_frame(
    cfg: SimConfig,
    rgb: np.ndarray,
    clean_m: np.ndarray,
    fx: float,
    rng: np.random.Generator,
    rgb_rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """One rendered frame through the configured sensor -> (RGB uint8 (H, W, 3), stored depth uint16 (H, W)).

    ``rng`` draws the depth noise and holes, ``rgb_rng`` the colour drift; both seeded per frame. The stored
    depth decodes to metres by ``cfg.depth_encoding()`` (``io/depthcodec.decode_depth``).
    """
    rgb_out, depth = S.sense(cfg, rgb, clean_m, fx, rng, rgb_rng)
    return rgb_out, encode_depth(depth, cfg.depth_encoding())


def _write_json(path: Path, d: dict) -> None:
    write_text_atomic(path, json.dumps(d, indent=2) + "\n")


def draw_fault(u: float, cfg: SimConfig, n_candidates: int) -> str:
    """The fault of one step from a uniform draw ``u`` in [0, 1): ``two_removed`` below ``p_two_removed``,
    ``nothing_removed`` in the next ``p_nothing_removed``, ``camera_bumped`` in the next ``p_camera_bumped``,
    else ``none``. A ``two_removed`` draw with fewer than two logs to take is ``none`` (one log taken), never
    another fault: each fault keeps its own rate.

    >>> from autograsp.sim.pipeline import config_from_params
    >>> cfg = config_from_params(p_two_removed=0.1, p_nothing_removed=0.1, p_camera_bumped=0.1)
    >>> [draw_fault(u, cfg, 3) for u in (0.05, 0.15, 0.25, 0.5)]
    ['two_removed', 'nothing_removed', 'camera_bumped', 'none']
    >>> draw_fault(0.05, cfg, 1)
    'none'
    """
    p2, p0, pb = cfg.p_two_removed, cfg.p_nothing_removed, cfg.p_camera_bumped
    if u < p2:
        return "two_removed" if n_candidates >= 2 else "none"
    if u < p2 + p0:
        return "nothing_removed"
    return "camera_bumped" if u < p2 + p0 + pb else "none"


def write_camera_poses(seq_dir, poses: list) -> None:
    """Write ``truth/camera_poses.json``, ``{"frames": [{"frame": k, "T_world_camera": 4x4}, ...]}`` (every
    frame, metres), when the camera moved during the recording (a ``camera_bumped`` fault); else nothing:
    camera.json's ``T_world_camera`` (frame 0's pose) then holds for every frame."""
    if all(np.array_equal(T, poses[0]) for T in poses[1:]):
        return
    frames = [{"frame": k, "T_world_camera": np.asarray(T).round(6).tolist()} for k, T in enumerate(poses)]
    _write_json(Path(seq_dir) / CAMERA_POSES, {"frames": frames})


def _bumped(cam: SimCamera, rng: np.random.Generator, cfg: SimConfig) -> SimCamera:
    shift = rng.normal(size=3)
    shift *= rng.uniform(*cfg.bump_shift_m) / np.linalg.norm(shift)
    ax = rng.normal(size=3)
    ax /= np.linalg.norm(ax)
    ang = np.deg2rad(rng.uniform(*cfg.bump_rot_deg))
    K = np.array([[0, -ax[2], ax[1]], [ax[2], 0, -ax[0]], [-ax[1], ax[0], 0]])
    Rm = np.eye(3) + np.sin(ang) * K + (1 - np.cos(ang)) * K @ K
    T = cam.T_world_camera.copy()
    T[:3, :3] = T[:3, :3] @ Rm
    T[:3, 3] += shift
    return SimCamera(cam.intr, T, cam.near, cam.far)


def grasp_axis(pile: LogPile, lid: int) -> tuple[np.ndarray, float, float, float]:
    """(unit axis in the world, radius0, radius1, length) of object ``lid`` as the truth table states it:
    the axis along which its grasps line up, the half opening across it at each end, and its length along it.

    A log or cylinder: its own axis and radii. A box: of its two axes nearest horizontal (the third is the
    approach from above), the longer is the axis and half the shorter the radius. A bowl or cup: its axis
    (upright) and its outer radii at the bottom and the rim, length its height.
    """
    s = pile.specs[lid]
    Rm = pile.rotation(lid)
    if s.kind != "box":
        return Rm[:, 2], s.radius0, s.radius1, s.length
    up = int(np.argmax(np.abs(Rm[2, :])))
    flat = [k for k in range(3) if k != up]
    a, b = sorted(flat, key=lambda k: -s.size_m[k])
    return Rm[:, a], s.size_m[b] / 2, s.size_m[b] / 2, s.size_m[a]


def _log_rows(pile: LogPile, cam: SimCamera, ids: np.ndarray, frame: int, free: set, kinds: bool = False) -> list[dict]:
    """The truth rows of one frame, one per object present; ``kinds`` (a mixed pile) adds each object's
    ``kind``, ``size_x_m, size_y_m, size_z_m`` (a box's extents), ``wall_m``, ``upright``, and ``mesh_id``
    -1 and ``mesh_scale`` 0 (the columns of the removed random_urdfs blobs, kept so that a mixed pile's table
    keeps its bytes) (a log pile's
    table keeps its columns, so its bytes stay those of before ``sim.objects``)."""
    rows = []
    counts = np.bincount(ids.ravel(), minlength=max(pile.specs) + 1)
    for lid in pile.present:
        pos, q = pile.pose(lid)
        s = pile.specs[lid]
        axis, r0, r1, length = (
            grasp_axis(pile, lid) if kinds else (pile.rotation(lid)[:, 2], s.radius0, s.radius1, s.length)
        )
        ends = np.stack([pos - axis * length / 2, pos + axis * length / 2])
        uv, z = cam.project(np.vstack([pos[None], ends]))
        d = uv[2] - uv[1]
        row = dict(
            frame=frame,
            log_id=lid,
            x_m=pos[0],
            y_m=pos[1],
            z_m=pos[2],
            qx=q[0],
            qy=q[1],
            qz=q[2],
            qw=q[3],
            axis_x=axis[0],
            axis_y=axis[1],
            axis_z=axis[2],
            radius_m=(r0 + r1) / 2,
            radius0_m=r0,
            radius1_m=r1,
            length_m=length,
            u_px=uv[0, 0],
            v_px=uv[0, 1],
            z_cam_m=z[0],
            u0_px=uv[1, 0],
            v0_px=uv[1, 1],
            u1_px=uv[2, 0],
            v1_px=uv[2, 1],
            z0_cam_m=z[1],
            z1_cam_m=z[2],
            axis_angle_deg=float(R.wrap_angle(np.rad2deg(np.arctan2(d[1], d[0])))),
            diameter_px=2 * (r0 + r1) / 2 * cam.intr.fx / z[0],
            visible_px=int(counts[lid]),
            free=lid in free,
        )
        if kinds:
            row.update(
                kind=s.kind,
                size_x_m=float(s.size_m[0]),
                size_y_m=float(s.size_m[1]),
                size_z_m=float(s.size_m[2]),
                wall_m=float(s.wall_m),
                upright=bool(s.upright),
                shape_radius0_m=float(s.radius0),
                shape_radius1_m=float(s.radius1),
                shape_length_m=float(s.length),
                mesh_id=-1,
                mesh_scale=0.0,
            )
        rows.append(row)
    return rows


def manual_rects(row: dict, ids: np.ndarray, cam: SimCamera, cfg: SimConfig) -> np.ndarray:
    """Reference rectangles of one object from the truth: for a log, a lying cylinder or a box, centres on
    the projected grasp axis (``grasp_axis``) where the object is visible, closing axis normal to it,
    opening = true apparent width x ``manual_open_factor``; a standing cylinder and a bowl or cup are taken
    from above by their top (``top_rects``)."""
    if reference.upright_round(row):
        return top_rects(row, ids, cam, cfg.manual_per_object, cfg.jaw_width_m, cfg.manual_open_factor)
    p0 = np.array([row["u0_px"], row["v0_px"]])
    p1 = np.array([row["u1_px"], row["v1_px"]])
    pick = visible_axis_positions(row, ids, cfg.manual_per_object)
    if pick is None:
        return np.zeros((0, 5))
    centres = p0[None] + pick[:, None] * (p1 - p0)[None]
    # depth of the axis point under each centre, for the apparent diameter and jaw width there
    axis_pts = (
        np.array([row["x_m"], row["y_m"], row["z_m"]])[None]
        + (pick - 0.5)[:, None] * row["length_m"] * np.array([row["axis_x"], row["axis_y"], row["axis_z"]])[None]
    )
    _, z = cam.project(axis_pts)
    taper = row["radius0_m"] + (row["radius1_m"] - row["radius0_m"]) * pick
    diam = 2 * taper * cam.intr.fx / z
    theta = np.full(len(pick), float(R.normal_angle(row["axis_angle_deg"])))
    w = cfg.jaw_width_m * cam.intr.fx / z
    return np.stack([centres[:, 0], centres[:, 1], theta, w, diam * cfg.manual_open_factor], 1)


def top_rects(row, ids: np.ndarray, cam: SimCamera, n: int, jaw_width_m: float, open_factor: float) -> np.ndarray:
    """:func:`autograsp.judge.reference.top_rects` seen by ``cam``."""
    return reference.top_rects(row, ids, cam.project, cam.intr.fx, n, jaw_width_m, open_factor)


def mixed_specs(
    m: MixedParams, radius_m: tuple, length_m: tuple, taper: float, rng: np.random.Generator
) -> list[LogSpec]:
    """The objects of one mixed pile drawn from ``rng``: their count, then per object its kind (by the
    ``share_*`` of ``sim.mixed``) and its sizes (``sim.mixed`` ranges; a log as the log piles draw one
    from ``radius_m``, ``length_m``, ``taper``)."""
    kinds = ("box", "cylinder", "bowl", "log")
    p = np.array([m.share_box, m.share_cylinder, m.share_bowl, m.share_log], float)
    n = int(rng.integers(m.objects_min, m.objects_max + 1))
    specs = []
    for i in range(n):
        kind = kinds[int(rng.choice(4, p=p / p.sum()))]
        if kind == "box":
            size = (rng.uniform(*m.box_long_m), rng.uniform(*m.box_narrow_m), rng.uniform(*m.box_height_m))
            specs.append(LogSpec(i + 1, 0.0, 0.0, 0.0, kind="box", size_m=tuple(float(v) for v in size)))
        elif kind == "cylinder":
            r = float(rng.uniform(*m.cylinder_radius_m))
            specs.append(
                LogSpec(
                    i + 1,
                    r,
                    r,
                    float(rng.uniform(*m.cylinder_length_m)),
                    kind="cylinder",
                    upright=bool(rng.random() < m.upright_share),
                )
            )
        elif kind == "bowl":
            r1 = float(rng.uniform(*m.bowl_rim_radius_m))
            specs.append(
                LogSpec(
                    i + 1,
                    r1 * float(rng.uniform(*m.bowl_flare)),
                    r1,
                    float(rng.uniform(*m.bowl_height_m)),
                    kind="bowl",
                    wall_m=float(rng.uniform(*m.wall_m)),
                )
            )
        else:
            r = rng.uniform(*radius_m)
            t = 1 - rng.uniform(0, taper)
            r0, r1 = (r, r * t) if rng.random() < 0.5 else (r * t, r)
            specs.append(LogSpec(i + 1, r0, r1, rng.uniform(*length_m)))
    return specs


def pile_look(cfg: SimConfig, split: str, seq: str):
    """The pile's ``sim.domain`` look (``sim/domain.py``), None where its split is not randomised."""
    if not randomised(cfg.domain, split):
        return None
    return draw_look(cfg.domain, cfg.spread_m, rng_for(cfg.seed, split, seq, "domain"))


def build_pile(cfg: SimConfig, split: str, seq: str, look=None) -> LogPile:
    """The settled pile of one sequence (``cfg.pile``: ``scatter`` or ``heap``), as ``simulate_sequence``
    builds it before frame 0. The caller closes it.

    Both kinds draw the log count, then each log's radius, taper and length, from
    ``rng_for(seed, split, seq, "pile")``, and the textures from ``rng_for(seed, split, seq, "texture")``
    (``rebuild.pile_textures``). ``heap`` takes its count from ``cfg.heap`` and heaps the logs
    (``LogPile``); a heap with fewer than ``cfg.heap.min_resting_share`` of its logs on another log is built
    again from the same logs, the pile generator drawing on, up to ``cfg.heap.attempts`` times in all, and
    the heap with the largest share is kept. ``look`` (``sim.domain``, :func:`pile_look`) colours it, lights it
    and may set it in a tray.
    """
    rng = rng_for(cfg.seed, split, seq, "pile")
    if cfg.objects == "mixed":
        specs = mixed_specs(cfg.mixed, cfg.radius_m, cfg.length_m, cfg.taper, rng)
        return LogPile(
            specs, rng, spread_m=cfg.spread_m, texture_rng=rng_for(cfg.seed, split, seq, "texture"), look=look
        )
    heap = cfg.pile == "heap"
    lo, hi = (cfg.heap.logs_min, cfg.heap.logs_max) if heap else (cfg.logs_min, cfg.logs_max)
    n = int(rng.integers(lo, hi + 1))
    specs = []
    for i in range(n):
        r = rng.uniform(*cfg.radius_m)
        t = 1 - rng.uniform(0, cfg.taper)
        r0, r1 = (r, r * t) if rng.random() < 0.5 else (r * t, r)
        specs.append(LogSpec(i + 1, r0, r1, rng.uniform(*cfg.length_m)))
    if not heap:
        return LogPile(
            specs, rng, spread_m=cfg.spread_m, texture_rng=rng_for(cfg.seed, split, seq, "texture"), look=look
        )
    best, best_share = None, -1.0
    for attempt in range(1, cfg.heap.attempts + 1):
        pile = LogPile(specs, rng, texture_rng=rng_for(cfg.seed, split, seq, "texture"), heap=cfg.heap, look=look)
        share = resting_share(pile.rests_on())
        if share > best_share:
            if best is not None:
                best.close()
            best, best_share = pile, share
        else:
            pile.close()
        if best_share >= cfg.heap.min_resting_share:
            break
    best.attempts = attempt
    return best


def simulate_sequence(out_dir, cfg: SimConfig, split: str, seq: str, faults: bool) -> dict:
    """Simulate one pile cleared log by log into ``out_dir`` (the sequence folder). Returns a summary."""
    out = Path(out_dir)
    look = pile_look(cfg, split, seq)
    if look is not None:
        cfg = apply_camera(cfg, look)
    pile = build_pile(cfg, split, seq, look)
    n = len(pile.present)
    cam = cfg.camera()
    _write_json(
        out / "camera.json",
        {**cam.intr.to_dict(), **cfg.depth_encoding(), "T_world_camera": cam.T_world_camera.round(6).tolist()},
    )
    if look is not None:  # what the pile was drawn with (sim.domain), beside the truth it explains
        _write_json(out / "truth" / "look.json", {**look_dict(look), "sensor": cfg.sensor})
    poses = []  # T_world_camera of every frame: camera.json holds frame 0's, a bump moves the camera after it
    fault_rng = rng_for(cfg.seed, split, seq, "faults")
    objects, steps = [], []
    removal_frame: dict[int, int] = {}
    frame, fault, removed = 0, "none", []
    try:
        while True:
            free = set(pile.free_logs())
            rgb, clean, ids = pile.render(cam)
            poses.append(cam.T_world_camera)
            rgb_out, depth_raw = sense_frame(
                cfg,
                rgb,
                clean,
                cam.intr.fx,
                rng_for(cfg.seed, split, seq, "noise", frame),
                rng_for(cfg.seed, split, seq, "rgb", frame),
            )
            name = f"{frame:04d}.png"
            write_rgb(out / "rgb" / name, rgb_out)
            write_png(out / "depth" / name, depth_raw)
            write_png(out / "truth" / "seg" / name, ids)
            rows = _log_rows(pile, cam, ids, frame, free, kinds=cfg.objects == "mixed")
            objects += rows
            steps.append(dict(frame=frame, fault=fault, removed=",".join(map(str, removed)), n_logs=len(rows)))
            # the expert's choice: visible free logs, the highest first
            vis = {r["log_id"]: r for r in rows if r["visible_px"] >= 150}
            candidates = sorted((i for i in free if i in vis), key=lambda i: (-vis[i]["z_m"], i))
            if not candidates:
                break
            fault = draw_fault(fault_rng.random(), cfg, len(candidates)) if faults else "none"
            removed = [] if fault == "nothing_removed" else candidates[: 2 if fault == "two_removed" else 1]
            # manual labels of this frame, from the truth: the log(s) removed next, or every visible free log
            labelled = candidates if cfg.manual_logs == "free" else removed
            rects = [manual_rects(vis[lid], ids, cam, cfg) for lid in labelled]
            rects = np.concatenate(rects) if rects else np.zeros((0, 5))
            (out / "labels_manual").mkdir(parents=True, exist_ok=True)
            write_cornell(out / "labels_manual" / f"{frame:04d}.txt", rects)
            for lid in removed:
                pile.remove(lid)
                removal_frame[lid] = frame + 1
            if fault == "camera_bumped":
                cam = _bumped(cam, fault_rng, cfg)
            pile.settle(seconds=0.5, max_seconds=2.0)
            frame += 1
    finally:
        pile.close()
    obj = pd.DataFrame(objects)
    obj["removal_frame"] = obj["log_id"].map(removal_frame).fillna(-1).astype(np.int64)
    st = pd.DataFrame(steps)
    obj = obj.merge(st[["frame", "fault"]].rename(columns={"fault": "step_fault"}), on="frame", how="left")
    write_table(out / "truth" / "objects.parquet", obj)
    write_table(out / "truth" / "steps.parquet", st)
    write_camera_poses(out, poses)
    return dict(
        split=split,
        sequence=seq,
        logs=n,
        frames=frame + 1,
        faults={f: int((st["fault"] == f).sum()) for f in FAULTS[1:]},
    )
