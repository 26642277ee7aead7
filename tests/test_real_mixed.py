"""Real recordings of mixed household things (issue 45): short sequences of different objects, a hollow one
among them, a train split of which QA keeps nothing, a box top nearer than the sensor's minimum range. Each
test is one case a new user's first recordings met (tests/real_mixed_scenes.py draws them)."""

from __future__ import annotations

import json
import shutil

import pandas as pd
import pytest
import yaml

from conftest import REPO
from real_mixed_scenes import PFX, bowl, box, removals, sensed_pair, write_scene

#: a bowl (rim grasps, opening ~5 px), then a box (grasps across it, ~40 px): two clean pairs of different things
BOWL_THEN_BOX = [bowl(45, 60, 16, 5, 0.06), box(95, 45, 130, 75, 0.06)]
#: two boxes taken at once: the train split's only pair, rejected as multiple_objects
TWO_AT_ONCE = [box(20, 20, 50, 45, 0.06), box(100, 60, 130, 90, 0.05)]


def _label(tmp_path, scenes: dict, **qa):
    """The labelling chain (as ``autograsp label`` and the stages run it) on ``scenes`` ({'train/seq':
    (frames, seed)}) with the default params, ``qa`` overriding the qa block."""
    from autograsp.config import Params
    from autograsp.io.recording import scan_recordings
    from autograsp.label.chain import label_recording

    raw = tmp_path / "rec"
    for where, (frames, seed) in scenes.items():
        write_scene(raw / where, frames, seed)
    p = Params()
    p = p.replace(qa=p.qa.replace(**qa)) if qa else p
    return label_recording(scan_recordings(raw, root=tmp_path).frames, tmp_path, p, tmp_path / "masks")


def test_two_pairs_of_different_things_one_hollow_are_both_kept(tmp_path):
    """A bowl's rim grasps (5 px) and a box's grasps across it (39 px) in a sequence of two pairs: each was an
    'opening_outlier' of the other (|h / 21.75 - 1| = 0.79 > 0.6). The rule is a prior of log piles
    (qa.objects logs) and needs 3 other pairs of the pair's grasp kind; both pairs are kept either way."""
    lab = _label(tmp_path, {"train/kitchen01": (removals(BOWL_THEN_BOX), 1)})
    sp = lab.spines.set_index("pair_id")
    h_bowl, h_box = sp.loc["train/kitchen01/0000", "h_median_px"], sp.loc["train/kitchen01/0001", "h_median_px"]
    assert h_box / h_bowl > 4  # so far apart that the mean of the two is more than 0.6 from each
    assert lab.qa["keep"].all(), lab.qa
    assert sp.loc["train/kitchen01/0000", "rim"] and not sp.loc["train/kitchen01/0001", "rim"]
    from autograsp.config import QAParams
    from autograsp.qa import qa_reasons

    logs = qa_reasons(lab.pairs, lab.spines, QAParams(objects="logs"))
    assert "opening_outlier" not in ";".join(logs["reasons"])  # two pairs: too few to compare, whatever the prior


def _pair(pid, seq="s"):
    return dict(
        pair_id=pid,
        split="train",
        sequence=seq,
        error="",
        area_px=6000,
        area_cm2=140.0,
        n_large_components=1,
        largest_share=1.0,
        outside_change_share=0.003,
        shrunk_cm2=0.0,
        motion_px=0.02,
        motion_corrected=False,
    )


def _spine(pid, h, rim=False):
    return dict(
        pair_id=pid,
        spine_length_px=150.0,
        spine_length_cm=23.0,
        elongation=3.5,
        n_rects=10,
        h_median_px=h,
        rim=rim,
        border_dropped=0,
    )


def test_opening_outlier_compares_only_with_enough_pairs_of_its_grasp_kind():
    """qa.objects logs: a log twice as wide as 4 others of its sequence is an outlier; a bowl among them (rim
    grasps, 6 px) is not compared with grasps across logs; a sequence of 3 (2 others) compares nothing; with
    qa.objects any (the default) the rule does not apply."""
    from autograsp.config import QAParams
    from autograsp.qa import MIN_OTHER_PAIRS, qa_reasons

    assert MIN_OTHER_PAIRS == 3
    a = [(f"train/a/{i:04d}", 45.0 + i, False) for i in range(4)] + [
        ("train/a/0004", 95.0, False),
        ("train/a/0005", 6.0, True),
    ]
    b = [(f"train/b/{i:04d}", h, False) for i, h in enumerate((45.0, 46.0, 95.0))]
    rows = a + b
    pairs = pd.DataFrame([_pair(pid, pid.split("/")[1]) for pid, _, _ in rows])
    spines = pd.DataFrame([_spine(pid, h, rim) for pid, h, rim in rows])
    logs = qa_reasons(pairs, spines, QAParams(objects="logs")).set_index("pair_id")["reasons"]
    assert logs["train/a/0004"] == "opening_outlier"
    assert (logs.drop("train/a/0004") == "").all(), logs
    assert (qa_reasons(pairs, spines, QAParams())["reasons"] == "").all()


