"""A recording without simulation truth or manual labels, as a user brings one (README "Bring your own
recordings"), through every stage: augment gives its test frames images, evaluate measures what real data
allows (candidates, scores, agreement with the test frames' QA-kept auto labels) and writes null with a
reason for the rest, never NaN; the README's flow itself (`dvc freeze simulate`, `dvc repro`) runs to the
last stage in a temporary copy of the project."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest
import yaml

from autograsp.io.camera import Camera, write_camera
from autograsp.io.images import write_depth, write_rgb
from conftest import REPO

W, H, FX = 160, 120, 150.0
TABLE_M = 0.80
#: logs of a train and a test pile: (x0, y0, x1, y1, radius) in px, disjoint; removed first to last
TRAIN_LOGS = [(20, 25, 85, 35, 7), (100, 20, 145, 60, 6), (25, 80, 90, 95, 7), (105, 85, 140, 105, 6)]
TEST_LOGS = [(30, 20, 100, 30, 7), (115, 30, 135, 95, 6), (20, 70, 85, 100, 7)]


def _axis_distance(p0, p1) -> np.ndarray:
    """Distance (px) of every pixel of the frame to the segment p0-p1."""
    yy, xx = np.mgrid[0:H, 0:W].astype(float)
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    d = p1 - p0
    t = np.clip(((xx - p0[0]) * d[0] + (yy - p0[1]) * d[1]) / float(d @ d), 0, 1)
    return np.hypot(xx - p0[0] - t * d[0], yy - p0[1] - t * d[1])


def write_real_like(seq: Path, logs, seed: int) -> None:
    """A real-like removal recording: a table at 0.8 m seen from above with logs (capsules of a cylinder's
    height profile) taken one at a time (frame k shows ``logs[k:]``). Depth: 1 mm Gaussian noise,
    quantised to 1 mm, 0.2 % missing readings; RGB: bark on a grey table with noise. camera.json only: no
    truth/, no labels_manual/."""
    rng = np.random.default_rng(seed)
    for k in range(len(logs) + 1):
        z = np.full((H, W), TABLE_M)
        rgb = np.empty((H, W, 3))
        rgb[:] = (120, 116, 110)
        for x0, y0, x1, y1, r in logs[k:]:
            d = _axis_distance((x0, y0), (x1, y1))
            on = d < r
            r_m, d_m = r * TABLE_M / FX, d * TABLE_M / FX
            z = np.where(on, TABLE_M - r_m - np.sqrt(np.clip(r_m**2 - d_m**2, 0, None)), z)
            shade = np.sqrt(np.clip(1 - (d / r) ** 2, 0, 1))[..., None]
            rgb = np.where(on[..., None], np.array([150.0, 98, 58]) * (0.6 + 0.4 * shade), rgb)
        z = z + rng.normal(0, 0.001, z.shape)
        z[rng.random(z.shape) < 0.002] = 0
        rgb = np.clip(rgb + rng.normal(0, 3, rgb.shape), 0, 255).astype(np.uint8)
        write_depth(seq / "depth" / f"{k:04d}.png", z, 0.001)
        write_rgb(seq / "rgb" / f"{k:04d}.png", rgb)
    write_camera(seq / "camera.json", Camera(W, H, FX, FX, (W - 1) / 2, (H - 1) / 2, 0.001))


def _raw(tmp_path: Path) -> Path:
    raw = tmp_path / "rec"
    write_real_like(raw / "train" / "bench01", TRAIN_LOGS, 1)
    write_real_like(raw / "test" / "bench02", TEST_LOGS, 2)
    return raw


def _rows(split, seq, frames_and_rects, pair_of=lambda f: f, rank=0) -> list[dict]:
    return [
        dict(
            pair_id=f"{split}/{seq}/{pair_of(f):04d}",
            split=split,
            sequence=seq,
            frame=f,
            removal_index=pair_of(f) + 1,
            rgb_path="",
            x=r[0],
            y=r[1],
            theta=r[2],
            w=r[3],
            h=r[4],
            source="auto",
            removal_rank=rank,
        )
        for f, r in frames_and_rects
    ]


def test_unlabelled_test_sequence_gets_every_frame_augmented(tmp_path):
    from autograsp.augment import augment_jobs
    from autograsp.io import schemas
    from autograsp.io.recording import scan_recordings

    raw = _raw(tmp_path)
    write_real_like(raw / "test" / "bench03", TEST_LOGS[:2], 3)
    frames = scan_recordings(raw, root=tmp_path).frames
    assert (frames["objects_path"] == "").all()  # no truth anywhere
    # bench03 has one manual rectangle on frame 1: a labelled sequence keeps only its labelled frames
    manual = pd.DataFrame([dict(split="test", sequence="bench03", frame=1, x=120.0, y=60.0, theta=0.0, w=8.0, h=20.0)])
    grasps = pd.DataFrame(_rows("test", "bench02", [(0, (60, 25, 90, 8, 20))]))
    qa = pd.DataFrame(dict(pair_id=["test/bench02/0000"], keep=[True], reasons=[""]))
    jobs = augment_jobs(frames, schemas.empty(schemas.PAIRS), qa, grasps, manual, tmp_path, 1)
    test = {j["frame_key"]: j for j in jobs if j["split"] == "test"}
    assert sorted(test) == [
        "test/bench02/0000",
        "test/bench02/0001",
        "test/bench02/0002",
        "test/bench02/0003",
        "test/bench03/0001",
    ]
    assert len(test["test/bench02/0000"]["auto"]) == 1 and len(test["test/bench02/0001"]["auto"]) == 0
    assert test["test/bench02/0000"]["manual"].shape == (0, 5) and len(test["test/bench03/0001"]["manual"]) == 1
    assert all(not j["random"] and j["factor"] == 1 for j in test.values())


def test_kept_auto_rects_are_the_qa_kept_rows_of_the_test_split():
    from autograsp.evaluate import kept_auto_rects

    g = pd.DataFrame(
        _rows("test", "s", [(0, (10, 10, 0, 8, 20)), (1, (20, 20, 0, 8, 20))])
        + _rows("test", "s", [(0, (30, 30, 0, 8, 20))], pair_of=lambda f: 1, rank=1)
        + _rows("train", "s", [(0, (40, 40, 0, 8, 20))])
    )
    qa = pd.DataFrame(
        dict(
            pair_id=["test/s/0000", "test/s/0001", "train/s/0000"],
            keep=[True, False, True],
            reasons=["", "depth_shrank", ""],
        )
    )
    a = kept_auto_rects(g, qa)
    assert list(a) == ["test/s/0000"]  # frame 1's only row comes from the rejected pair 1
    assert a["test/s/0000"].tolist() == [[10, 10, 0, 8, 20]]  # the row propagated from pair 1 is dropped too
    qa.loc[1, "keep"] = True
    a = kept_auto_rects(g, qa)
    assert a["test/s/0000"][:, 0].tolist() == [10, 30] and list(a) == ["test/s/0000", "test/s/0001"]
    assert kept_auto_rects(g.iloc[:0], qa) == {}


class _Answers:
    """A detector stand-in that answers, image after image, given rectangles (output pixels)."""

    class cfg:
        input = "rgb"

    def __init__(self, answers):
        from autograsp.config.inference import InferenceParams

        self.answers = iter(answers)
        self.settings = InferenceParams(view="centre")  # the augmented image's centre crop, as a model file says

    def predict_resized(self, rgb, depth):
        r = np.asarray(next(self.answers), float).reshape(-1, 5)
        return r, np.linspace(0.9, 0.5, len(r)), np.zeros(len(r), int)


def _null_keys_have_reasons(m: dict) -> None:
    for k, v in m.items():
        if v is None:
            reason = m.get(f"{k}_reason") or m.get(f"{k[:-3]}_reason")
            assert isinstance(reason, str) and reason, f"{k} is null without a reason"


@pytest.mark.slow  # augmentation shards, then evaluate twice (its threshold curve: seconds a call)
def test_evaluate_without_truth_or_manual_labels(tmp_path):
    from autograsp.augment import augment_jobs, read_shards, write_shards
    from autograsp.core.views import Transform, warp_rects
    from autograsp.config import AugmentParams, EvaluateParams, ValidityParams
    from autograsp.evaluate import evaluate, kept_auto_rects
    from autograsp.io import schemas
    from autograsp.io.recording import scan_recordings

    raw = _raw(tmp_path)
    frames = scan_recordings(raw, root=tmp_path).frames
    manual = schemas.empty(schemas.MANUAL)
    # auto labels across the log taken next on frames 0 and 1 (kept), and on frame 2 (its pair rejected)
    rects = {0: (65.0, 25.0, 98.0, 8.0, 18.0), 1: (125.0, 62.0, 4.0, 8.0, 16.0), 2: (52.0, 85.0, 65.0, 8.0, 18.0)}
    grasps = pd.DataFrame(_rows("test", "bench02", list(rects.items())))
    qa = pd.DataFrame(
        dict(
            pair_id=[f"test/bench02/{f:04d}" for f in rects], keep=[True, True, False], reasons=["", "", "depth_shrank"]
        )
    )
    auto = kept_auto_rects(grasps, qa)
    jobs = augment_jobs(frames, schemas.empty(schemas.PAIRS), qa, grasps, manual, tmp_path, 1)
    write_shards([j for j in jobs if j["split"] == "test"], AugmentParams(size=96, crop_px=120), 0, tmp_path / "aug", 1)
    test = read_shards(tmp_path / "aug" / "test")
    assert len(test) == len(TEST_LOGS) + 1
    # frames 0 and 1: the kept label and a second, wrong candidate below it; frame 2: its (rejected) label
    answers = []
    for row in test.itertuples(index=False):
        tf = Transform(np.asarray(row.transform, float).reshape(2, 3), row.angle_deg, row.scale)
        f = int(row.frame_key[-4:])
        r = [rects[f], (rects[f][0], rects[f][1] + 30, 45.0, 8.0, 18.0)] if f in rects else []
        answers.append(warp_rects(np.asarray(r).reshape(-1, 5), tf))
    args = (test, frames, manual, tmp_path, EvaluateParams(bootstrap=200), ValidityParams(), "auto", 0.04, 1.3, 0)
    m, chosen, curve = evaluate(_Answers(answers), *args, auto=auto)
    json.dumps(m, allow_nan=False)  # strict JSON: no NaN anywhere
    assert m["n_test_images"] == 4 and m["n_truth_images"] == 0 and m["n_manual_images"] == 0
    assert m["n_auto_label_images"] == 2 and m["n_candidates"] == 6
    assert m["candidates_per_image"] == pytest.approx(6 / 4)
    assert m["score_p50"] == pytest.approx(0.7) and m["top1_score_p50"] == pytest.approx(0.9)
    assert m["auto_agreement_top1"] == 1.0 and m["auto_agreement_precision"] == pytest.approx(2 / 4)
    lo, hi = m["auto_agreement_precision_ci"]
    assert lo <= 0.5 <= hi
    for k in ("valid_rate", "rect_precision_free", "rect_top1_accuracy_free", "fail_angle"):
        assert m[k] is None and "no simulation truth" in m[f"{k}_reason"], k
    for k in ("rect_precision", "rect_top1_accuracy"):
        assert m[k] is None and "no manual labels" in m[f"{k}_reason"], k
    assert m["valid_rate_ci"] is None
    _null_keys_have_reasons(m)
    assert (chosen["fail"] == "no_truth").all() and chosen["match_auto"].sum() == 2
    assert curve["valid_rate"].isna().all()

    # no QA-kept label on any test frame: the agreement is null too, with its reason
    m2, _, _ = evaluate(_Answers(answers), *args)
    assert m2["auto_agreement_top1"] is None and "QA-kept" in m2["auto_agreement_top1_reason"]
    assert m2["candidates_per_image"] == m["candidates_per_image"]


@pytest.mark.slow  # about a second (CLI, the whole chain, or many frames): make test runs it, make test-fast does not
def test_evaluate_with_no_test_image_says_so(tmp_path):
    from autograsp.config import EvaluateParams, ValidityParams
    from autograsp.evaluate import RATES, evaluate, predictions_figure
    from autograsp.io import schemas

    empty = schemas.SHARD.empty_table().to_pandas()
    frames = schemas.empty(schemas.FRAMES)
    m, chosen, curve = evaluate(
        _Answers([]),
        empty,
        frames,
        schemas.empty(schemas.MANUAL),
        tmp_path,
        EvaluateParams(),
        ValidityParams(),
        "auto",
        0.04,
        1.3,
        0,
        auto={},
    )
    json.dumps(m, allow_nan=False)
    assert m["n_test_images"] == 0 and m["n_candidates"] == 0 and len(chosen) == 0 and len(curve)
    for k in RATES + ("candidates_per_image", "score_p50"):
        assert m[k] is None and m[f"{k}_reason"].startswith("no test images"), k
    predictions_figure(tmp_path / "p.png", chosen, empty, frames, tmp_path)
    assert cv2.imread(str(tmp_path / "p.png")) is not None


def test_predictions_figure_marks_candidates_without_truth(tmp_path):
    from autograsp.evaluate import predictions_figure
    from autograsp.io.recording import scan_recordings

    raw = _raw(tmp_path)
    frames = scan_recordings(raw, root=tmp_path).frames
    test = pd.DataFrame(dict(frame_key=["test/bench02/0000"]))
    chosen = pd.DataFrame(
        dict(
            frame_key=["test/bench02/0000"],
            x=[65.0],
            y=[25.0],
            theta=[90.0],
            w=[8.0],
            h=[30.0],
            valid=[np.nan],
            fail=["no_truth"],
        )
    )
    predictions_figure(tmp_path / "p.png", chosen, test, frames, tmp_path)
    img = cv2.cvtColor(cv2.imread(str(tmp_path / "p.png")), cv2.COLOR_BGR2RGB).astype(int)
    yellow = (img[..., 0] > 200) & (img[..., 1] > 180) & (img[..., 2] < 80)
    red = (img[..., 0] > 200) & (img[..., 1] < 80) & (img[..., 2] < 80)
    assert yellow.sum() > 20 and red.sum() < 5  # not judged: not drawn as invalid


# --- the README's flow through dvc repro -----------------------------------------------------------------


def _tiny_params(raw_dir: str) -> dict:
    from autograsp.config import Params, to_dict

    p = to_dict(Params())  # the defaults (= params.yaml, tests/test_config.py)
    p["ingest"]["raw_dir"] = raw_dir
    p["workers"] = 1
    p["augment"].update(factor=3, size=96, crop_px=120)
    p["model"].update(
        head_width=64,
        roi_batch=32,
        rpn_pre_nms_train=100,
        rpn_post_nms_train=50,
        rpn_pre_nms_test=100,
        rpn_post_nms_test=50,
        anchor_sizes=[8, 16, 24],
        backbone_weights="",
    )
    p["train"].update(iterations=4, batch_size=2, warmup_steps=0, checkpoint_every=1000, device="cpu", threads=2)
    p["evaluate"].update(bootstrap=50)
    p["inference"].update(score_threshold=0.0)  # an untrained detector scores about 1 / 20
    return p


def _dvc_repro(cwd: Path, *targets: str) -> subprocess.CompletedProcess:
    """``dvc repro`` as tests/test_dvc_repro.py's ``_dvc`` runs it, with room for a loaded machine."""
    env = {**os.environ, "DVC_NO_ANALYTICS": "1", "PATH": f"{Path(sys.executable).parent}:{os.environ['PATH']}"}
    return subprocess.run(
        [str(Path(sys.executable).parent / "dvc"), "repro", *targets],
        cwd=cwd,
        env=env,
        text=True,
        capture_output=True,
        timeout=1200,
    )


