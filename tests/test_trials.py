"""Grasp trials: the policies, the trial loop, clearing, the outcome table and its summary, the stage."""

from __future__ import annotations

import ast
import math

import numpy as np
import pandas as pd
import pytest

from autograsp.config import TrialsParams
from autograsp.io.camera import Camera
from autograsp.io.recording import scan_recordings
from autograsp.io.schemas import TRIAL_OUTCOMES
from autograsp.io.tables import write_table
from autograsp.trials import (
    FAILURES,
    View,
    clear_pile,
    height_map,
    naive_grasp,
    oracle_grasp,
    read_depth_m,
    run_trials,
    select_frames,
    summarise,
    trials_figure,
)
from conftest import REPO

from lazy import lazy

torch = lazy("torch")
pytestmark = pytest.mark.torch  # its tests share the one xdist worker that imports torch (conftest.py)

# the tests' simulated recordings (conftest.small_config) are made with seed 7
SIM_SEED = 7
SMALL = dict(
    size=96,
    crop_px=96,
    head_width=64,
    roi_batch=32,
    rpn_pre_nms_train=100,
    rpn_post_nms_train=50,
    rpn_pre_nms_test=100,
    rpn_post_nms_test=50,
)


def down_camera(W=160, H=120, f=200.0, height_m=1.0):
    """A camera ``height_m`` above the origin looking straight down (image x = world x, image y = -world y)."""
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])
    T[2, 3] = height_m
    return Camera(W, H, f, f, (W - 1) / 2, (H - 1) / 2), T


def bar_depth(cam, T, angle_deg, centre=(100, 50), half_len=40, radius_px=6, top_m=0.06):
    """Depth (m) of flat ground seen from above with one raised bar (a log's top) across it."""
    d = np.full((cam.height, cam.width), T[2, 3], np.float32)
    yy, xx = np.mgrid[0 : cam.height, 0 : cam.width]
    a = np.deg2rad(angle_deg)
    along = (xx - centre[0]) * np.cos(a) + (yy - centre[1]) * np.sin(a)
    across = -(xx - centre[0]) * np.sin(a) + (yy - centre[1]) * np.cos(a)
    on = (np.abs(along) <= half_len) & (np.abs(across) <= radius_px)
    # a rounded top: highest on the bar's centre line, a slight slope toward one end so the peak is unique
    d[on] -= (top_m * np.sqrt(1 - (across[on] / (radius_px + 1)) ** 2) - 1e-4 * along[on]).astype(np.float32)
    return d


# --- policies (no physics) -----------------------------------------------------------------------------------


def test_oracle_takes_the_middle_manual_rectangle():
    m = np.array([[10.0, 1, 5, 2, 3], [20.0, 2, 5, 2, 3], [30.0, 3, 5, 2, 3], [40.0, 4, 5, 2, 3]])
    assert oracle_grasp(m)[0] == 30.0
    assert oracle_grasp(np.zeros((0, 5))) is None


def test_height_map_is_world_z():
    cam, T = down_camera()
    d = np.full((cam.height, cam.width), 0.9, np.float32)
    d[0, 0] = 0.0
    h = height_map(d, cam, T)
    assert np.allclose(h[1:], 0.1) and h[0, 0] == -np.inf


