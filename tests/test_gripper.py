"""The simulated parallel-jaw gripper and scenes rebuilt from a recording's truth."""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
import pybullet as pb
import pytest

from autograsp.io.images import BadInput
from autograsp.sim.gripper import GripperSpec, camera_grasp_to_world, execute_grasp, frame_from_axes, quat_from_matrix
from autograsp.sim.rebuild import (
    PileDynamics,
    frame_rows,
    instance_iou,
    load_frame,
    rebuild_iou,
    rebuild_scene,
    render_ids,
)
from autograsp.sim.scene import frustum_mesh

RADIUS, LENGTH = 0.03, 0.30


def one_log_world(yaw: float = 0.3):
    """A DIRECT client with the simulator's ground and one settled log lying flat: (client, {1: body})."""
    c = pb.connect(pb.DIRECT)
    pb.setGravity(0, 0, -9.81, physicsClientId=c)
    pb.setTimeStep(1 / 240, physicsClientId=c)
    pb.setPhysicsEngineParameter(deterministicOverlappingPairs=1, physicsClientId=c)
    g = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[1.5, 1.5, 0.05], physicsClientId=c)
    ground = pb.createMultiBody(0, g, basePosition=[0, 0, -0.05], physicsClientId=c)
    pb.changeDynamics(ground, -1, lateralFriction=0.9, physicsClientId=c)
    v, _, _ = frustum_mesh(RADIUS, RADIUS, LENGTH)
    col = pb.createCollisionShape(pb.GEOM_MESH, vertices=v.tolist(), physicsClientId=c)
    b = pb.createMultiBody(
        float(np.pi * RADIUS**2 * LENGTH * 600),
        col,
        basePosition=[0, 0, RADIUS + 0.001],
        baseOrientation=pb.getQuaternionFromEuler([np.pi / 2, 0, yaw]),
        physicsClientId=c,
    )
    pb.changeDynamics(
        b,
        -1,
        lateralFriction=0.8,
        rollingFriction=0.002,
        spinningFriction=0.002,
        linearDamping=0.1,
        angularDamping=0.3,
        physicsClientId=c,
    )
    for _ in range(240):
        pb.stepSimulation(physicsClientId=c)
    return c, {1: b}


def top_grasp(client, bodies, offset_m: float = 0.0):
    """Surface point on top of log 1 (shifted ``offset_m`` along the closing axis) and the closing axis:
    horizontal, normal to the log."""
    pos, q = pb.getBasePositionAndOrientation(bodies[1], physicsClientId=client)
    axis = np.array(pb.getMatrixFromQuaternion(q)).reshape(3, 3)[:, 2]
    closing = np.cross([0, 0, 1.0], axis)
    closing /= np.linalg.norm(closing)
    return np.array(pos) + [0, 0, RADIUS] + closing * offset_m, closing


def trial(opening_m, offset_m=0.0, spec=GripperSpec(), approach=(0, 0, -1.0), on_ground=False):
    c, bodies = one_log_world()
    try:
        centre, closing = top_grasp(c, bodies, offset_m)
        if on_ground:  # the surface point a depth camera sees beside the log
            centre[2] = 0.0
        z0 = pb.getBasePositionAndOrientation(bodies[1], physicsClientId=c)[0][2]
        out = execute_grasp(c, spec, centre, closing, opening_m, np.array(approach), bodies)
        pose = pb.getBasePositionAndOrientation(bodies[1], physicsClientId=c)
        n_bodies = pb.getNumBodies(physicsClientId=c)
        return out, z0, pose, n_bodies
    finally:
        pb.disconnect(c)


@pytest.mark.slow
def test_good_grasp_lifts_the_log():
    out, z0, (pos, _), n_bodies = trial(1.3 * 2 * RADIUS)
    assert out.success and out.lifted_id == 1 and out.reason == ""
    assert not out.collision_on_approach and out.collided_with == -1 and not out.slipped
    assert not out.opening_clipped and out.opening_m == pytest.approx(0.078)
    assert pos[2] - z0 > 0.9 * GripperSpec().lift_m  # still in the hand at the top
    assert n_bodies == 2  # ground and log: the hand was removed
    # along a slanted camera ray too (the closing axis is made normal to it)
    slanted = np.array([0.0, 0.3, -0.95])
    assert trial(0.078, approach=slanted / np.linalg.norm(slanted))[0].success


@pytest.mark.slow
def test_opening_beyond_the_stroke_is_clipped():
    out = trial(0.2)[0]
    assert out.opening_clipped and out.opening_m == GripperSpec().max_opening_m
    assert out.success  # 85 mm still fits a 60 mm log


@pytest.mark.slow
def test_opening_narrower_than_the_log_misses():
    out, z0, (pos, _), _ = trial(0.5 * 2 * RADIUS)
    assert not out.success and out.lifted_id == -1
    assert out.collision_on_approach and out.collided_with == 1  # the fingertips land on the log
    assert out.reason == "collision on approach; nothing lifted"
    assert abs(pos[2] - z0) < 0.01


