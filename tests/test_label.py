import filecmp
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest

from autograsp.core import rect as R
from autograsp.config import Params
from autograsp.io.recording import scan_recordings
from autograsp.io.tables import write_table
from autograsp.label import depth_change_metric, depth_change_paper, fit_spine, grasp_rects, refine_mask
from autograsp.label.batch import compute_grasps, compute_masks
from autograsp.label.pair import grasp_pair, mask_pair
from autograsp.label.proposals import centre_positions

from conftest import capsule_mask

P = Params()


@pytest.mark.parametrize("scale", [1.0, 0.5])
@pytest.mark.parametrize("angle_deg", [0.0, 30.0, -60.0, 89.0])
def test_capsule_gives_axis_opening_and_angle(angle_deg, scale):
    c = np.array([320.0, 240.0])
    d = np.array([np.cos(np.radians(angle_deg)), np.sin(np.radians(angle_deg))])
    radius = 20
    mask = capsule_mask((480, 640), c - 100 * d, c + 100 * d, radius)
    sp = fit_spine(mask, scale=scale)
    assert R.angle_diff(sp.angle_deg, angle_deg) < 1.5
    assert 160 < sp.length < 240  # the Lee skeleton of a capsule spans most of its axis
    rects = grasp_rects(mask, sp, n=9, spread=0.2, end_margin=0.1, open_margin=0.0, jaw_px=10)
    assert len(rects) == 9
    assert np.all(R.angle_diff(rects[:, 2], angle_deg + 90) < 1.5)  # closing axis = the normal
    assert np.allclose(rects[:, 4], 2 * radius, atol=2.5)  # opening = the chord = the diameter
    assert np.all(rects[:, 3] == 10)
    # centres on the spine, denser at the centre of mass (the middle here)
    off = np.abs((rects[:, :2] - c) @ np.array([-d[1], d[0]]))
    assert off.max() < 1.5
    along = np.abs((rects[:, :2] - c) @ d)
    assert np.median(along) < 0.2 * 200


def test_rectangle_mask_opening_with_margin():
    mask = np.zeros((200, 300), np.uint8)
    mask[80:120, 50:250] = 1  # 200 x 40 px bar along x
    sp = fit_spine(mask)
    rects = grasp_rects(mask, sp, n=5, spread=0.2, end_margin=0.1, open_margin=0.15, jaw_px=8)
    assert np.allclose(rects[:, 2], -90)  # closing axis vertical (wrapped to [-90, 90))
    assert np.allclose(rects[:, 4], 40 * 1.15, atol=1.5)
    assert np.allclose(rects[:, 1], 99.5, atol=1.0)


def test_centres_are_gaussian_quantiles_and_clipped():
    t = centre_positions(11, t_com=10.0, length=100.0, spread=0.2, end_margin=0.1)
    assert t.min() == pytest.approx(10.0) and t.max() <= 90
    t = centre_positions(11, t_com=50.0, length=100.0, spread=0.2, end_margin=0.1)
    assert t[5] == pytest.approx(50.0) and np.all(np.diff(t) > 0)
    gaps = np.diff(t)
    assert gaps[5] < gaps[0]  # denser in the middle


def _plane(z=1.0, shape=(120, 160)):
    return np.full(shape, z, np.float32)


def test_metric_diff_on_handmade_pair():
    before = _plane(1.0)
    before[40:60, 30:100] = 0.95  # a 5 cm log on the ground
    before[0:5, 0:5] = 0.0  # missing readings
    after = _plane(1.0)
    after[100:110, 10:20] = 0.97  # something came closer
    after[70, 70] = 1.003  # noise below the threshold
    ch = depth_change_metric(before, after, min_m=0.004, a=0.004, b=0.0, c=0.0)
    assert ch.grew.sum() == 20 * 70 and ch.grew[40:60, 30:100].all()
    assert ch.shrank.sum() == 100 and ch.shrank[100:110, 10:20].all()
    assert not ch.grew[0:5, 0:5].any() and not ch.valid[0:5, 0:5].any()
    # the threshold grows with depth: 8 mm at 1 m, so a 6 mm change is not one
    ch2 = depth_change_metric(_plane(1.0), _plane(1.006), min_m=0.004, a=0.004, b=0.0, c=0.0)
    assert not ch2.grew.any()