@pytest.mark.parametrize("angle", [0.0, 30.0, -60.0, 89.0])
def test_naive_grasps_the_highest_bar_across_its_axis(angle):
    cam, T = down_camera()
    d = bar_depth(cam, T, angle)
    g = naive_grasp(d, cam, T, opening_m=0.07, jaw_m=0.02, window_px=15, band_m=0.01)
    x, y, theta, w, h = g
    # on the bar's top line, closing across it: normal to the bar's direction
    a = np.deg2rad(angle)
    assert abs(-(x - 100) * np.sin(a) + (y - 50) * np.cos(a)) <= 1.5
    diff = abs((theta - (angle + 90) + 90) % 180 - 90)
    assert diff < 5, (theta, angle)
    z = d[int(y), int(x)]
    assert h == pytest.approx(0.07 * 200 / z, rel=0.02) and w == pytest.approx(0.02 * 200 / z, rel=0.02)
    # another bar, higher, elsewhere: the naive policy goes there
    d2 = np.minimum(d, bar_depth(cam, T, 0.0, centre=(40, 90), half_len=20, top_m=0.09))
    assert naive_grasp(d2, cam, T, 0.07, 0.02, 15, 0.01)[1] > 80
    assert naive_grasp(np.zeros_like(d), cam, T, 0.07, 0.02, 15, 0.01) is None


def test_select_frames_keeps_labelled_test_frames_evenly_spread():
    keys = [("test", "a", k) for k in range(10)] + [("train", "b", 0), ("test", "c", 0)]
    frames = pd.DataFrame(
        [dict(split=s, sequence=q, frame=k, objects_path="o" if q != "c" else "", seg_path="s") for s, q, k in keys]
    )
    manual = pd.DataFrame(
        [dict(split=s, sequence=q, frame=k, x=0.0, y=0.0, theta=0.0, w=1.0, h=1.0) for s, q, k in keys if k != 9]
    )
    sel = select_frames(frames, manual, 3)
    assert sel["frame"].tolist() == [0, 4, 8]  # frame 9 has no label, train and truthless frames are left out
    assert len(select_frames(frames, manual, 50)) == 9
    assert len(select_frames(frames, manual, 0)) == 0


def _trial(
    policy, mode="frame", key="test/a/0000", success=True, failure="", n_logs=3, pick=-1, intended=None, n_disturbed=0
):
    row = {c: 0 for c in TRIAL_OUTCOMES}
    row.update(
        mode=mode,
        policy=policy,
        frame_key=key,
        success=success,
        failure=failure,
        n_logs=n_logs,
        pick=pick,
        intended=success if intended is None else intended,
        n_disturbed=n_disturbed,
    )
    return row


def test_summary_rates_failure_shares_and_clearance():
    t = pd.DataFrame(
        [
            _trial("detector"),
            _trial("detector", key="test/a/0001", success=False, failure="collision", n_disturbed=2),
            _trial("oracle"),
            _trial("oracle", key="test/a/0001"),
            _trial("naive", success=False, failure="missed"),
            _trial("naive", key="test/a/0001", success=False, failure="slipped"),
            # clearing a 3-log pile: ok, fail, ok, ok -> 3 of 3 in 4 picks
            *[
                _trial("detector", "clearing", "test/a/0000", s, "" if s else "missed", n, i)
                for i, (s, n) in enumerate([(True, 3), (False, 2), (True, 2), (True, 1)])
            ],
            # naive on the same pile: three failures in a row
            *[_trial("naive", "clearing", "test/a/0000", False, "collision", 3, i) for i in range(3)],
        ]
    )
    s = summarise(t, ("detector", "oracle", "naive"), ("detector", "naive"))
    assert s["n_trials"] == 6 and s["n_frames"] == 2
    assert s["grasp_success_rate"] == 0.5 and s["oracle_success_rate"] == 1.0 and s["naive_success_rate"] == 0.0
    assert s["detector_fail_collision"] == 0.5 and s["naive_fail_missed"] == 0.5 and s["naive_fail_slipped"] == 0.5
    assert s["detector_disturbed_per_trial"] == 1.0
    assert sum(s[f"naive_fail_{k}"] for k in FAILURES) == 1.0
    assert s["clearance_rate"] == 1.0 and s["picks_per_log"] == pytest.approx(4 / 3)
    assert s["naive_clearance_rate"] == 0.0 and s["naive_picks_per_log"] is None
    assert s["n_piles"] == 1 and s["n_clearing_picks"] == 7
    assert s["naive_picks_per_log_reason"] == "no log removed" and "clearance_rate_reason" not in s
    # a 95 % Wilson interval beside every rate: around it, inside [0, 1], wide at 2 trials, not empty at 0 / 2
    rates = [k for k in s if k.endswith(("_rate", *(f"_fail_{f}" for f in FAILURES)))]
    assert rates and all(f"{k}_ci" in s for k in rates), [k for k in rates if f"{k}_ci" not in s]
    for k in rates:
        lo, hi = s[f"{k}_ci"]
        assert 0.0 <= lo <= s[k] <= hi <= 1.0 and hi - lo > 0.3, (k, s[k], lo, hi)
    assert s["naive_success_rate_ci"][1] > 0.5  # 0 of 2 rules out little
    assert s["clearance_rate_ci"] == pytest.approx([0.4385, 1.0], abs=1e-3)  # 3 of 3 logs
    # no detector trials at all: None, not NaN or 0, and the reason beside it
    s2 = summarise(t[t["policy"] != "detector"], ("detector",), ())
    assert s2["grasp_success_rate"] is None and s2["grasp_success_rate_reason"] == "no frame trials of this policy"