TILT = 10.0  # deg: a camera looking down at a table, a little oblique, as a hand-held or arm camera is
_Y = -0.34 * 0.1763  # m: where the optical axis meets a table 0.34 m away at that tilt (0.34 tan 10 deg)
#: a standing box 8 x 6 cm and 8 cm tall on a table 0.34 m from a D435: its top (0.26 m) nearer than the 0.28 m
#: minimum range reads nothing, and the change of its removal is the read part of its sides, in pieces
NEAR_BOX = (-0.04, 0.04, _Y - 0.09, _Y - 0.03, 0.08)
#: two boxes 4 cm tall (tops at 0.30 m: read), taken at once
TWO_LOW = [(-0.09, -0.03, _Y - 0.03, _Y + 0.02, 0.04), (0.03, 0.09, _Y, _Y + 0.05, 0.04)]


def _verdict(before, after, rgb, refine):
    from types import SimpleNamespace

    from autograsp.config import DiffParams, QAParams
    from autograsp.label.pair import mask_pair
    from autograsp.qa import RULES, pair_reasons

    _, st = mask_pair(before, after, DiffParams(), refine, PFX, rgb_before=rgb, rgb_after=rgb)
    multiple = pair_reasons(SimpleNamespace(**st), QAParams(), [r for r in RULES if r.name == "multiple_objects"])
    return st, bool(multiple)


@pytest.mark.parametrize("seed", [0, 1])
def test_a_box_top_inside_the_minimum_range_is_one_object_by_default(seed):
    """The d435 profile (sim/sensor.py) reads nothing of the box's top: its change is two pieces of side
    (18.6 cm^2, the largest 0.57 of it: the issue's real box had 22 cm^2 and 0.61), 'multiple_objects' for
    QA. The pieces meet only through pixels unread before the removal and read after it (the top), which two
    objects taken at once never do (the table between them reads in both frames): refine.join_unread, on by
    default, makes them one object; the two boxes stay two."""
    from autograsp.config import RefineParams

    before, after, rgb = sensed_pair("d435", 0.34, [NEAR_BOX], [], TILT, seed)
    assert ((before <= 0) & (after > 0)).sum() > 4000  # the top: no reading before, the table after
    st, multiple = _verdict(before, after, rgb, RefineParams(join_unread=False))
    assert multiple and st["largest_share"] < 0.75 and st["area_cm2"] < 25, st
    st, multiple = _verdict(before, after, rgb, RefineParams())
    assert not multiple and st["n_large_components"] == 1 and st["area_cm2"] > 50, st
    before, after, rgb = sensed_pair("d435", 0.34, TWO_LOW, [], TILT, seed)
    st, multiple = _verdict(before, after, rgb, RefineParams())
    assert multiple and st["n_large_components"] == 2, st


def _project(tmp_path, raw_dir: str):
    """A copy of the project as test_real_flow's README flow makes it, with its tiny params."""
    from test_real_flow import _tiny_params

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
    par = _tiny_params(raw_dir)
    if "inference" in par and "score_threshold" in par["evaluate"]:  # the model's inference block holds it
        par["inference"]["score_threshold"] = par["evaluate"].pop("score_threshold")
    (work / "params.yaml").write_text(yaml.safe_dump(par, sort_keys=False))
    return work


@pytest.mark.slow  # dvc repro of every stage but simulate (about a minute)
def test_dvc_repro_completes_when_qa_keeps_no_train_pair(tmp_path):
    """The train split's only pair took two boxes at once: QA keeps no train pair. `dvc repro evaluate
    trials` still completes (it failed at qa: 'output reports/figures/labels does not exist'), the qa stage
    says what it kept and why, the label figures are an empty folder, train writes an untrained detector and
    every report is strict JSON with a reason beside each null."""
    from test_dvc_repro import _dvc
    from test_real_flow import TEST_LOGS, _dvc_repro, _null_keys_have_reasons, write_real_like

    work = _project(tmp_path, "rec")
    write_scene(work / "rec" / "train" / "kitchen02", removals(TWO_AT_ONCE, [2]), 2)
    write_real_like(work / "rec" / "test" / "bench02", TEST_LOGS, 2)
    assert _dvc(work, "init", "--no-scm").returncode == 0
    run = _dvc_repro(work, "evaluate", "trials")
    out = run.stdout + run.stderr
    assert run.returncode == 0, out[-4000:]
    assert "QA kept 0 of 1 train pairs: reasons multiple_objects 1" in out, out[-4000:]
    assert "nothing to train" in out

    def strict(name):
        return json.loads(
            (work / name).read_text(), parse_constant=lambda c: pytest.fail(f"{name}: {c} is not strict JSON")
        )

    assert (work / "reports/figures/labels").is_dir() and not any((work / "reports/figures/labels").iterdir())
    lab = strict("reports/labels.json")
    assert lab["train_pairs"] == 1 and lab["train_kept"] == 0 and lab["train_reasons"] == {"multiple_objects": 1}
    _null_keys_have_reasons(lab)
    assert "QA kept 0 of 1 train pairs" in (work / "reports/qa/index.html").read_text()
    summary = strict("reports/train/summary.json")
    assert summary["trained"] is False and summary["images"] == 0 and summary["steps"] == 0
    _null_keys_have_reasons(summary)
    _null_keys_have_reasons(strict("reports/train/metrics.json"))
    m = strict("reports/metrics.json")
    assert m["n_test_images"] == len(TEST_LOGS) + 1
    _null_keys_have_reasons(m)
    _null_keys_have_reasons(strict("reports/trials.json"))
    st = _dvc(work, "status", "evaluate", "trials", "--json")
    assert json.loads(st.stdout or "{}") == {}, st.stdout