def test_paper_diff_on_handmade_pair():
    before = _plane(1.0)
    before[0, 0] = 0.5  # normalisation range 0.5 .. 1.0 in both frames
    after = before.copy()
    before[40:60, 30:100] = 0.9
    ch = depth_change_paper(before, after, threshold=8)
    assert ch.grew.sum() == 20 * 70  # 0.1 m of a 0.5 m range = 51 levels
    assert not ch.shrank.any()


def test_refine_keeps_largest_and_counts_large_components():
    raw = np.zeros((200, 300), bool)
    raw[20:60, 20:200] = True  # 7200 px
    raw[120:160, 100:160] = True  # 2400 px, a second object
    raw[180:183, 10:13] = True  # speckle, opened away
    rng = np.random.default_rng(0)
    raw[20:60, 20:200] &= rng.random((40, 180)) > 0.02  # pinholes, closed
    rm = refine_mask(raw, open_px=5, close_px=7, sigma=1.0, large_component_px=1500)
    assert rm.n_components == 2 and rm.n_large_components == 2
    assert rm.mask[20:60, 20:200].mean() > 0.97 and rm.mask[120:160].sum() == 0
    assert rm.bbox[0] in (20, 21) and rm.bbox[2] in (198, 199)
    assert 0.7 < rm.largest_share < 0.8


def _refine_whole_frame(raw, open_px, close_px, sigma):
    k = lambda n: cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (n, n))  # noqa: E731
    m = cv2.morphologyEx(raw.astype(np.uint8), cv2.MORPH_OPEN, k(open_px))
    m = cv2.morphologyEx(m, cv2.MORPH_CLOSE, k(close_px))
    return (cv2.GaussianBlur(m.astype(np.float32), (0, 0), sigma) > 0.5).astype(np.uint8)


@pytest.mark.parametrize("where", ["middle", "edge"])
def test_refine_on_crop_equals_whole_frame(where):
    rng = np.random.default_rng(1)
    raw = rng.random((240, 320)) < 0.01  # speckle
    if where == "middle":
        raw[100:140, 60:260] |= rng.random((40, 200)) > 0.05
    else:
        raw[0:30, 200:320] |= rng.random((30, 120)) > 0.05
    rm = refine_mask(raw, 5, 7, 1.0, 100)
    assert np.array_equal(rm.refined, _refine_whole_frame(raw, 5, 7, 1.0))