def test_without_truth_the_trials_are_null_with_the_reason(tmp_path):
    """A real recording (truth/ absent): no scene to rebuild, so no trial; every rate is null and says why,
    and reports/trials.json is strict JSON."""
    from autograsp.trials import run_trials, why_no_trials, write_summary_json

    frames = pd.DataFrame(
        [
            dict(split=s, sequence=q, frame=k, objects_path="", seg_path="", rgb_path="", depth_path="")
            for s, q, k in [("train", "a", 0), ("test", "b", 0), ("test", "b", 1)]
        ]
    )
    manual = pd.DataFrame([dict(split="test", sequence="b", frame=0, x=0.0, y=0.0, theta=0.0, w=1.0, h=1.0)])
    table, summary, figure = run_trials(frames, manual, tmp_path, TrialsParams(), 0, policies=("oracle", "naive"))
    assert len(table) == 0 and figure == [] and summary["n_trials"] == 0 and summary["n_piles"] == 0
    nulls = [k for k, v in summary.items() if v is None and not k.endswith("_ci")]
    assert "oracle_success_rate" in nulls and "naive_clearance_rate" in nulls
    for k in nulls:
        assert summary[f"{k}_reason"].startswith("no simulation truth (truth/ absent)"), k
    # an interval is null exactly where its rate is, and the rate's reason says why
    assert all(summary[k[:-3]] is None for k, v in summary.items() if k.endswith("_ci") and v is None)
    write_summary_json(tmp_path / "t.json", summary)
    import json

    back = json.loads((tmp_path / "t.json").read_text(), parse_constant=lambda c: pytest.fail(f"{c} in JSON"))
    assert back == summary
    # with truth but the oracle's labels missing, the frame trials say that instead
    frames.loc[frames["split"] == "test", ["objects_path", "seg_path"]] = "truth/x"
    assert why_no_trials(frames, manual.iloc[:0], TrialsParams()) == (
        "no test frame with truth has a manual label (the oracle's)",
        "",
    )
    assert (
        why_no_trials(frames[frames["split"] == "train"], manual, TrialsParams())[0]
        == "no test split in the recordings"
    )


def test_trials_params_refuse_bad_budgets():
    from autograsp.config import ParamsError

    d = TrialsParams().to_dict()
    d["max_failures"] = 0
    with pytest.raises(ParamsError, match="trials: max_frames"):
        TrialsParams.from_dict(d)
    d = TrialsParams().to_dict()
    d["gripper"]["force_n"] = 0
    with pytest.raises(ParamsError, match="trials.gripper.force_n"):
        TrialsParams.from_dict(d)


def test_stage_script_is_thin():
    tree = ast.parse((REPO / "stages" / "trials.py").read_text())
    funcs = [n.name for n in tree.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))]
    assert funcs == ["main"]
    calls = [n.func.id for n in ast.walk(tree) if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)]
    assert calls.count("run_trials") == 1 and "clear_pile" not in calls and "frame_trials" not in calls


