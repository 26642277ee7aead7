"""A simulated parallel-jaw gripper in pybullet: approach from above, close with a force limit, lift, hold.

The gripper is one multibody loaded from a URDF written to a temporary file: a palm (the floating base)
and two box fingers on prismatic joints, each joint a force-limited position motor. A fixed constraint
holds the palm; moving the constraint (``changeConstraint``) moves the hand, like an arm would.

Gripper frame (right-handed): x = closing axis (the fingers slide along +-x), z = approach direction
(from the palm toward the fingertips), y = z x x. Its origin is the palm centre; the fingertips lie at
``z = palm_height_m / 2 + finger_length_m``. Lengths in metres, forces in newtons, times in seconds, all
vectors in the world frame of the pybullet client (z up) unless a name says otherwise.

One trial (``execute_grasp``):

1. open to ``min(opening_m, max_opening_m)`` (an opening beyond the stroke is clipped and flagged);
2. the grasp centre: ``centre_depth_frac * opening`` beyond the grasp's visible surface point along the
   camera ray (an object's middle lies about half its width behind the surface the camera sees, and a
   well-sized opening is about 1.3 widths); the approach direction: straight down (a top-down 4-DoF grasp;
   the closing axis is made horizontal);
3. place the fingertips ``approach_clearance_m`` before the surface point's depth, above the centre;
4. a guarded descent until the fingertips are ``depth_frac * opening`` beyond the centre, stopped early
   when the hand starts inside something or the contact force on it exceeds ``stop_force_n``
   (``collision_on_approach``); a lighter touch goes on, pushing a neighbour as a real arm does;
5. close with at most ``force_n`` per finger and wait until the fingers stop;
6. lift ``lift_m`` straight up (world +z) and hold ``hold_s``.

Why these defaults: with the camera-ray approach of the test camera (about 30 degrees off vertical) the
closing axis tilts with the ray and the low finger lands on the ground or a neighbour; the oracle (the
manual rectangles) lifted 82 % of the logs of 4 simulated piles (125 trials) that way, 92 % with the
vertical approach, this centre estimate and a 150 N stop force (a UR e-Series arm's default protective stop).

Success: at the end of the hold a log has risen by at least ``success_rise_frac * lift_m``. The whole
trial has a step budget (``max_steps``); running out of it is a failure with reason ``"timeout"``.
pybullet DIRECT is deterministic given the same call sequence, so the same inputs on the same scene
give the same outcome.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as pb

from autograsp.config import GripperParams

_TOUCH_M = 5e-4  # a contact point closer than this (metres) is a touch
_FINGER_SETTLED_M_S = 2e-3  # finger joint speed below which closing is over (m/s)
_SETTLE_STEPS = 12  # consecutive slow steps that end the closing phase
_ARRIVE_S = 0.1  # time given to the hand to reach the grasp depth before closing (s)


class _Timeout(Exception):
    """The trial ran out of its step budget."""


#: The hand and the protocol: ``config.GripperParams`` (params ``trials.gripper.*``, defaults and checks
#: there, written once); every length, force and time named in this module is one of its fields.
GripperSpec = GripperParams


@dataclass(frozen=True)
class TrialOutcome:
    """What one grasp trial did.

    Attributes
    ----------
    success : bool
        A log was above the success height at the end of the hold.
    lifted_id : int
        The lifted log's id (the key of ``bodies``), -1 when none.
    collision_on_approach : bool
        The descent was blocked before the fingertips reached the grasp depth: the hand started inside
        something, or the contact force on it exceeded ``spec.stop_force_n``.
    collided_with : int
        What blocked it (pushing hardest on the hand): a log id, 0 for anything else (the ground), -1 when
        the descent was not blocked.
    slipped : bool
        A log was up at the end of the lift but not at the end of the hold.
    disturbed : tuple of int
        Ids of the other logs that moved farther than ``spec.disturb_m`` during the trial, ascending.
    n_steps : int
        Physics steps the trial took.
    reason : str
        Why it failed ("" on success): "timeout", "nothing lifted", "slipped during hold", each prefixed
        by "collision on approach; " when the descent stopped early.
    opening_m : float
        The opening commanded (m), after clipping to the stroke.
    opening_clipped : bool
        The requested opening exceeded ``spec.max_opening_m`` and was clipped.
    """

    success: bool
    lifted_id: int
    collision_on_approach: bool
    collided_with: int
    slipped: bool
    disturbed: tuple
    n_steps: int
    reason: str
    opening_m: float
    opening_clipped: bool


def gripper_urdf(spec: GripperSpec) -> str:
    """URDF text of the hand: palm (base link) and two prismatic box fingers, joint value = half-gap (m).

    Joint ``left`` moves its finger along -x, ``right`` along +x; at joint value q each inner face lies
    at ``x = -+q``, so the gap between the fingers is ``2 q``, in ``[0, max_opening_m]``.
    """
    t, wd, L, ph = spec.finger_thickness_m, spec.finger_width_m, spec.finger_length_m, spec.palm_height_m
    palm_x = spec.max_opening_m + 2 * t
    half = spec.max_opening_m / 2

    def box(size, xyz=(0, 0, 0)):
        s = " ".join(f"{v:.6f}" for v in size)
        o = " ".join(f"{v:.6f}" for v in xyz)
        return f'<origin xyz="{o}" rpy="0 0 0"/><geometry><box size="{s}"/></geometry>'

    def inertial(mass, size, xyz=(0, 0, 0)):
        a, b, c = size
        o = " ".join(f"{v:.6f}" for v in xyz)
        return (
            f'<inertial><origin xyz="{o}" rpy="0 0 0"/><mass value="{mass}"/>'
            f'<inertia ixx="{mass * (b * b + c * c) / 12:.8f}" ixy="0" ixz="0" '
            f'iyy="{mass * (a * a + c * c) / 12:.8f}" iyz="0" izz="{mass * (a * a + b * b) / 12:.8f}"/>'
            "</inertial>"
        )

    finger = (t, wd, L)
    links = [
        f'<link name="palm">{inertial(0.5, (palm_x, wd, ph))}'
        f"<visual>{box((palm_x, wd, ph))}</visual><collision>{box((palm_x, wd, ph))}</collision></link>"
    ]
    joints = []
    for name, sign in (("left", -1.0), ("right", 1.0)):
        xyz = (sign * t / 2, 0.0, L / 2)
        links.append(
            f'<link name="{name}_finger">{inertial(0.05, finger, xyz)}'
            f"<visual>{box(finger, xyz)}</visual><collision>{box(finger, xyz)}</collision></link>"
        )
        joints.append(
            f'<joint name="{name}" type="prismatic"><parent link="palm"/><child link="{name}_finger"/>'
            f'<origin xyz="0 0 {ph / 2:.6f}" rpy="0 0 0"/><axis xyz="{sign:.1f} 0 0"/>'
            f'<limit lower="0" upper="{half:.6f}" effort="{spec.force_n}" '
            f'velocity="{spec.close_speed_m_s}"/></joint>'
        )
    return '<?xml version="1.0"?>\n<robot name="parallel_jaw">' + "".join(links + joints) + "</robot>\n"


def frame_from_axes(closing_axis, approach_dir) -> np.ndarray:
    """Rotation (3, 3) whose columns are the gripper's x (closing), y and z (approach) axes in the world.

    The closing axis is made orthogonal to the approach direction (its component along the approach is
    dropped). Raises ValueError when either is not finite or when they are (nearly) parallel.
    """
    z = np.asarray(approach_dir, float).reshape(3)
    x = np.asarray(closing_axis, float).reshape(3)
    if not (np.all(np.isfinite(z)) and np.all(np.isfinite(x))) or np.linalg.norm(z) == 0:
        raise ValueError(f"closing axis {x} and approach direction {z} must be finite and non-zero")
    z = z / np.linalg.norm(z)
    x = x - np.dot(x, z) * z
    if np.linalg.norm(x) < 1e-6:
        raise ValueError(f"closing axis {closing_axis} is parallel to the approach direction {approach_dir}")
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], axis=1)


def quat_from_matrix(Rm: np.ndarray) -> list:
    """Rotation matrix (3, 3) -> quaternion [x, y, z, w] (pybullet's order), w >= 0."""
    m = np.asarray(Rm, float)
    tr = np.trace(m)
    if tr > 0:
        s = 2 * np.sqrt(tr + 1)
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, s / 4]
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2 * np.sqrt(1 + m[i, i] - m[j, j] - m[k, k])
        q = [0.0, 0.0, 0.0, (m[k, j] - m[j, k]) / s]
        q[i] = s / 4
        q[j] = (m[j, i] + m[i, j]) / s
        q[k] = (m[k, i] + m[i, k]) / s
    q = np.array(q)
    q = q / np.linalg.norm(q)
    return (q if q[3] >= 0 else -q).tolist()


