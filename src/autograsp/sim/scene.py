"""pybullet pile: build, settle, find free objects, remove, render (headless, ER_TINY_RENDERER).

A pile holds logs (the default) or, with ``sim.objects: mixed``, any of the kinds of
:mod:`autograsp.judge.shapes` (boxes, cylinders standing or lying, bowls and cups), each made by
:func:`create_body`. The names keep the logs' history: ``LogSpec`` is any object's spec, ``log_id`` any
object's instance id. Lengths in metres, angles in radians inside this module. One ``LogPile`` owns one
DIRECT client, so piles never share state and runs are deterministic.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as pb

from autograsp.config import HeapParams
from autograsp.judge.shapes import Shape, bowl_parts
from autograsp.sim.camera import SimCamera
from autograsp.sim.domain import FIXED_LIGHT
from autograsp.sim.texture import BarkTexture, GroundTexture, PlainGround, PlainTexture


@dataclass
class LogSpec:
    """One object of a pile (a log unless ``kind`` says otherwise; fields as :class:`autograsp.judge.shapes.Shape`)."""

    log_id: int  # 1-based, the value in the instance mask
    radius0: float  # radius at local z = -length/2 (metres); a box: 0
    radius1: float  # radius at local z = +length/2 (slight taper)
    length: float
    kind: str = "log"  # autograsp.judge.shapes.KINDS
    size_m: tuple = (0.0, 0.0, 0.0)  # a box's full extents along local x, y, z
    wall_m: float = 0.0  # a bowl's wall
    upright: bool = False  # a cylinder standing on its end (bowls and boxes are always dropped upright)

    @property
    def radius(self) -> float:
        return (self.radius0 + self.radius1) / 2

    @property
    def shape(self) -> Shape:
        return Shape(self.kind, self.radius0, self.radius1, self.length, tuple(self.size_m), self.wall_m)

    @property
    def half_height(self) -> float:
        """Half the largest extent (m): how far above the pile's top it is dropped."""
        return max(self.shape.extents_m) / 2


#: kg/m^3 of the material of each kind (logs: wood, as the log rule has always used)
DENSITY = {"log": 600.0, "cylinder": 700.0, "box": 350.0, "bowl": 1000.0}


def create_body(client: int, spec: LogSpec, pos, orn, density: float | None = None) -> int:
    """A pybullet body for ``spec`` at ``pos`` (m, world) and quaternion ``orn``; white, textured later.

    Logs and cylinders are the frustum mesh (:func:`frustum_mesh`), boxes a box, bowls the compound of
    :func:`autograsp.judge.shapes.bowl_parts`. Mass = density (``DENSITY`` by kind, or ``density``) x volume; a
    log's volume is pi r^2 length with r its mean radius, as it always was.
    """
    rho = DENSITY[spec.kind] if density is None else density
    c = client
    if spec.kind in ("log", "cylinder"):
        verts, idx, normals = frustum_mesh(spec.radius0, spec.radius1, spec.length)
        col = pb.createCollisionShape(pb.GEOM_MESH, vertices=verts.tolist(), physicsClientId=c)
        vis = pb.createVisualShape(
            pb.GEOM_MESH,
            vertices=verts.tolist(),
            indices=idx,
            normals=normals.tolist(),
            rgbaColor=[1, 1, 1, 1],
            physicsClientId=c,
        )
        mass = float(np.pi * spec.radius**2 * spec.length * rho)
    elif spec.kind == "box":
        half = [v / 2 for v in spec.size_m]
        col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=c)
        vis = pb.createVisualShape(pb.GEOM_BOX, halfExtents=half, rgbaColor=[1, 1, 1, 1], physicsClientId=c)
        mass = float(spec.shape.volume_m3() * rho)
    else:
        parts = bowl_parts(spec.shape)
        types = [pb.GEOM_BOX if p["type"] == "box" else pb.GEOM_CYLINDER for p in parts]
        kw = dict(
            halfExtents=[list(p["half"]) for p in parts],
            radii=[p["radius"] for p in parts],
            lengths=[p["length"] for p in parts],
        )
        col = pb.createCollisionShapeArray(
            types,
            **kw,
            collisionFramePositions=[list(p["pos"]) for p in parts],
            collisionFrameOrientations=[list(p["quat"]) for p in parts],
            physicsClientId=c,
        )
        # (createVisualShapeArray takes no colours: passing rgbaColors crashes pybullet 3.2.x)
        vis = pb.createVisualShapeArray(
            types,
            **kw,
            visualFramePositions=[list(p["pos"]) for p in parts],
            visualFrameOrientations=[list(p["quat"]) for p in parts],
            physicsClientId=c,
        )
        mass = float(spec.shape.volume_m3() * rho)
        b = pb.createMultiBody(mass, col, vis, basePosition=list(pos), baseOrientation=list(orn), physicsClientId=c)
        pb.changeVisualShape(b, -1, rgbaColor=[1, 1, 1, 1], physicsClientId=c)
        return b
    return pb.createMultiBody(mass, col, vis, basePosition=list(pos), baseOrientation=list(orn), physicsClientId=c)


