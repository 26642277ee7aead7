"""Truth geometry for any shape (autograsp.judge.shapes) and the validity rule it gives to objects that are not logs."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation

from autograsp.core import rect as R
from autograsp.judge.shapes import Shape, grasp_geometry, line_intervals, pose_in_camera, shape_of
from autograsp.sim.camera import SimCamera, look_at
from autograsp.io.camera import Camera
from autograsp.judge.validity import apparent_diameter_px, grasp_validity

INTR = Camera(640, 480, 615.0, 615.0, 319.5, 239.5, 0.001)
TEST_EYE = (0.28, 0.20, 0.88)  # the default test camera: oblique, as sim.test_eye


def _log_row(cam: SimCamera, pos, yaw, r0, r1, length, lid=1) -> dict:
    """A truth row of a log lying at ``pos`` with that yaw, as sim.record writes it."""
    q = Rotation.from_euler("xyz", [np.pi / 2, 0, yaw]).as_quat()
    axis = Rotation.from_quat(q).as_matrix()[:, 2]
    ends = np.stack([pos - axis * length / 2, pos + axis * length / 2])
    uv, z = cam.project(ends)
    d = uv[1] - uv[0]
    return dict(
        log_id=lid,
        free=True,
        x_m=pos[0],
        y_m=pos[1],
        z_m=pos[2],
        qx=q[0],
        qy=q[1],
        qz=q[2],
        qw=q[3],
        radius0_m=r0,
        radius1_m=r1,
        length_m=length,
        u0_px=uv[0, 0],
        v0_px=uv[0, 1],
        u1_px=uv[1, 0],
        v1_px=uv[1, 1],
        z0_cam_m=z[0],
        z1_cam_m=z[1],
        axis_angle_deg=float(R.wrap_angle(np.rad2deg(np.arctan2(d[1], d[0])))),
    )


def test_a_log_by_its_shape_gets_the_log_rules_diameter_and_angle():
    """The shape rule and the log rule measure the same things on logs seen by the oblique test camera:
    width = apparent diameter within 2 % (the log rule interpolates radius and depth along the projected
    axis, the geometry meets the log where the ray does), the contact normals' angle (in 3-D, seen in the image at the
    contact) = the angle to the normal of the log's projected axis within 6 degrees: perspective on the
    oblique camera turns a 3-D normal off the image normal by up to 5 degrees. Logs therefore keep the log
    rule in ``grasp_validity``; these are the bounds of what the shape rule would change."""
    rng = np.random.default_rng(3)
    cam = SimCamera(INTR, look_at(TEST_EYE, (0, 0, 0)))
    intr = (INTR.fx, INTR.fy, INTR.cx, INTR.cy)
    worst_w, worst_a = 0.0, 0.0
    for _ in range(40):
        r0, length = rng.uniform(0.025, 0.042), rng.uniform(0.22, 0.4)
        r1 = r0 * (1 - rng.uniform(0, 0.15))
        row = _log_row(
            cam,
            np.array([rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), (r0 + r1) / 2]),
            rng.uniform(0, np.pi),
            r0,
            r1,
            length,
        )
        t = rng.uniform(0.2, 0.8)
        x, y = (1 - t) * np.array([row["u0_px"], row["v0_px"]]) + t * np.array([row["u1_px"], row["v1_px"]])
        theta = float(R.normal_angle(row["axis_angle_deg"])) + rng.uniform(-25, 25)
        g = grasp_geometry(shape_of(row), *pose_in_camera(row, cam.T_world_camera), intr, x, y, theta, 40.0)
        d = apparent_diameter_px(pd.Series(row), x, y, INTR.fx)
        worst_w = max(worst_w, abs(g.width_px / d - 1))
        worst_a = max(worst_a, abs(g.angle_err_deg - R.angle_diff(theta, R.normal_angle(row["axis_angle_deg"]))))
        assert not g.blocked
    assert worst_w < 0.02, worst_w
    assert worst_a < 6.0, worst_a


def _upright(shape: Shape, depth_m: float):
    """A camera looking straight down at ``shape`` standing upright, its base centre ``depth_m`` away."""
    Rm = Rotation.from_euler("x", 180, degrees=True).as_matrix()  # local z (up) toward the camera
    return Rm, np.array([0.0, 0.0, depth_m - shape.extents_m[2] / 2])


def test_a_bowl_is_taken_by_its_rim_not_in_its_hollow():
    """A bowl seen from above: a radial grasp on its rim needs the wall's thickness and is antipodal; a
    grasp in its hollow no wider than the bowl is blocked by the rim; a tangential grasp on the rim is not
    antipodal."""
    bowl = Shape("bowl", radius0_m=0.045, radius1_m=0.06, length_m=0.05, wall_m=0.005)
    Rm, t = _upright(bowl, 0.8)
    intr = (600.0, 600.0, 320.0, 240.0)
    z_rim = 0.8 - 0.05
    u_rim = 320 + (0.06 - 0.0025) * 600 / z_rim
    rim = grasp_geometry(bowl, Rm, t, intr, u_rim, 240, 0.0, 0.005 * 600 / z_rim * 1.3)
    assert rim.width_px == pytest.approx(0.005 * 600 / z_rim, rel=0.05)
    assert rim.angle_err_deg < 5 and not rim.blocked
    assert grasp_geometry(bowl, Rm, t, intr, u_rim, 240, 90.0, 5.0).angle_err_deg > 80
    hollow = grasp_geometry(bowl, Rm, t, intr, 320, 240, 0.0, 2 * 0.06 * 600 / z_rim)
    assert hollow.blocked
    # the same centre with jaws opening wider than the bowl closes around it
    assert not grasp_geometry(bowl, Rm, t, intr, 320, 240, 0.0, 2.5 * 0.06 * 600 / z_rim).blocked


def test_validity_by_shape_for_a_box_and_a_cylinder():
    """grasp_validity on a mixed frame: across a box's narrow side valid, along it too_big when the
    opening is set for the narrow side... and a standing cylinder across its top at any angle valid."""
    intr = (600.0, 600.0, 320.0, 240.0)
    T = np.eye(4)  # world = camera
    box_q = Rotation.from_euler("x", 180, degrees=True).as_quat()
    rows = pd.DataFrame(
        [
            dict(
                log_id=1,
                kind="box",
                free=True,
                x_m=0.0,
                y_m=0.0,
                z_m=0.8,
                qx=box_q[0],
                qy=box_q[1],
                qz=box_q[2],
                qw=box_q[3],
                size_x_m=0.12,
                size_y_m=0.04,
                size_z_m=0.03,
                wall_m=0.0,
                shape_radius0_m=0.0,
                shape_radius1_m=0.0,
                shape_length_m=0.0,
                radius0_m=0.02,
                radius1_m=0.02,
                length_m=0.12,
                axis_angle_deg=0.0,
            ),
            dict(
                log_id=2,
                kind="cylinder",
                free=True,
                x_m=0.2,
                y_m=0.0,
                z_m=0.8,
                qx=box_q[0],
                qy=box_q[1],
                qz=box_q[2],
                qw=box_q[3],
                size_x_m=0.0,
                size_y_m=0.0,
                size_z_m=0.0,
                wall_m=0.0,
                shape_radius0_m=0.02,
                shape_radius1_m=0.02,
                shape_length_m=0.1,
                radius0_m=0.02,
                radius1_m=0.02,
                length_m=0.1,
                axis_angle_deg=0.0,
            ),
        ]
    )
    seg = np.zeros((480, 640), np.uint16)
    seg[200:280, 240:400] = 1
    seg[210:270, 440:490] = 2
    narrow_px = 0.04 * 600 / 0.8
    u_cyl = 320 + 0.2 * 600 / 0.75
    rects = [
        [320, 240, 90.0, 10, narrow_px * 1.3],
        [320, 240, 0.0, 10, narrow_px * 1.3],
        [u_cyl, 240, 37.0, 10, 0.04 * 600 / 0.75 * 1.2],
    ]
    v = grasp_validity(rects, seg, rows, 600.0, 20.0, 0.9, 1.8, (intr, T))
    assert v["fail"].tolist() == ["", "too_small", ""]
    assert v.loc[0, "open_ratio"] == pytest.approx(1.3, rel=0.02)
    with pytest.raises(ValueError, match="needs the frame's camera"):
        grasp_validity(rects, seg, rows, 600.0, 20.0, 0.9, 1.8)


def test_line_intervals_merge_overlapping_parts_into_one_crossing():
    """A bowl's overlapping wall boxes are one wall: a line through the wall crosses once; a line through
    the bowl's middle at rim height crosses two walls."""
    bowl = Shape("bowl", radius0_m=0.04, radius1_m=0.05, length_m=0.06, wall_m=0.005)
    through_wall = line_intervals(bowl, [0.0, -0.2, 0.02], [0.0, 1.0, 0.0])
    assert len(through_wall) == 2  # near wall and far wall
    lo, hi = through_wall[0][:2]
    assert hi - lo == pytest.approx(0.005, abs=0.0015)
    assert line_intervals(bowl, [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]) == []