@pytest.mark.slow
def test_readme_flow_on_a_recording_without_truth(tmp_path):
    from test_dvc_repro import _dvc

    work = tmp_path / "proj"
    work.mkdir()
    for item in ("dvc.yaml", "stages", "src", "qa"):
        src = REPO / item
        if src.is_dir():
            shutil.copytree(src, work / item, ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
        elif src.exists():
            shutil.copy(src, work / item)
    (work / "qa").mkdir(exist_ok=True)
    (work / "qa/rejects.csv").touch()
    (work / "params.yaml").write_text(yaml.safe_dump(_tiny_params("rec"), sort_keys=False))
    write_real_like(work / "rec" / "train" / "bench01", TRAIN_LOGS, 1)
    write_real_like(work / "rec" / "test" / "bench02", TEST_LOGS, 2)
    assert _dvc(work, "init", "--no-scm").returncode == 0
    for key in ("core.analytics", "core.check_update"):
        _dvc(work, "config", key, "false")
    # `dvc freeze simulate` refuses the parametrized stage (DVC: "cannot dump a parametrized stage"); the
    # last stages as targets leave simulate out (nothing downstream reads sim.out_dir once raw_dir is moved)
    run = _dvc_repro(work, "evaluate", "trials")
    assert run.returncode == 0, (run.stdout + run.stderr)[-4000:]
    assert "Running stage 'simulate'" not in run.stdout and "Running stage 'trials'" in run.stdout

    def strict(name):
        return json.loads(
            (work / name).read_text(), parse_constant=lambda c: pytest.fail(f"{name}: {c} is not strict JSON")
        )

    m = strict("reports/metrics.json")
    assert m["n_test_images"] == len(TEST_LOGS) + 1 and m["n_truth_images"] == 0 and m["n_manual_images"] == 0
    assert m["valid_rate"] is None and "no simulation truth" in m["valid_rate_reason"]
    assert m["rect_top1_accuracy"] is None and "no manual labels" in m["rect_top1_accuracy_reason"]
    assert m["n_auto_label_images"] >= 1
    assert isinstance(m["auto_agreement_top1"], float) and 0 <= m["auto_agreement_top1"] <= 1
    assert isinstance(m["candidates_per_image"], float)
    _null_keys_have_reasons(m)
    t = strict("reports/trials.json")
    assert t["n_trials"] == 0 and t["grasp_success_rate"] is None
    assert (
        "no simulation truth" in t["grasp_success_rate_reason"] and "no simulation truth" in t["clearance_rate_reason"]
    )
    _null_keys_have_reasons(t)
    lab = strict("reports/labels.json")
    assert lab["label_valid_rate"] is None and "no simulation truth" in lab["label_valid_rate_reason"]
    assert lab["mask_iou_median"] is None and lab["qa_fault_recall"] is None
    _null_keys_have_reasons(lab)
    for name in ("reports/figures/predictions.png", "reports/figures/trials.png", "reports/figures/loss_curves.png"):
        assert cv2.imread(str(work / name)) is not None, name
    st = _dvc(work, "status", "evaluate", "trials", "--json")
    assert json.loads(st.stdout or "{}") == {}, st.stdout  # everything up to date