def camera_grasp_to_world(grasp: dict, T_world_camera: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
    """A grasp from ``grasp3d.grasp_3d`` (camera frame) -> world-frame arguments of ``execute_grasp``.

    Parameters
    ----------
    grasp : dict
        ``center_m`` (3,) surface point in the camera frame (m), ``axis`` (3,) unit closing axis in the
        camera frame, ``opening_m`` (m).
    T_world_camera : ndarray (4, 4)
        Camera pose in the world (camera frame as OpenCV: x right, y down, z forward).

    Returns
    -------
    center_world (3,), closing_axis_world (3,) unit, opening_m float, approach_dir_world (3,) unit: the
    camera ray through the centre, from the camera toward the point.
    """
    T = np.asarray(T_world_camera, float).reshape(4, 4)
    c = np.asarray(grasp["center_m"], float).reshape(3)
    a = np.asarray(grasp["axis"], float).reshape(3)
    center = T[:3, :3] @ c + T[:3, 3]
    axis = T[:3, :3] @ a
    ray = center - T[:3, 3]
    return center, axis / np.linalg.norm(axis), float(grasp["opening_m"]), ray / np.linalg.norm(ray)


class _Hand:
    """The loaded gripper in one client: pose, fingers and contact queries."""

    def __init__(self, client: int, spec: GripperSpec, base_pos: np.ndarray, orn: list, half_gap: float):
        self.c, self.spec, self.orn = client, spec, orn
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "parallel_jaw.urdf"
            path.write_text(gripper_urdf(spec))
            self.body = pb.loadURDF(
                str(path),
                basePosition=base_pos.tolist(),
                baseOrientation=orn,
                useFixedBase=False,
                physicsClientId=client,
            )
        for j in (-1, 0, 1):
            pb.changeDynamics(self.body, j, lateralFriction=spec.finger_friction, physicsClientId=client)
        for j in (0, 1):
            pb.resetJointState(self.body, j, half_gap, physicsClientId=client)
        self.drive(half_gap)
        self.cid = pb.createConstraint(
            self.body,
            -1,
            -1,
            -1,
            pb.JOINT_FIXED,
            [0, 0, 0],
            [0, 0, 0],
            base_pos.tolist(),
            childFrameOrientation=orn,
            physicsClientId=client,
        )
        pb.changeConstraint(self.cid, base_pos.tolist(), orn, maxForce=spec.arm_force_n, physicsClientId=client)

    def drive(self, half_gap: float) -> None:
        for j in (0, 1):
            pb.setJointMotorControl2(
                self.body,
                j,
                pb.POSITION_CONTROL,
                targetPosition=half_gap,
                force=self.spec.force_n,
                maxVelocity=self.spec.close_speed_m_s,
                physicsClientId=self.c,
            )

    def move_to(self, base_pos: np.ndarray) -> None:
        pb.changeConstraint(
            self.cid, base_pos.tolist(), self.orn, maxForce=self.spec.arm_force_n, physicsClientId=self.c
        )

    def base(self) -> np.ndarray:
        return np.array(pb.getBasePositionAndOrientation(self.body, physicsClientId=self.c)[0])

    def touched(self) -> int:
        """Body id of the first thing the hand touches (lowest id), -1 when none."""
        hit = [
            cp[2]
            for cp in pb.getContactPoints(bodyA=self.body, physicsClientId=self.c)
            if cp[2] != self.body and cp[8] < _TOUCH_M
        ]
        return min(hit) if hit else -1

    def pressing(self) -> tuple[int, float]:
        """(body pushing hardest on the hand, total normal force on the hand in N) of the last step;
        (-1, 0.0) without contact. What a wrist force sensor reads during a guarded move."""
        per: dict[int, float] = {}
        for cp in pb.getContactPoints(bodyA=self.body, physicsClientId=self.c):
            if cp[2] != self.body:
                per[cp[2]] = per.get(cp[2], 0.0) + cp[9]
        if not per:
            return -1, 0.0
        body = min(per, key=lambda b: (-per[b], b))
        return body, float(sum(per.values()))

    def finger_speed(self) -> float:
        return max(abs(s[1]) for s in pb.getJointStates(self.body, [0, 1], physicsClientId=self.c))

    def remove(self) -> None:
        pb.removeConstraint(self.cid, physicsClientId=self.c)
        pb.removeBody(self.body, physicsClientId=self.c)


def execute_grasp(
    client: int,
    spec: GripperSpec,
    center_world,
    closing_axis_world,
    opening_m: float,
    approach_dir_world,
    bodies: dict[int, int],
) -> TrialOutcome:
    """Run one grasp trial in ``client`` and return its outcome; the hand is removed afterwards.

    Parameters
    ----------
    client : int
        pybullet client id (DIRECT), with gravity along -z and its scene already built.
    spec : GripperSpec
        The hand and the protocol.
    center_world : array_like (3,)
        The grasp's visible surface point (m, world), e.g. the back-projected rectangle centre; the
        grasp centre is taken ``spec.centre_depth_frac * opening`` beyond it along ``approach_dir_world``.
    closing_axis_world : array_like (3,)
        Closing axis (any length; its component along the approach is dropped).
    opening_m : float
        Requested gap between the fingers (m), > 0; clipped to ``spec.max_opening_m``.
    approach_dir_world : array_like (3,)
        The camera ray through the surface point (toward the scene): the grasp centre lies along it; the
        hand travels straight down.
    bodies : dict
        ``{log_id: pybullet body id}`` of the objects that can be lifted or disturbed.

    Returns
    -------
    TrialOutcome
        The hand is removed at the end; the logs stay where the trial left them (a lifted log is in the
        air and falls on the next step).
    """
    surface, ray = _checked_inputs(center_world, opening_m, approach_dir_world)
    dt = pb.getPhysicsEngineParameters(physicsClientId=client)["fixedTimeStep"]
    opening = float(min(opening_m, spec.max_opening_m))
    start, goal, orn = _hand_path(spec, surface, ray, closing_axis_world, opening)
    run = _Run(client, spec, bodies, dt)
    hand = _Hand(client, spec, start, orn, opening / 2)
    hit, lifted_id, slipped, reason = -1, -1, False, ""
    try:
        hit = run.descend(hand, start, goal)
        run.close(hand)
        lifted_id, slipped = run.lift_and_hold(hand)
        if lifted_id == -1:
            reason = ("collision on approach; " if hit >= 0 else "") + (
                "slipped during hold" if slipped else "nothing lifted"
            )
    except _Timeout:
        lifted_id, reason = -1, "timeout"
        hit = run.hit
    moved = run.moved()
    hand.remove()
    return TrialOutcome(
        success=lifted_id != -1,
        lifted_id=lifted_id,
        collision_on_approach=hit >= 0,
        collided_with=-1 if hit < 0 else run.log_of.get(hit, 0),
        slipped=slipped,
        disturbed=tuple(int(i) for i, d in zip(run.ids, moved) if d > spec.disturb_m and i != lifted_id),
        n_steps=run.steps,
        reason=reason,
        opening_m=opening,
        opening_clipped=bool(opening_m > spec.max_opening_m),
    )


def _checked_inputs(center_world, opening_m: float, approach_dir_world) -> tuple[np.ndarray, np.ndarray]:
    """The visible surface point (3,) and the unit approach ray (3,); ValueError naming a bad argument."""
    if not np.isfinite(opening_m) or opening_m <= 0:
        raise ValueError(f"opening_m must be a positive number of metres, got {opening_m}")
    surface = np.asarray(center_world, float).reshape(3)
    if not np.all(np.isfinite(surface)):
        raise ValueError(f"center_world must be finite, got {surface}")
    ray = np.asarray(approach_dir_world, float).reshape(3)
    if not np.all(np.isfinite(ray)) or np.linalg.norm(ray) == 0:
        raise ValueError(f"approach_dir_world must be finite and non-zero, got {ray}")
    return surface, ray / np.linalg.norm(ray)


def _hand_path(
    spec: GripperSpec, surface: np.ndarray, ray: np.ndarray, closing_axis_world, opening: float
) -> tuple[np.ndarray, np.ndarray, list]:
    """Palm start and goal positions (m, world) of the guarded descent and the hand's quaternion [x, y, z, w].

    The grasp centre lies ``centre_depth_frac * opening`` beyond the surface point along the ray; the
    fingertips start ``approach_clearance_m`` before the surface point's depth and stop ``depth_frac *
    opening`` beyond the centre; the palm sits ``tip_offset_m`` behind the fingertips.
    """
    center = surface + ray * spec.centre_depth_frac * opening
    Rg = frame_from_axes(closing_axis_world, np.array([0.0, 0.0, -1.0]))
    z = Rg[:, 2]
    tip_start = center - z * (spec.approach_clearance_m + spec.centre_depth_frac * opening)
    tip_goal = center + z * spec.depth_frac * opening
    return tip_start - z * spec.tip_offset_m, tip_goal - z * spec.tip_offset_m, quat_from_matrix(Rg)


class _Run:
    """The phases of one trial on one scene: a step budget, the objects' start positions, the first hit."""

    def __init__(self, client: int, spec: GripperSpec, bodies: dict[int, int], dt: float):
        self.client, self.spec, self.bodies, self.dt = client, spec, bodies, dt
        self.ids = sorted(bodies)
        self.log_of = {b: i for i, b in bodies.items()}
        self.steps, self.hit = 0, -1
        self.p0 = self.positions()

    def positions(self) -> np.ndarray:
        """(n, 3) base positions of the objects (m, world), in ``self.ids`` order."""
        return np.array(
            [pb.getBasePositionAndOrientation(self.bodies[i], physicsClientId=self.client)[0] for i in self.ids]
        )

    def moved(self) -> np.ndarray:
        """(n,) distance each object moved since the trial began (m)."""
        return np.linalg.norm(self.positions() - self.p0, axis=1) if self.ids else np.zeros(0)

    def lifted(self) -> int:
        """The log id that rose most, if by at least ``success_rise_frac * lift_m``; else -1."""
        rise = self.positions()[:, 2] - self.p0[:, 2] if self.ids else np.zeros(0)
        if len(rise) == 0 or rise.max() < self.spec.success_rise_frac * self.spec.lift_m:
            return -1
        return int(self.ids[int(np.argmax(rise))])

    def step(self) -> None:
        """One physics step; raises _Timeout past ``max_steps``."""
        if self.steps >= self.spec.max_steps:
            raise _Timeout
        pb.stepSimulation(physicsClientId=self.client)
        self.steps += 1

    def descend(self, hand: "_Hand", start: np.ndarray, goal: np.ndarray) -> int:
        """Guarded move from ``start`` to ``goal``; returns the body hit first (-1: none).

        Blocked when the hand starts inside something, or when the contact force on it exceeds
        ``stop_force_n`` (a light touch pushes on, shoving a neighbour as a real hand does).
        """
        spec = self.spec
        pb.performCollisionDetection(physicsClientId=self.client)
        self.hit = hand.touched()
        n_descend = int(np.ceil(np.linalg.norm(goal - start) / (spec.approach_speed_m_s * self.dt)))
        k = 0
        while self.hit < 0 and k < n_descend:
            k += 1
            hand.move_to(start + (goal - start) * k / n_descend)
            self.step()
            body, force = hand.pressing()
            if force > spec.stop_force_n:
                self.hit = body
        if self.hit >= 0:
            hand.move_to(hand.base())
        else:
            for _ in range(int(np.ceil(_ARRIVE_S / self.dt))):
                self.step()
        return self.hit

    def close(self, hand: "_Hand") -> None:
        """Close with the force limit until the fingers stop."""
        hand.drive(0.0)
        slow = 0
        while slow < _SETTLE_STEPS:
            self.step()
            slow = slow + 1 if hand.finger_speed() < _FINGER_SETTLED_M_S else 0

    def lift_and_hold(self, hand: "_Hand") -> tuple[int, bool]:
        """Lift ``lift_m`` straight up, hold ``hold_s``; (lifted log id or -1, slipped during the hold)."""
        spec = self.spec
        top = hand.base()
        n_lift = int(np.ceil(spec.lift_m / (spec.lift_speed_m_s * self.dt)))
        for k in range(1, n_lift + 1):
            hand.move_to(top + np.array([0.0, 0.0, spec.lift_m * k / n_lift]))
            self.step()
        up_after_lift = self.lifted()
        for _ in range(int(round(spec.hold_s / self.dt))):
            self.step()
        lifted_id = self.lifted()
        return lifted_id, up_after_lift != -1 and lifted_id == -1