def drop_orientation(spec: LogSpec, yaw: float, tilt: float) -> list:
    """Quaternion an object is dropped with: logs and lying cylinders with their axis horizontal (roll by
    90 degrees plus ``tilt``, then ``yaw``), boxes flat on their largest face, standing cylinders, bowls
    and cups upright (``tilt`` only)."""
    if spec.kind == "log" or (spec.kind == "cylinder" and not spec.upright):
        return pb.getQuaternionFromEuler([np.pi / 2 + tilt, 0, yaw])
    return pb.getQuaternionFromEuler([tilt, 0, yaw])


def frustum_mesh(r0: float, r1: float, length: float, segments: int = 20):
    """Vertices, triangle indices and normals of a closed frustum along local z."""
    a = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    c, s = np.cos(a), np.sin(a)
    z0, z1 = -length / 2, length / 2
    slope = (r0 - r1) / length
    side_n = np.stack([c, s, np.full_like(c, slope)], 1)
    side_n /= np.linalg.norm(side_n, axis=1, keepdims=True)
    v_side = np.concatenate(
        [np.stack([r0 * c, r0 * s, np.full_like(c, z0)], 1), np.stack([r1 * c, r1 * s, np.full_like(c, z1)], 1)]
    )
    n_side = np.concatenate([side_n, side_n])
    v_cap0 = np.concatenate([[[0, 0, z0]], np.stack([r0 * c, r0 * s, np.full_like(c, z0)], 1)])
    v_cap1 = np.concatenate([[[0, 0, z1]], np.stack([r1 * c, r1 * s, np.full_like(c, z1)], 1)])
    verts = np.concatenate([v_side, v_cap0, v_cap1])
    normals = np.concatenate(
        [n_side, np.tile([0, 0, -1.0], (segments + 1, 1)), np.tile([0, 0, 1.0], (segments + 1, 1))]
    )
    idx = []
    S = segments
    for i in range(S):
        j = (i + 1) % S
        idx += [i, j, S + j, i, S + j, S + i]
    b0 = 2 * S
    for i in range(S):
        j = (i + 1) % S
        idx += [b0, b0 + 1 + j, b0 + 1 + i]
    b1 = 3 * S + 1
    for i in range(S):
        j = (i + 1) % S
        idx += [b1, b1 + 1 + i, b1 + 1 + j]
    return verts, idx, normals


TRIAL_S = 0.5  # s: a heap's test drop (a log that starts to roll has moved centimetres by then)
STILL_M = 0.01  # m: a test drop keeps its spot when no log moved, or would move in another TRIAL_S, farther


def axis_of(yaw: float) -> tuple[float, float]:
    """Horizontal unit axis (x, y) of a log laid down with Euler angles (pi/2, 0, yaw), as ``LogPile`` lays
    them: rolling the local z axis by 90 degrees points it along -y, the yaw then turns it."""
    return float(np.sin(yaw)), float(-np.cos(yaw))


def support_layers(on: dict[int, set[int]]) -> dict[int, int]:
    """Layer of each log from ``{log: logs resting on it}`` (``LogPile.rests_on``): 1 on nothing but the
    ground, else 1 + the highest layer of the logs it rests on. A cycle of contacts (two logs each
    resting on the other somewhere) is cut where the walk meets it.

    >>> support_layers({1: {2, 3}, 2: {3}, 3: set(), 4: set()})
    {1: 1, 2: 2, 3: 3, 4: 1}
    """
    below: dict[int, set[int]] = {i: set() for i in on}
    for b, above in on.items():
        for a in above:
            below.setdefault(a, set()).add(b)
    layer: dict[int, int] = {}

    def visit(i: int, path: frozenset) -> int:
        if i not in layer:
            layer[i] = 1 + max((visit(b, path | {i}) for b in sorted(below[i]) if b not in path), default=0)
        return layer[i]

    for i in sorted(below):
        visit(i, frozenset())
    return {i: layer[i] for i in sorted(on)}


