import filecmp

import numpy as np
import pandas as pd
import pytest

from autograsp.io.labelformats import read_cornell
from autograsp.sim.camera import SimCamera, look_at
from autograsp.sim.record import simulate_sequence
from autograsp.sim.sensor import NoiseModel, apply_noise

from conftest import small_config


@pytest.mark.parametrize("z", [0.5, 1.5])
def test_noise_spread_matches_model(z):
    m = NoiseModel(random_dropout=0.0)
    clean = np.full((400, 400), z, np.float32)
    noisy = apply_noise(clean, m, np.random.default_rng(0))
    assert np.all(noisy > 0)  # a flat plane has no discontinuity
    assert np.std(noisy - z) == pytest.approx(m.sigma(z), rel=0.03)
    assert abs(np.mean(noisy - z)) < 3 * m.sigma(z) / 400


def test_noise_drops_readings_at_discontinuities():
    m = NoiseModel(random_dropout=0.0, edge_dropout=1.0)
    clean = np.full((100, 100), 1.0, np.float32)
    clean[:, 50:] = 0.9  # a 10 cm step
    noisy = apply_noise(clean, m, np.random.default_rng(0))
    assert np.all(noisy[:, 49:51] == 0) and np.all(noisy[:, :45] > 0) and np.all(noisy[:, 55:] > 0)


def test_projection_matches_renderer(sim_raw):
    # every log's projected centre of its visible pixels lies on its projected axis segment
    import cv2

    seq = sim_raw / "train" / "pile00"
    obj = pd.read_parquet(seq / "truth/objects.parquet")
    seg = cv2.imread(str(seq / "truth/seg/0000.png"), cv2.IMREAD_UNCHANGED)
    for r in obj[(obj.frame == 0) & (obj.visible_px > 500)].itertuples():
        ys, xs = np.nonzero(seg == r.log_id)
        p0, p1 = np.array([r.u0_px, r.v0_px]), np.array([r.u1_px, r.v1_px])
        d = (p1 - p0) / np.linalg.norm(p1 - p0)
        pts = np.stack([xs, ys], 1) - p0
        dist = np.abs(pts[:, 0] * d[1] - pts[:, 1] * d[0])  # distance from the axis line
        assert np.median(dist) < r.diameter_px / 2


def test_removal_policy_takes_only_free_logs(sim_raw):
    obj = pd.read_parquet(sim_raw / "train/pile00/truth/objects.parquet")
    removed = obj[obj["removal_frame"] == obj["frame"] + 1]
    steps = pd.read_parquet(sim_raw / "train/pile00/truth/steps.parquet")
    assert len(removed) == len(steps) - 1 == obj["log_id"].nunique()  # one log per step until empty
    assert removed["free"].all()
    # and something was not free at the start: the pile is a pile
    assert not obj[obj.frame == 0]["free"].all()


def test_manual_labels_sit_on_the_next_removed_log(sim_raw):
    import cv2

    seq = sim_raw / "train/pile00"
    obj = pd.read_parquet(seq / "truth/objects.parquet")
    for k in range(obj["frame"].max() + 1):
        rects = read_cornell(seq / f"labels_manual/{k:04d}.txt")
        seg = cv2.imread(str(seq / f"truth/seg/{k:04d}.png"), cv2.IMREAD_UNCHANGED)
        nxt = obj[(obj.frame == k) & (obj.removal_frame == k + 1)]["log_id"].tolist()
        assert len(rects) > 0
        ids = seg[np.round(rects[:, 1]).astype(int), np.round(rects[:, 0]).astype(int)]
        assert set(ids.tolist()) <= set(nxt)


def test_manual_labels_of_every_free_log(tmp_path, sim_raw):
    """sim.manual_logs=free: each frame's manual labels sit on its visible free logs, every one of them (the
    next log among them); the recording is otherwise the same bytes as with the next log only."""
    import cv2

    out = tmp_path / "free"
    simulate_sequence(out, small_config(manual_logs="free"), "train", "pile00", faults=False)
    ref = sim_raw / "train/pile00"
    obj = pd.read_parquet(out / "truth/objects.parquet")
    more = 0
    for k in range(obj["frame"].max() + 1):
        rects = read_cornell(out / f"labels_manual/{k:04d}.txt")
        seg = cv2.imread(str(out / f"truth/seg/{k:04d}.png"), cv2.IMREAD_UNCHANGED)
        o = obj[obj.frame == k]
        free = set(o[o["free"] & (o["visible_px"] >= 150)]["log_id"])
        ids = set(seg[np.round(rects[:, 1]).astype(int), np.round(rects[:, 0]).astype(int)].tolist())
        assert ids <= free and len(free - ids) == 0, k
        assert set(o[o.removal_frame == k + 1]["log_id"]) <= ids
        more += len(rects) > len(read_cornell(ref / f"labels_manual/{k:04d}.txt"))
    assert more > 0  # some frame had more than one free log
    files = sorted(p.relative_to(ref) for p in ref.rglob("*") if p.is_file() and "labels_manual" not in p.parts)
    assert len(files) > 20 and all(filecmp.cmp(ref / f, out / f, shallow=False) for f in files)


def test_simulation_is_byte_identical(tmp_path, sim_raw):
    out = tmp_path / "again"
    simulate_sequence(out, small_config(), "train", "pile00", faults=False)
    ref = sim_raw / "train/pile00"
    files = sorted(p.relative_to(ref) for p in ref.rglob("*") if p.is_file())
    assert len(files) > 20
    for f in files:
        assert filecmp.cmp(ref / f, out / f, shallow=False), f