# --- on a simulated recording (pybullet) ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def tables(sim_raw):
    res = scan_recordings(sim_raw, root=sim_raw)
    return res.frames, res.manual


@pytest.fixture(scope="module")
def tiny_detector(tmp_path_factory):
    from autograsp.model.detector import DetectorConfig, build_detector
    from autograsp.model.predict import Detector
    from autograsp.model.train import save_checkpoint

    torch.manual_seed(0)
    cfg = DetectorConfig(**SMALL)
    path = tmp_path_factory.mktemp("det") / "d.pt"
    save_checkpoint(path, build_detector(cfg, pretrained=False, log=lambda *_: None), None, 0, cfg, {}, [])
    det = Detector.load(path)
    det.model.roi_heads.score_thresh = 0.0  # untrained: every candidate counts, so there is a top-1
    return det


@pytest.mark.slow
def test_rebuilt_pile_renders_like_the_recording(sim_raw):
    from autograsp.io.images import read_rgb
    from autograsp.sim.rebuild import PileDynamics, RebuiltPile, load_frame, pile_textures

    seq = sim_raw / "test" / "pile00"
    rows, cam, seg = load_frame(seq, 0)
    n = int(rows["log_id"].max())
    recorded = read_rgb(seq / "rgb" / "0000.png").astype(float)
    diffs = {}
    for seed in (SIM_SEED, SIM_SEED + 1):
        pile = RebuiltPile(rows, PileDynamics(), *pile_textures(seed, "test", "pile00", n))
        try:
            rgb, depth, ids = pile.render(cam)
        finally:
            pile.close()
        diffs[seed] = float(np.abs(rgb.astype(float) - recorded).mean())
    assert (ids > 0).sum() > 0.9 * (seg > 0).sum()
    # the recording's own textures: nearly the recorded frame; another seed's bark and soil: far off
    assert diffs[SIM_SEED] < 3.0 and diffs[SIM_SEED + 1] > 3 * diffs[SIM_SEED], diffs


@pytest.mark.slow
def test_clearing_stops_after_max_failures_in_a_row(sim_raw):
    from autograsp.sim.rebuild import PileDynamics

    seen = []

    def nothing(view: View):
        seen.append(view.rgb.shape)
        return None, float("nan")

    c = clear_pile(
        sim_raw / "test" / "pile00",
        "test",
        "pile00",
        "stub",
        nothing,
        TrialsParams(max_failures=2),
        SIM_SEED,
        PileDynamics(),
    )
    assert c["pick"].tolist() == [0, 1] and (c["failure"] == "no_grasp").all() and not c["success"].any()
    assert seen == [(240, 320, 3)] * 2 and (c["mode"] == "clearing").all()