def _pairs_row(**kw):
    base = dict(
        pair_id="train/s/0000",
        split="train",
        sequence="s",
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
    base.update(kw)
    return base


def _spine_row(pid="train/s/0000", **kw):
    base = dict(pair_id=pid, spine_length_px=150.0, spine_length_cm=23.0, elongation=3.5, n_rects=10, h_median_px=45.0)
    base.update(kw)
    return base


@pytest.mark.parametrize(
    "pair_kw,spine_kw,reason",
    [
        (dict(error="x.png: unreadable or corrupt PNG"), {}, "unreadable"),
        (dict(area_cm2=5.0), {}, "mask_too_small"),
        (dict(area_cm2=4000.0), {}, "mask_too_large"),
        (dict(n_large_components=2), {}, "multiple_objects"),
        (dict(largest_share=0.5), {}, "multiple_objects"),
        (dict(motion_px=2.5), {}, "camera_moved"),
        (dict(outside_change_share=0.3), {}, "scene_disturbed"),
        (dict(shrunk_cm2=45.0), {}, "depth_shrank"),
        ({}, dict(spine_length_cm=2.0), "skeleton_short"),
        ({}, dict(elongation=1.1), "not_elongated"),
        ({}, dict(n_rects=0), "no_grasps"),
        ({}, dict(h_median_px=90.0), "opening_outlier"),
    ],
)
def test_each_qa_reason(pair_kw, spine_kw, reason):
    from autograsp.qa import qa_reasons

    # a sequence of three clean pairs and the crafted one (the shape prior of logs switched on)
    pairs = [_pairs_row(pair_id=f"train/s/{i:04d}") for i in range(1, 4)] + [_pairs_row(**pair_kw)]
    spines = [_spine_row(f"train/s/{i:04d}") for i in range(1, 4)] + [_spine_row(**spine_kw)]
    qa = qa_reasons(pd.DataFrame(pairs), pd.DataFrame(spines), P.qa.replace(objects="logs")).set_index("pair_id")
    assert qa.loc["train/s/0000", "reasons"].split(";")[0] == reason
    assert not qa.loc["train/s/0000", "keep"]
    assert qa.drop("train/s/0000")["keep"].all()


def test_compact_objects_are_kept_by_default_and_a_corrected_bump_is_kept():
    from autograsp.qa import qa_reasons

    pairs = [_pairs_row(pair_id=f"train/s/{i:04d}") for i in range(1, 4)]
    pairs += [_pairs_row(), _pairs_row(pair_id="train/s/0004", motion_px=3.0, motion_corrected=True)]
    spines = [_spine_row(f"train/s/{i:04d}") for i in range(1, 5)] + [_spine_row(elongation=1.05)]
    qa = qa_reasons(pd.DataFrame(pairs), pd.DataFrame(spines), P.qa).set_index("pair_id")
    assert P.qa.objects == "any" and qa["keep"].all(), qa
    qa = qa_reasons(pd.DataFrame(pairs), pd.DataFrame(spines), P.qa.replace(objects="logs")).set_index("pair_id")
    assert qa.loc["train/s/0000", "reasons"] == "not_elongated"


def test_compact_mask_grasps_go_across_the_shorter_extent():
    # a 60 x 40 px box rotated by 30 degrees: the closing axis is along its 40 px side (normal to the long side)
    mask = np.zeros((200, 200), np.uint8)
    box = cv2.boxPoints(((100, 100), (60, 40), 30.0)).astype(np.int32)
    cv2.fillPoly(mask, [box], 1)
    rects, st = grasp_pair(mask, None, None, None, P.grasps)
    assert st["compact"] and len(rects)
    long_axis = 30.0
    assert np.all(R.angle_diff(rects[:, 2], long_axis + 90) < 8), rects[:, 2]
    assert np.median(rects[:, 4]) == pytest.approx(40 * (1 + P.grasps.open_margin), rel=0.15)


def test_manual_rejects_csv(tmp_path):
    from autograsp.io.rejects import read_rejects
    from autograsp.qa import qa_reasons

    f = tmp_path / "rejects.csv"
    f.write_text("pair_id,reason\ntrain/s/0001,blurred\n")
    pairs = pd.DataFrame([_pairs_row(pair_id=f"train/s/{i:04d}") for i in range(3)])
    spines = pd.DataFrame([_spine_row(f"train/s/{i:04d}") for i in range(3)])
    qa = qa_reasons(pairs, spines, P.qa, read_rejects(f)).set_index("pair_id")
    assert qa.loc["train/s/0001", "reasons"] == "manual: blurred"
    assert qa["keep"].sum() == 2


def test_masks_match_truth_and_are_deterministic(sim_raw, tmp_path):
    frames = scan_recordings(sim_raw).frames
    p1 = compute_masks(frames, sim_raw, P.diff, P.refine, tmp_path / "m1", workers=1)
    p2 = compute_masks(frames, sim_raw, P.diff, P.refine, tmp_path / "m2", workers=2)
    assert p1.drop(columns=["mask_path", "change_path"]).equals(p2.drop(columns=["mask_path", "change_path"]))
    for a, b in zip(p1["mask_path"], p2["mask_path"]):
        assert filecmp.cmp(a, b, shallow=False)
    write_table(tmp_path / "a.parquet", p1.drop(columns=["mask_path", "change_path"]))
    write_table(tmp_path / "b.parquet", p2.drop(columns=["mask_path", "change_path"]))
    assert filecmp.cmp(tmp_path / "a.parquet", tmp_path / "b.parquet", shallow=False)
    assert p1["truth_iou"].median() > 0.85
    rects, spines = compute_grasps(p1, frames, sim_raw, P.grasps, workers=1)
    assert len(rects) >= 5 * len(p1)
    assert (rects["frame"] == rects["removal_index"] - 1).all()


def test_masks_in_runs_of_pairs_equal_one_job_per_sequence(sim_raw, tmp_path, monkeypatch):
    """The masks step cuts each sequence into runs of MASK_CHUNK_PAIRS pairs (so one new recording keeps every
    worker busy): every pair is in exactly one run, and the PAIRS table and the mask PNGs are byte for byte
    those of one job per sequence."""
    from autograsp.label import batch

    frames = scan_recordings(sim_raw).frames
    seq = frames[frames["sequence"] == frames["sequence"].iloc[0]]
    runs = batch.pair_runs(seq, 2)
    assert [len(r) for r in runs][:1] == [3] and sum(len(r) - 1 for r in runs) == len(seq) - 1
    assert all(a["frame"].iloc[-1] == b["frame"].iloc[0] for a, b in zip(runs, runs[1:]))
    assert len(batch.pair_runs(seq, 10_000)) == 1 and len(batch.pair_runs(seq.iloc[:1], 2)) == 1
    monkeypatch.setenv("AUTOGRASP_CACHE", "off")
    monkeypatch.setattr(batch, "MASK_CHUNK_PAIRS", 10_000)
    one = compute_masks(frames, sim_raw, P.diff, P.refine, tmp_path / "one", workers=1)
    monkeypatch.setattr(batch, "MASK_CHUNK_PAIRS", 2)
    runs2 = compute_masks(frames, sim_raw, P.diff, P.refine, tmp_path / "runs", workers=2)
    write_table(tmp_path / "a.parquet", one.drop(columns=["mask_path", "change_path"]))
    write_table(tmp_path / "b.parquet", runs2.drop(columns=["mask_path", "change_path"]))
    assert filecmp.cmp(tmp_path / "a.parquet", tmp_path / "b.parquet", shallow=False)
    for a, b in zip(one["mask_path"], runs2["mask_path"]):
        assert Path(a).name == Path(b).name and filecmp.cmp(a, b, shallow=False)


def _rows(df: pd.DataFrame) -> pd.DataFrame:
    """A table with its file paths cut to their names (the CLI's are absolute, the stages' relative)."""
    out = df.reset_index(drop=True).copy()
    for c in [c for c in out.columns if c.endswith("_path")]:
        out[c] = [Path(v).name if v else v for v in out[c]]
    return out


@pytest.mark.slow
def test_the_cli_label_gives_the_pipelines_rows(sim_raw, tmp_path):
    """`autograsp label` on one simulated recording writes the rows the masks, grasps and qa stages make for
    it: the chain's steps called as the stages call them (propagated labels included: the CLI once skipped
    propagation, and its grasps.parquet had only the pairs' own frames)."""
    from typer.testing import CliRunner

    from autograsp.cli import app
    from autograsp.config import load_params
    from autograsp.io.tables import read_table
    from autograsp.label.chain import label_qa
    from autograsp.label.steps import label_grasps, label_masks
    from conftest import REPO

    p = load_params(REPO / "params.yaml")
    assert p.grasps.propagate
    frames = scan_recordings(sim_raw).frames
    # the stages: masks, grasps, qa on the whole raw_dir (both sequences), each step on the tables before it
    pairs = label_masks(frames, sim_raw, p.diff, p.refine, tmp_path / "masks", workers=2)
    grasps, spines = label_grasps(pairs, frames, sim_raw, p.diff, p.grasps, workers=2)
    qa = label_qa(pairs, spines, p.qa, {}, p.grasps.ablate)
    assert (grasps["removal_rank"] > 0).any()
    seq = sim_raw / "train" / "pile00"
    res = CliRunner().invoke(
        app, ["label", str(seq), "--out", str(tmp_path / "cli"), "--params", str(REPO / "params.yaml")]
    )
    assert res.exit_code == 0, res.output
    assert "kept" in res.output
    ours = {"pairs": pairs, "grasps": grasps, "spines": spines, "qa": qa}
    for name, table in ours.items():
        cli = read_table(tmp_path / "cli" / f"{name}.parquet")
        sel = table["pair_id"].str.startswith("train/pile00/")
        assert sel.sum() == len(cli) > 0, name
        pd.testing.assert_frame_equal(_rows(cli), _rows(table[sel]), check_exact=True, obj=name)
    sel = pairs["pair_id"].str.startswith("train/pile00/")
    for m_cli, m_stage in zip(read_table(tmp_path / "cli/pairs.parquet")["mask_path"], pairs.loc[sel, "mask_path"]):
        assert filecmp.cmp(Path.cwd() / m_cli, sim_raw / m_stage, shallow=False)
    # a second run into the same folder is refused without --force
    again = CliRunner().invoke(
        app, ["label", str(seq), "--out", str(tmp_path / "cli"), "--params", str(REPO / "params.yaml")]
    )
    assert again.exit_code == 2 and "not empty" in again.output


def test_auto_labels_are_valid_by_the_truth(sim_raw, tmp_path):
    from autograsp.judge.label_quality import label_validity

    frames = scan_recordings(sim_raw).frames
    pairs = compute_masks(frames, sim_raw, P.diff, P.refine, tmp_path / "m", workers=1)
    rects, _ = compute_grasps(pairs, frames, sim_raw, P.grasps, workers=1)
    v = label_validity(rects, frames, sim_raw, P.validity)
    assert v["valid"].mean() > 0.85


def test_real_bin_pairs_masks_cover_objects_and_qa_rejects(realdata):
    from autograsp.qa import qa_reasons

    scale = 1e-4
    # hand-drawn boxes (x0, y0, x1, y1) around the solid objects in camera 0: whisk, flashlight, scissors
    boxes0 = [(300, 90, 410, 290), (265, 300, 355, 330), (280, 360, 375, 435)]
    rows, spines = [], []
    for cam in "01":
        before = cv2.imread(str(realdata / f"input-{cam}.depth.png"), cv2.IMREAD_UNCHANGED) * np.float32(scale)
        after = cv2.imread(str(realdata / f"background-{cam}.depth.png"), cv2.IMREAD_UNCHANGED) * np.float32(scale)
        from autograsp.io.images import read_rgb
        from autograsp.label.pair import register_pair
        from autograsp.label.diff import pair_change

        change = pair_change(before, after, P.diff)
        motion = register_pair(
            read_rgb(realdata / f"input-{cam}.color.png"),
            read_rgb(realdata / f"background-{cam}.color.png"),
            before,
            after,
            change[2],
        )
        rm, st = mask_pair(before, after, P.diff, P.refine, 619.87, change=change)
        st.update(motion)
        if cam == "0":
            for x0, y0, x1, y1 in boxes0:
                assert rm.refined[y0:y1, x0:x1].sum() > 800, (x0, y0)
        rects, sp = grasp_pair(rm.mask, rm.bbox, before, 619.87, P.grasps)
        pid = f"real/cam{cam}/0000"
        rows.append(dict(pair_id=pid, split="real", sequence=f"cam{cam}", error="", **st))
        spines.append(dict(pair_id=pid, **sp))
    qa = qa_reasons(pd.DataFrame(rows), pd.DataFrame(spines), P.qa)
    assert (~qa["keep"]).all()
    assert qa["reasons"].str.contains("multiple_objects").all(), qa


def test_labels_metrics_without_truth_are_null_with_reasons():
    """reports/labels.json on a recording without truth: nulls and reasons, strict JSON (was NaN)."""
    import json

    from autograsp.judge.label_quality import null_with_reasons, summary_line

    m = null_with_reasons(
        {
            "pairs": 2,
            "kept": 1,
            "mask_iou_median": float("nan"),
            "label_valid_rate": float("nan"),
            "qa_fault_recall": float("nan"),
            "qa_false_reject_rate": 0.0,
        },
        has_truth=False,
    )
    assert m["mask_iou_median"] is None and m["mask_iou_median_reason"] == "no simulation truth (truth/ absent)"
    assert m["qa_false_reject_rate"] == 0.0 and "qa_false_reject_rate_reason" not in m
    json.dumps(m, allow_nan=False)
    assert "label valid rate n/a" in summary_line(m)
    with_truth = null_with_reasons({"qa_fault_recall": float("nan")}, has_truth=True)
    assert with_truth["qa_fault_recall_reason"] == "no pair with an injected fault"


def _log_off_the_bottom(width_px: float = 14.0):
    """A straight log 14 px across from (20, 12) running off the bottom of a 90 x 140 image at about 35
    degrees: the chords near its lower end reach the border, those near its upper end do not."""
    mask = np.zeros((90, 140), np.uint8)
    p0, p1 = np.array([20.0, 12.0]), np.array([150.0, 103.0])
    d = (p1 - p0) / np.linalg.norm(p1 - p0)
    n = np.array([-d[1], d[0]]) * width_px / 2
    cv2.fillPoly(mask, [np.round(np.array([p0 + n, p1 + n, p1 - n, p0 - n])).astype(np.int32)], 1)
    return mask


def test_border_fill_gives_chords_off_the_frame_the_width_of_the_whole_ones():
    """grasps.border: a chord that runs off the image measures the visible part only. keep (the seed's) gives
    those centres a too small opening; fill gives them the median of the spine's whole chords (the log's
    14 px drawn, 14.5-16 px as rasterised and sampled); drop leaves them out. Centres with whole chords are the same in all three."""
    mask = _log_off_the_bottom()
    sp = fit_spine(mask)
    kw = dict(n=20, spread=0.3, end_margin=0.05, open_margin=0.0, jaw_px=8)
    keep = grasp_rects(mask, sp, border="keep", **kw)
    fill, n_fill = grasp_rects(mask, sp, border="fill", return_dropped=True, **kw)
    drop, n_drop = grasp_rects(mask, sp, border="drop", return_dropped=True, **kw)
    true_h = 14.0  # chords are along the normal: the width itself
    assert keep[:, 4].min() < 0.7 * true_h  # clipped by the bottom edge
    assert len(fill) == len(keep) and n_fill == 0
    assert np.all(np.abs(fill[:, 4] - true_h) <= 2.0), fill[:, 4]
    assert 0 < n_drop < len(keep) and len(drop) == len(keep) - n_drop
    whole = np.isin(keep[:, 0], drop[:, 0])
    np.testing.assert_array_equal(keep[whole], drop)  # the whole chords are untouched
    np.testing.assert_array_equal(fill[whole], drop)
    with pytest.raises(ValueError, match="border"):
        grasp_rects(mask, sp, border="clip", **kw)


def test_border_fill_drops_a_log_lying_along_the_border():
    """A log lying along the bottom edge, half outside: every chord reaches the border, no whole chord says
    how wide it is, so fill drops every centre (the pair keeps no label: QA does not count it no_grasps)."""
    mask = np.zeros((60, 120), np.uint8)
    mask[52:60, 10:110] = 1
    sp = fit_spine(mask)
    kw = dict(n=10, spread=0.2, end_margin=0.1, open_margin=0.3, jaw_px=8)
    assert len(grasp_rects(mask, sp, border="keep", **kw)) == 10
    rects, dropped = grasp_rects(mask, sp, border="fill", return_dropped=True, **kw)
    assert len(rects) == 0 and dropped == 10
    rects, st = grasp_pair(mask, None, None, None, Params().grasps)
    assert len(rects) == 0 and st["border_dropped"] == 10 and st["n_rects"] == 0


def test_fault_recall_counts_a_repaired_bump_as_handled_and_a_kept_bad_one_as_missed():
    """``qa_fault_recall``: a bump warped away (``motion_corrected``) whose mask is right was handled (its
    labels are good), as a rejected fault is; a kept fault with a bad mask, or kept uncorrected, is a miss."""
    from autograsp.qa import fault_scores

    pairs = pd.DataFrame(
        dict(
            pair_id=["a", "b", "c", "d", "e", "f"],
            truth_fault=["camera_bumped", "camera_bumped", "camera_bumped", "two_removed", "none", "none"],
            truth_iou=[0.95, 0.40, 0.95, 0.90, 0.97, 0.96],
            motion_corrected=[True, True, False, False, False, False],
        )
    )
    qa = pd.DataFrame(dict(pair_id=list("abcdef"), keep=[True, True, True, False, True, False], reasons=""))
    s = fault_scores(pairs, qa, bad_iou=0.8)
    assert s["qa_faults"] == 4 and s["qa_fault_recall"] == 0.5  # a (repaired) and d (rejected) of a, b, c, d
    assert s["qa_per_fault"]["camera_bumped"] == dict(n=3, rejected=0, repaired=1)
    assert s["qa_false_reject_rate"] == 0.5
    # a PAIRS table without the column (older tables): nothing counts as repaired
    s = fault_scores(pairs.drop(columns="motion_corrected"), qa, bad_iou=0.8)
    assert s["qa_fault_recall"] == 0.25 and s["qa_per_fault"]["camera_bumped"]["repaired"] == 0
    # two taken at once, kept with both large components: handled where the mask matches the truth of both; a
    # mask of the larger one alone (IoU with both low) is a miss
    two = pd.DataFrame(
        dict(
            pair_id=["g", "h"],
            truth_fault="two_removed",
            truth_iou=[0.98, 0.6],
            motion_corrected=False,
            n_large_components=[2, 2],
        )
    )
    s = fault_scores(two, pd.DataFrame(dict(pair_id=["g", "h"], keep=True, reasons="")), bad_iou=0.8)
    assert s["qa_fault_recall"] == 0.5 and s["qa_per_fault"]["two_removed"] == dict(n=2, rejected=0, repaired=1)


def test_two_objects_taken_at_once_leave_the_larger_in_the_mask():
    """Two logs taken in one step leave two large components: the mask is the larger one (QA then rejects the
    pair as ``multiple_objects``), its rectangles all on it, closing across it. A third, settled component (a
    neighbour 1.5 cm lower) stays out of the mask."""
    before = _plane(1.0, (240, 320))
    before[40:70, 30:230] = 0.96  # log 1: 4 cm thick, along x
    before[110:300, 250:280] = 0.955  # log 2: along y, a little smaller in the image
    before[180:205, 40:200] = 0.95  # a neighbour that settles 1.5 cm
    after = _plane(1.0, (240, 320))
    after[180:205, 40:200] = 0.965
    rm, st = mask_pair(before, after, P.diff, P.refine, 300.0)
    log1, log2 = np.zeros(before.shape, bool), np.zeros(before.shape, bool)
    log1[40:70, 30:230] = True
    log2[110:300, 250:280] = True
    m = rm.mask > 0
    assert st["n_large_components"] == 2 and st["n_settled"] == 1
    assert not m[180:205, 40:200].any()
    assert (m & log1).sum() > 0.9 * log1.sum() and not (m & log2).any() and st["largest_share"] < 0.75
    rects, spine = grasp_pair(rm.mask, rm.bbox, before, 300.0, P.grasps)
    on1 = log1[rects[:, 1].round().astype(int), rects[:, 0].round().astype(int)]
    on2 = log2[rects[:, 1].round().astype(int), rects[:, 0].round().astype(int)]
    assert on1.all() and on1.sum() == P.grasps.per_object and not on2.any()
    theta = np.abs(((rects[:, 2] + 90) % 180) - 90)  # 0 = closing along x
    assert (theta[on1] > 80).all()  # across the log
    assert spine["n_rects"] == len(rects) and spine["spine_length_px"] > 150  # the larger log's spine