@pytest.mark.slow
def test_faults_are_injected_and_recorded(tmp_path):
    cfg = small_config(seed=3, logs_min=6, logs_max=6, p_two_removed=0.3, p_nothing_removed=0.3, p_camera_bumped=0.3)
    simulate_sequence(tmp_path / "s", cfg, "train", "s", faults=True)
    steps = pd.read_parquet(tmp_path / "s/truth/steps.parquet")
    assert set(steps["fault"]) - {"none"}, "with 90 % fault rates some fault must occur"
    obj = pd.read_parquet(tmp_path / "s/truth/objects.parquet")
    for r in steps.itertuples():
        if r.frame == 0:
            continue
        taken = obj[(obj.frame == r.frame - 1) & (obj.removal_frame == r.frame)]
        expect = {"two_removed": 2, "nothing_removed": 0}.get(r.fault, 1)
        assert len(taken) == expect, r


def test_look_at_axes():
    T = look_at([0, 0, 1], [0, 0, 0], up=(0, 1, 0))
    assert np.allclose(T[:3, 2], [0, 0, -1]) and np.allclose(T[:3, 0], [1, 0, 0]) and np.allclose(T[:3, 1], [0, -1, 0])
    from autograsp.io.camera import Camera

    cam = SimCamera(Camera(640, 480, 600, 600, 319.5, 239.5), T)
    uv, z = cam.project(np.array([[0.1, 0.0, 0.0]]))
    assert np.allclose(uv, [[319.5 + 60, 239.5]]) and np.allclose(z, 1)


@pytest.mark.slow
def test_two_removed_with_one_log_left_is_no_other_fault_and_bumps_are_recorded(tmp_path):
    """A ``two_removed`` draw when one log is left takes that log ('none'), never 'nothing_removed' (which
    skewed the fault rates); a bumped camera's pose of every frame is in truth/camera_poses.json, and the
    truth projected through it lands where the frame saw the log."""
    import json

    from autograsp.sim.rebuild import load_frame

    cfg = small_config(seed=1, logs_min=4, logs_max=4, p_two_removed=0.6, p_camera_bumped=0.3)
    seq = tmp_path / "s"
    simulate_sequence(seq, cfg, "train", "s", faults=True)
    steps = pd.read_parquet(seq / "truth/steps.parquet")
    assert "nothing_removed" not in set(steps["fault"]), steps  # its rate is 0
    assert (steps["fault"] == "two_removed").any() and (steps["fault"] == "camera_bumped").any(), steps
    poses = json.loads((seq / "truth/camera_poses.json").read_text())["frames"]
    assert [p["frame"] for p in poses] == steps["frame"].tolist()
    first_bumped = int(steps.loc[steps["fault"] == "camera_bumped", "frame"].min())
    cam0 = json.loads((seq / "camera.json").read_text())["T_world_camera"]
    assert all(p["T_world_camera"] == cam0 for p in poses[:first_bumped])
    assert poses[first_bumped]["T_world_camera"] != cam0
    rows, cam, _ = load_frame(seq, first_bumped)
    assert np.allclose(cam.T_world_camera, poses[first_bumped]["T_world_camera"])
    uv, _ = cam.project(rows[["x_m", "y_m", "z_m"]].to_numpy())
    assert np.allclose(uv, rows[["u_px", "v_px"]].to_numpy(), atol=1e-3)


def test_sim_config_defaults_are_the_sim_params_block_only():
    # issue 17: SimConfig repeated SimParams with other defaults (sensor ideal vs d435, no faults vs 0.05)
    import dataclasses

    from autograsp.config import SimParams
    from autograsp.sim.pipeline import config_from_params
    from autograsp.sim.record import SimConfig

    from autograsp.config.sensor import SensorBlocks

    keys = {f.name for f in dataclasses.fields(SimParams)}
    shared = {f.name: f for f in dataclasses.fields(SensorBlocks)}  # one declaration, a base of both classes
    for f in dataclasses.fields(SimConfig):
        if f.name in shared:
            assert f is shared[f.name] and f.name in keys, f.name
        elif f.name in keys:
            assert f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING, f.name
    sim = SimParams().replace(sensor="tof", logs_min=3, taper=0.2)
    train, test = config_from_params(sim, 4, "train"), config_from_params(sim, 4, "test")
    for name in keys & {f.name for f in dataclasses.fields(SimConfig)} - {"manual_logs"}:
        assert getattr(train, name) == getattr(test, name) == getattr(sim, name), name
    assert train.eye == sim.train_eye and test.eye == sim.test_eye and train.seed == 4
    assert (train.p_two_removed, train.p_nothing_removed, train.p_camera_bumped) == (0.05, 0.05, 0.05)
    assert (test.p_two_removed, test.p_nothing_removed, test.p_camera_bumped) == (0.0, 0.0, 0.0)
    assert (train.noise.sigma0_m, train.noise.k_per_m, train.noise.random_dropout) == (
        sim.noise_sigma0_m,
        sim.noise_k_per_m,
        sim.random_dropout,
    )
    assert config_from_params(sim, 4, "train", width=320).width == 320
    with pytest.raises(ValueError, match="split 'val'"):
        config_from_params(sim, 4, "val")