@pytest.mark.slow
def test_trials_on_a_simulated_pile(sim_raw, tables, tiny_detector, tmp_path):
    frames, manual = tables
    tp = TrialsParams(max_frames=4, clearing_piles=1, figure_trials=2)
    table, summary, figure = run_trials(frames, manual, sim_raw, tp, SIM_SEED, tiny_detector)
    ft = table[table["mode"] == "frame"]
    assert sorted(ft["policy"].unique()) == ["detector", "naive", "oracle"]
    assert ft.groupby("policy").size().tolist() == [4, 4, 4]
    # every policy produced a grasp on every frame, and the rebuilt scenes are the recorded ones
    assert not (ft["failure"] == "no_grasp").any()
    assert (ft["rebuild_iou"] >= 0.9).all()
    oracle = ft[ft["policy"] == "oracle"]
    assert oracle["target_free"].all() and oracle["target_id"].gt(0).all()
    print(
        f"oracle {summary['oracle_success_rate']:.2f}, naive {summary['naive_success_rate']:.2f}, "
        f"untrained detector {summary['grasp_success_rate']:.2f} on {summary['n_frames']} frames"
    )
    assert summary["oracle_success_rate"] >= 0.75
    assert (oracle["intended"] == oracle["success"]).all()  # the oracle lifts the log it aimed at
    assert summary["naive_success_rate"] < summary["oracle_success_rate"]
    assert set(ft["failure"]) <= {"", *FAILURES}
    ct = table[table["mode"] == "clearing"]
    assert set(ct["policy"]) == {"detector", "naive"}
    assert summary["clearance_rate"] is not None and 0 <= summary["clearance_rate"] <= 1
    for _, c in ct.groupby("policy"):
        # a successful pick leaves one log fewer for the next
        n = c["n_logs"].to_numpy()
        assert np.array_equal(n[1:], n[:-1] - c["success"].to_numpy()[:-1])
        assert len(c) <= math.ceil(tp.max_picks_per_log * n[0])
    # the figure: PNG of the first detector trials
    trials_figure(tmp_path / "f.png", figure)
    assert len(figure) == 2 and (tmp_path / "f.png").read_bytes()[:4] == b"\x89PNG"
    # the same inputs and params: the same bytes, whether the trials' physics runs here or in 2 processes
    table2, summary2, _ = run_trials(frames, manual, sim_raw, tp, SIM_SEED, tiny_detector, workers=2)
    write_table(tmp_path / "a.parquet", table, TRIAL_OUTCOMES)
    write_table(tmp_path / "b.parquet", table2, TRIAL_OUTCOMES)
    assert (tmp_path / "a.parquet").read_bytes() == (tmp_path / "b.parquet").read_bytes()
    assert summary == summary2


def test_read_depth_m_names_the_file(tmp_path):
    from autograsp.io.images import BadInput

    (tmp_path / "camera.json").write_text("{not json")
    with pytest.raises(BadInput, match="camera.json"):
        read_depth_m(tmp_path / "d.png", tmp_path / "camera.json")


def test_blob_baseline_closes_across_each_box_on_a_tilted_table():
    """The detector-free baseline on a synthetic table seen at an angle: one grasp per box, centred on it,
    closing along its shorter side, opening its width plus the margin; a speck of noise gives none."""
    from autograsp.trials.policies import blob_grasps

    W, H, f = 320, 240, 300.0
    cam = Camera(W, H, f, f, (W - 1) / 2, (H - 1) / 2, 0.001)
    yy, xx = np.mgrid[:H, :W].astype(float)
    depth = 0.7 / (1 + 0.25 * (yy - (H - 1) / 2) / f)  # a plane: a table tilted by about 14 degrees
    boxes = [(80, 60, 60, 20, 0.04), (200, 150, 24, 50, 0.02)]  # centre x, y, extent x, extent y (px), height m
    for cx, cy, ex, ey, hgt in boxes:
        m = (np.abs(xx - cx) < ex / 2) & (np.abs(yy - cy) < ey / 2)
        depth[m] -= hgt
    depth[10:12, 300:302] -= 0.05  # a 2x2 px speck: below the blobs' area
    g = blob_grasps(depth, cam, jaw_m=0.02)
    assert len(g) == 2
    assert np.allclose(g[0, :2], [80, 60], atol=1.0) and np.allclose(g[1, :2], [200, 150], atol=1.0)
    assert abs(np.sin(np.radians(g[0, 2] - 90))) < 0.05  # 60 x 20 box: closes along y (theta +-90)
    assert abs(np.sin(np.radians(g[1, 2]))) < 0.05  # 24 x 50 box: closes along x
    assert g[0, 4] == pytest.approx(18 * 1.3, abs=1.5) and g[1, 4] == pytest.approx(22 * 1.3, abs=1.5)
    assert blob_grasps(np.full((H, W), 0.7), cam, 0.02).shape == (0, 5)  # a bare table: nothing