def resting_share(on: dict[int, set[int]]) -> float:
    """Share of the logs that rest on another log, from ``{log: logs resting on it}`` (``LogPile.rests_on``).

    >>> resting_share({1: {2, 3}, 2: {3}, 3: set(), 4: set()})
    0.5
    """
    return len(set().union(*on.values())) / len(on) if on else 0.0


class LogPile:
    """A pile of logs on textured ground in its own headless pybullet world."""

    look = None  # sim.domain's Look of the pile (None: the fixed look; a rebuilt pile renders with it)

    def __init__(
        self,
        specs: list[LogSpec],
        rng: np.random.Generator,
        spread_m: float = 0.12,
        texture_rng: np.random.Generator | None = None,
        heap: HeapParams | None = None,
        look=None,
    ):
        """Drop ``specs`` one at a time at poses drawn from ``rng``, settle, lay down logs left on their ends.

        ``heap=None`` (a scatter): each log at a uniform yaw and a uniform point of the square of half-width
        ``spread_m``, dropped from above the pile's highest log. ``heap`` (``sim.heap``): each log is laid
        just above what lies under it, at a spot where it stays (``_heap_place``), preferably across two logs,
        so that the heap grows in layers; ``spread_m`` is then unused.

        ``look`` (a ``sim.domain.Look``, None: the fixed look) sets the support's and the objects' colours, the
        light, and a tray: four static walls, background in the segmentation, built before the drop.
        """
        self.client = pb.connect(pb.DIRECT)
        self.attempts = 1  # heaps built to get this one (``record.build_pile`` sets it)
        c = self.client
        pb.setGravity(0, 0, -9.81, physicsClientId=c)
        pb.setTimeStep(1 / 240, physicsClientId=c)
        pb.setPhysicsEngineParameter(deterministicOverlappingPairs=1, physicsClientId=c)
        ground_col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[1.5, 1.5, 0.05], physicsClientId=c)
        ground_vis = pb.createVisualShape(
            pb.GEOM_BOX, halfExtents=[1.5, 1.5, 0.05], rgbaColor=[1, 1, 1, 1], physicsClientId=c
        )
        self.ground = pb.createMultiBody(0, ground_col, ground_vis, basePosition=[0, 0, -0.05], physicsClientId=c)
        pb.changeDynamics(self.ground, -1, lateralFriction=0.9, physicsClientId=c)
        self.look = look
        if look is not None and look.tray is not None:
            self._tray(*look.tray)
        self.surround: dict[int, np.ndarray] = {}  # static block body -> its albedo (sim.domain.surround_share)
        for cx, cy, hx, hy, h, *rgb in look.surround if look is not None else ():
            self.surround[self._block(cx, cy, hx, hy, h)] = np.asarray(rgb, np.float32)
        trng = texture_rng or rng
        self.ground_texture = GroundTexture(trng)
        self.specs = {s.log_id: s for s in specs}
        self.textures = {s.log_id: BarkTexture(trng) if s.kind == "log" else PlainTexture(trng, s.kind) for s in specs}
        if look is not None:
            if look.ground_rgb is not None:
                self.ground_texture = PlainGround(trng, look.ground_rgb)
            for i, s in self.specs.items():
                if s.kind != "log" and i in look.object_rgb:
                    self.textures[i].base = np.asarray(look.object_rgb[i], np.float32)
        self.body_of: dict[int, int] = {}
        self.log_of: dict[int, int] = {}
        for s in specs:
            if heap:  # placed by _heap_place once it exists
                pos, yaw, tilt = [0.0, 0.0, 5.0], 0.0, 0.0
            else:
                yaw = rng.uniform(0, np.pi)
                tilt = rng.normal(0, 0.05)
                # just above the current pile top, so logs land rather than fall and stand up
                top = max([self.pose(i)[0][2] for i in self.body_of] + [0.0])
                lift = 2 * s.radius if s.kind == "log" else 2 * s.half_height
                pos = [rng.uniform(-spread_m, spread_m), rng.uniform(-spread_m, spread_m), top + lift + 0.03]
            # a log's local z (its axis) lies horizontal: roll it by 90 degrees, then yaw
            orn = drop_orientation(s, yaw, tilt)
            b = create_body(c, s, pos, orn)
            friction = 0.8 if s.kind == "log" else 0.7
            pb.changeDynamics(
                b,
                -1,
                lateralFriction=friction,
                rollingFriction=0.002,
                spinningFriction=0.002,
                linearDamping=0.1,
                angularDamping=0.3,
                physicsClientId=c,
            )
            self.body_of[s.log_id] = b
            self.log_of[b] = s.log_id
            if heap:
                self._heap_place(s.log_id, heap, rng)
            # drop one at a time so they stack into a pile rather than explode
            self.settle(seconds=0.3, max_seconds=1.0, v_tol=0.02)
        self.settle(seconds=1.0, max_seconds=3.0)
        # a log that landed on its end is laid down again where it stands (people do not pile logs upright);
        # in a heap, where a new log would go
        for _ in range(3):
            standing = [i for i in self.present if self.specs[i].kind == "log" and abs(self.rotation(i)[2, 2]) > 0.5]
            if not standing:
                break
            for i in standing:
                if heap:
                    self._heap_place(i, heap, rng)
                else:
                    pos, _ = self.pose(i)
                    top = max(self.pose(j)[0][2] for j in self.present)
                    self._lay(i, [pos[0], pos[1], top + 0.06], rng.uniform(0, np.pi))
                self.settle(seconds=0.3, max_seconds=1.0, v_tol=0.02)
        self.settle(seconds=1.0, max_seconds=3.0)

    def _tray(self, half_x: float, half_y: float, height: float, wall_m: float = 0.01) -> None:
        """Four static upright walls ``height`` high whose inner faces stand ``half_x`` / ``half_y`` (m) from the
        origin."""
        for sx, sy, ex, ey in (
            (1, 0, wall_m / 2, half_y + wall_m),
            (-1, 0, wall_m / 2, half_y + wall_m),
            (0, 1, half_x + wall_m, wall_m / 2),
            (0, -1, half_x + wall_m, wall_m / 2),
        ):
            self._block(sx * (half_x + wall_m / 2), sy * (half_y + wall_m / 2), ex, ey, height)

    def _block(self, cx: float, cy: float, half_x: float, half_y: float, height: float) -> int:
        """A static axis-aligned block standing on the support (a tray's wall, the pile's surroundings); its
        body id."""
        c = self.client
        half = [half_x, half_y, height / 2]
        col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=c)
        vis = pb.createVisualShape(pb.GEOM_BOX, halfExtents=half, rgbaColor=[1, 1, 1, 1], physicsClientId=c)
        return pb.createMultiBody(0, col, vis, basePosition=[cx, cy, height / 2], physicsClientId=c)

    def close(self):
        pb.disconnect(self.client)

    @property
    def present(self) -> list[int]:
        return sorted(self.body_of)

    def settle(self, seconds: float = 0.8, max_seconds: float = 3.0, v_tol: float = 0.005) -> None:
        """Step at least ``seconds`` and until every log is nearly at rest (or ``max_seconds``)."""
        steps = 0
        while True:
            for _ in range(24):
                pb.stepSimulation(physicsClientId=self.client)
            steps += 24
            t = steps / 240
            if t >= max_seconds:
                return
            if t >= seconds:
                speeds = [
                    np.linalg.norm(pb.getBaseVelocity(b, physicsClientId=self.client)[0]) for b in self.body_of.values()
                ]
                if not speeds or max(speeds) < v_tol:
                    return

    def pose(self, log_id: int) -> tuple[np.ndarray, np.ndarray]:
        p, q = pb.getBasePositionAndOrientation(self.body_of[log_id], physicsClientId=self.client)
        return np.array(p), np.array(q)

    def rotation(self, log_id: int) -> np.ndarray:
        _, q = self.pose(log_id)
        return np.array(pb.getMatrixFromQuaternion(q)).reshape(3, 3)

    def _lay(self, log_id: int, pos, yaw: float) -> None:
        """Put a log at ``pos`` (m) with its axis horizontal at ``yaw`` (rad), at rest."""
        orn = pb.getQuaternionFromEuler([np.pi / 2, 0, yaw])
        pb.resetBasePositionAndOrientation(self.body_of[log_id], pos, orn, physicsClientId=self.client)
        pb.resetBaseVelocity(self.body_of[log_id], [0, 0, 0], [0, 0, 0], physicsClientId=self.client)

    def _heap_place(self, log_id: int, heap: HeapParams, rng: np.random.Generator) -> None:
        """Lay a log of a heap where it stays, on other logs if it can.

        ``heap.tries`` random spots (centre in the square of half-width ``heap.spread_m``, any yaw), each just
        above what lies under it (``landing``); those with an end farther out than ``heap.reach_m`` come last.
        Spots above other logs are test-dropped for ``TRIAL_S``, lowest first, at most ``heap.trials`` of
        them, the world restored after each, until one comes to rest with nothing moving more than
        ``STILL_M``; the log goes there unless the bare-ground spot nearest the centre lies more than
        ``heap.lift_m`` lower (then there, if it holds too), else where things moved least.
        """
        s, body = self.specs[log_id], self.body_of[log_id]
        spots = []
        for _ in range(heap.tries):
            x, y = rng.uniform(-heap.spread_m, heap.spread_m), rng.uniform(-heap.spread_m, heap.spread_m)
            yaw = rng.uniform(0, np.pi)
            ax, ay = axis_of(yaw)
            far = float(np.hypot(abs(x) + abs(ax) * s.length / 2, abs(y) + abs(ay) * s.length / 2)) > heap.reach_m
            spots.append((far, self.landing(x, y, yaw, s, ignore=body), float(np.hypot(x, y)), x, y, yaw))
        on_ground = s.radius + 0.002
        above = sorted((t for t in spots if t[1] >= on_ground), key=lambda t: t[:2])
        ground = sorted((t for t in spots if t[1] < on_ground), key=lambda t: (t[0], t[2]))[:1]
        state = pb.saveState(physicsClientId=self.client)
        before = {i: self.pose(i)[0] for i in self.present if i != log_id}

        def trial(far, z, _, x, y, yaw):
            pb.restoreState(stateId=state, physicsClientId=self.client)
            self._lay(log_id, [x, y, z + 0.003], yaw)
            for _ in range(round(TRIAL_S * 240)):
                pb.stepSimulation(physicsClientId=self.client)
            # how far things moved, and how far they would go on at their present speed
            moved = max(
                [np.linalg.norm(self.pose(i)[0] - p) for i, p in before.items()]
                + [np.linalg.norm(self.pose(log_id)[0][:2] - [x, y])]
                + [np.linalg.norm(pb.getBaseVelocity(b, physicsClientId=self.client)[0]) * TRIAL_S for b in self.log_of]
            )
            return (far or moved >= STILL_M, moved, [x, y, z + 0.003], yaw)

        results = []
        for spot in above[: heap.trials]:
            results.append(trial(*spot))
            if not results[-1][0]:
                break
        if ground and (results == [] or results[-1][0] or ground[0][1] < results[-1][2][2] - heap.lift_m):
            g = trial(*ground[0])
            results.insert(0, g) if not g[0] else results.append(g)
        pb.restoreState(stateId=state, physicsClientId=self.client)
        pb.removeState(state, physicsClientId=self.client)
        best = next((r for r in results if not r[0]), None) or min(results, key=lambda r: r[1])
        self._lay(log_id, best[2], best[3])

    def landing(self, x: float, y: float, yaw: float, spec: LogSpec, ignore: int = -1) -> float:
        """Height (m) of the axis of ``spec`` lying at (x, y) with that yaw, lowered straight down until it
        touches what lies under it (vertical rays over its length and width; body ``ignore`` is looked
        through)."""
        along = np.linspace(-spec.length / 2, spec.length / 2, 13)
        across = np.linspace(-1, 1, 5) * spec.radius
        a, b = (v.ravel() for v in np.meshgrid(along, across))
        ax, ay = axis_of(yaw)
        px, py = x + a * ax + b * ay, y + a * ay - b * ax
        frm = np.stack([px, py, np.full_like(px, 2.0)], 1).tolist()
        to = np.stack([px, py, np.full_like(px, -0.01)], 1).tolist()
        z = np.array(
            [
                h[3][2] if h[0] >= 0 and h[0] != ignore else 0.0
                for h in pb.rayTestBatch(frm, to, physicsClientId=self.client)
            ]
        )
        # the log's underside lies sqrt(r^2 - b^2) below its axis at offset b across it
        return float((z + np.sqrt(np.maximum(spec.radius**2 - b**2, 0.0))).max())

    def rests_on(self) -> dict[int, set[int]]:
        """{log: set of logs resting on it}: a contact between A and B whose normal points up into A
        means A rests on B (the ground is not a log)."""
        pb.performCollisionDetection(physicsClientId=self.client)
        on = {i: set() for i in self.body_of}
        for a, ba in self.body_of.items():
            for b, bb in self.body_of.items():
                if a >= b:
                    continue
                for cp in pb.getContactPoints(bodyA=ba, bodyB=bb, physicsClientId=self.client):
                    nz = cp[7][2]  # contactNormalOnB points from B toward A
                    if cp[8] > 0.002:  # separated, not touching
                        continue
                    if nz > 0.25:
                        on[b].add(a)
                    elif nz < -0.25:
                        on[a].add(b)
        return on

    def layers(self) -> dict[int, int]:
        """{log: its layer}: 1 for a log that rests on no other log, else 1 + the highest layer it rests on
        (``rests_on``). The largest value is the pile's number of layers."""
        return support_layers(self.rests_on())

    def free_logs(self) -> list[int]:
        on = self.rests_on()
        return sorted(i for i, s in on.items() if not s)

    def remove(self, log_id: int) -> None:
        b = self.body_of.pop(log_id)
        del self.log_of[b]
        pb.removeBody(b, physicsClientId=self.client)

    def render(self, cam: SimCamera) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """-> RGB (H, W, 3) uint8 with textures, clean z-depth (H, W) float32 metres, instance ids uint16."""
        view, proj = cam.gl_matrices()
        W, H = cam.intr.width, cam.intr.height
        lk = self.look
        light = (
            FIXED_LIGHT
            if lk is None
            else dict(light_dir=lk.light_dir, ambient=lk.ambient, diffuse=lk.diffuse, gain=lk.gain)
        )
        _, _, rgba, zbuf, seg = pb.getCameraImage(
            W,
            H,
            viewMatrix=view,
            projectionMatrix=proj,
            renderer=pb.ER_TINY_RENDERER,
            lightDirection=list(light["light_dir"]),
            lightColor=[1, 1, 1],
            lightDistance=3.0,
            shadow=1,
            lightAmbientCoeff=light["ambient"],
            lightDiffuseCoeff=light["diffuse"],
            lightSpecularCoeff=0.05,
            flags=pb.ER_NO_SEGMENTATION_MASK * 0,
            physicsClientId=self.client,
        )
        rgba = np.asarray(rgba, np.uint8).reshape(H, W, 4)
        zbuf = np.asarray(zbuf, np.float32).reshape(H, W)
        seg = np.asarray(seg, np.int64).reshape(H, W)
        depth = cam.linear_depth(zbuf)
        ids = np.zeros((H, W), np.uint16)
        for b, lid in self.log_of.items():
            ids[seg == b] = lid
        shading = rgba[..., :3].astype(np.float32) / 255.0
        albedo = self._albedo(cam, depth, ids)
        for b, rgb in self.surround.items():  # background in the truth, its own colour
            albedo[seg == b] = rgb
        rgb = np.clip(shading * albedo * 255.0 * light["gain"], 0, 255).astype(np.uint8)
        return rgb, depth, ids

    def _albedo(self, cam: SimCamera, depth: np.ndarray, ids: np.ndarray) -> np.ndarray:
        H, W = depth.shape
        v, u = np.mgrid[0:H, 0:W]
        albedo = np.ones((H, W, 3), np.float32)
        hit = depth > 0
        P = cam.backproject_world(u[hit], v[hit], depth[hit])
        lid = ids[hit]
        out = np.empty((len(P), 3), np.float32)
        ground = lid == 0
        out[ground] = self.ground_texture.sample(P[ground, :2])
        for log_id in np.unique(lid[~ground]):
            sel = lid == log_id
            pos, _ = self.pose(int(log_id))
            R = self.rotation(int(log_id))
            local = (P[sel] - pos) @ R
            spec = self.specs[int(log_id)]
            tex = self.textures[int(log_id)]
            if spec.kind != "log":
                out[sel] = tex.sample(local)
                continue
            radial = np.hypot(local[:, 0], local[:, 1])
            axial = local[:, 2]
            r_here = spec.radius0 + (spec.radius1 - spec.radius0) * (axial / spec.length + 0.5)
            on_end = (np.abs(axial) > spec.length / 2 - 0.0015) & (radial < r_here - 0.002)
            col = tex.side(np.arctan2(local[:, 1], local[:, 0]) * r_here, axial)
            col[on_end] = tex.cut_end(radial[on_end])
            out[sel] = col
        albedo[hit] = out
        return albedo