def _small_mixed_pile(tmp_path, n: int, **shares):
    """Simulate one 320x240 test pile of ``n`` mixed objects drawn by ``shares`` (``MixedParams`` share_*),
    seed 5 -> (sequence folder, SimConfig, truth objects, camera.json, intrinsics, T_world_camera)."""
    from autograsp.config import MixedParams, SimParams
    from autograsp.sim.pipeline import config_from_params
    from autograsp.sim.record import simulate_sequence

    mixed = MixedParams(objects_min=n, objects_max=n, **shares)
    cfg = config_from_params(
        SimParams(objects="mixed", mixed=mixed), 5, "test", width=320, height=240, fx=307.5, fy=307.5
    )
    seq = tmp_path / "pile00"
    simulate_sequence(seq, cfg, "test", "pile00", faults=False)
    objs = pd.read_parquet(seq / "truth" / "objects.parquet")
    camera = pd.read_json(seq / "camera.json", typ="series")
    return (
        seq,
        cfg,
        objs,
        camera,
        (camera["fx"], camera["fy"], camera["cx"], camera["cy"]),
        np.asarray(camera["T_world_camera"], float),
    )


def test_a_mixed_pile_records_its_shapes_and_rebuilds(tmp_path):
    """``sim.objects: mixed``: a small pile of one object of each kind is recorded with its shapes in the
    truth, its manual labels are valid by the shape rule, and the trials' rebuild puts the same bodies back
    (instance masks of the rebuilt frame 0 match the recording's)."""
    import cv2

    from autograsp.io.labelformats import read_cornell
    from autograsp.sim.rebuild import PileDynamics, rebuild_iou

    seq, cfg, objs, camera, intr, T = _small_mixed_pile(
        tmp_path, 4, share_box=1, share_cylinder=1, share_bowl=1, share_log=1
    )
    assert {"kind", "size_x_m", "wall_m", "shape_length_m"} <= set(objs.columns)
    assert set(objs["kind"]) <= {"log", "cylinder", "box", "bowl"} and objs["kind"].nunique() >= 2
    verdicts = []
    for f in sorted((seq / "labels_manual").glob("*.txt")):
        rects = read_cornell(f)
        if len(rects):
            seg = cv2.imread(str(seq / "truth" / "seg" / f"{f.stem}.png"), cv2.IMREAD_UNCHANGED)
            v = grasp_validity(rects, seg, objs[objs["frame"] == int(f.stem)], camera["fx"], 20.0, 0.9, 1.8, (intr, T))
            verdicts += v["valid"].tolist()
    assert len(verdicts) >= 5 and np.mean(verdicts) >= 0.8, verdicts
    # evaluate's true rectangles of the object taken next are the simulated person's, for every kind
    # (a standing cylinder and a bowl from above, through reference.top_rects and the frame's camera)
    from autograsp.evaluate import free_log_rects

    n_upright = 0
    for f in sorted((seq / "labels_manual").glob("*.txt")):
        seg = cv2.imread(str(seq / "truth" / "seg" / f"{f.stem}.png"), cv2.IMREAD_UNCHANGED)
        taken = objs[(objs["frame"] == int(f.stem)) & (objs["removal_frame"] == int(f.stem) + 1)]
        r = free_log_rects(
            taken, seg, camera["fx"], cfg.jaw_width_m, cfg.manual_open_factor, cfg.manual_per_object, (intr, T)
        )
        m = read_cornell(f)
        assert r.shape == m.shape, f.name
        assert np.allclose(r[:, [0, 1, 3, 4]], m[:, [0, 1, 3, 4]], atol=0.01) and np.all(
            R.angle_diff(r[:, 2], m[:, 2]) < 0.05
        )  # Cornell corners keep 3 decimals: 0.01 deg on a 2.4 px rim grasp
        n_upright += int(
            taken["kind"].isin(["bowl"]).any() or ((taken["kind"] == "cylinder") & (taken["axis_z"].abs() > 0.7)).any()
        )
    assert n_upright >= 1  # the pile has a bowl or a standing cylinder taken
    iou = rebuild_iou(seq, 0, PileDynamics())
    assert np.median(list(iou.values())) > 0.8, iou