@pytest.mark.slow
def test_centre_off_the_log_misses():
    # beside the log, its near finger clear of it: the fingers close on air above the ground
    out = trial(1.3 * 2 * RADIUS, offset_m=3 * RADIUS)[0]
    assert not out.success and out.lifted_id == -1 and out.reason == "nothing lifted"
    assert not out.collision_on_approach and out.disturbed == ()
    # the surface point on the ground beside the log: the fingertips stop on the ground
    out = trial(1.3 * 2 * RADIUS, offset_m=4 * RADIUS, on_ground=True)[0]
    assert not out.success and out.collided_with == 0 and out.reason == "collision on approach; nothing lifted"


@pytest.mark.slow
def test_weak_grip_lets_the_log_go():
    out = trial(1.3 * 2 * RADIUS, spec=GripperSpec(force_n=0.5))[0]
    assert not out.success and out.lifted_id == -1 and "collision" not in out.reason


@pytest.mark.slow
def test_step_budget_ends_a_trial_with_timeout():
    out = trial(0.078, spec=GripperSpec(max_steps=200))[0]
    assert not out.success and out.reason == "timeout" and out.n_steps == 200


@pytest.mark.slow
def test_same_inputs_same_outcome():
    a, _, pose_a, _ = trial(0.078)
    b, _, pose_b, _ = trial(0.078)
    assert a == b
    assert pose_a == pose_b  # bit for bit


def test_gripper_frame_is_orthonormal_and_closes_normal_to_the_approach():
    Rg = frame_from_axes([1.0, 0.0, 0.5], [0.0, 0.0, -2.0])
    assert np.allclose(Rg.T @ Rg, np.eye(3)) and np.linalg.det(Rg) == pytest.approx(1.0)
    assert np.allclose(Rg[:, 0], [1, 0, 0]) and np.allclose(Rg[:, 2], [0, 0, -1])
    back = np.array(pb.getMatrixFromQuaternion(quat_from_matrix(Rg))).reshape(3, 3)
    assert np.allclose(back, Rg, atol=1e-9)
    with pytest.raises(ValueError, match="parallel"):
        frame_from_axes([0, 0, 1.0], [0, 0, -1.0])
    with pytest.raises(ValueError, match="positive"):
        dataclasses.replace(GripperSpec(), max_opening_m=0.0)


def test_camera_grasp_to_world_follows_the_camera_ray():
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])  # looking straight down
    T[:3, 3] = [0.1, 0.0, 1.0]
    c, axis, opening, ray = camera_grasp_to_world(
        {"center_m": [0.0, 0.0, 0.9], "axis": [0.0, 1.0, 0.0], "opening_m": 0.05}, T
    )
    assert np.allclose(c, [0.1, 0.0, 0.1]) and np.allclose(axis, [0, -1, 0]) and opening == 0.05
    assert np.allclose(ray, [0, 0, -1])


def test_instance_iou_counts_pixels():
    truth = np.zeros((10, 10), np.uint16)
    truth[2:6, 2:6] = 1  # 16 px
    truth[7:9, 0:5] = 2  # 10 px
    rendered = np.zeros_like(truth)
    rendered[2:6, 4:8] = 1  # half of log 1, plus 8 px outside
    rendered[7:9, 0:5] = 2
    assert instance_iou(rendered, truth) == {1: pytest.approx(8 / 24), 2: 1.0}
    assert instance_iou(np.zeros_like(truth), truth) == {1: 0.0, 2: 0.0}


def test_frame_rows_names_the_file_and_the_column():
    df = pd.DataFrame({"frame": [0], "log_id": [1], "x_m": [0.0]})
    with pytest.raises(BadInput, match=r"objects\.parquet: missing column\(s\) y_m"):
        frame_rows(df, 0, "seq/truth/objects.parquet")


@pytest.mark.slow
def test_rebuilt_frame_matches_the_recorded_truth(sim_raw):
    seq = sim_raw / "train" / "pile00"
    rows, cam, seg = load_frame(seq, 0)
    dyn = PileDynamics()
    client, bodies = rebuild_scene(rows, dyn)
    try:
        assert sorted(bodies) == rows["log_id"].tolist()
        iou = instance_iou(render_ids(client, cam, bodies), seg)
    finally:
        pb.disconnect(client)
    visible = rows.loc[rows["visible_px"] > 0, "log_id"].tolist()
    assert sorted(iou) == visible and len(visible) >= 3
    assert min(iou.values()) >= 0.9, iou
    # a different frame's poses do not fit frame 0: the check can fail
    obj = pd.read_parquet(seq / "truth" / "objects.parquet")
    shifted = rows.assign(x_m=rows["x_m"] + 0.03)
    client, bodies = rebuild_scene(shifted, dyn)
    try:
        moved = instance_iou(render_ids(client, cam, bodies), seg)
    finally:
        pb.disconnect(client)
    assert max(moved.values()) < 0.9
    assert obj["frame"].max() >= 1 and min(rebuild_iou(seq, 1, dyn).values()) >= 0.9
