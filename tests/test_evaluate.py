import numpy as np
import pandas as pd
import pytest

from autograsp.core import rect as R
from autograsp.judge.validity import apparent_diameter_px, grasp_validity


def _scene():
    """Two horizontal logs: id 1 free (rows 100-139, axis along x), id 2 covered (rows 300-339)."""
    seg = np.zeros((480, 640), np.uint16)
    seg[100:140, 100:500] = 1
    seg[300:340, 100:500] = 2
    fx = 600.0
    rows = []
    for lid, v, free in ((1, 119.5, True), (2, 319.5, False)):
        # radius 0.0333 m at z = 1 m -> 40 px apparent diameter
        rows.append(
            dict(
                frame=0,
                log_id=lid,
                u0_px=100.0,
                v0_px=v,
                u1_px=500.0,
                v1_px=v,
                z0_cam_m=1.0,
                z1_cam_m=1.0,
                radius0_m=40 / 2 / fx,
                radius1_m=40 / 2 / fx,
                axis_angle_deg=0.0,
                free=free,
            )
        )
    return seg, pd.DataFrame(rows), fx


def test_each_validity_rule():
    seg, obj, fx = _scene()
    assert apparent_diameter_px(obj.iloc[0], 300, 120, fx) == pytest.approx(40)
    cands = [
        [300, 120, 90, 10, 50],  # valid: closing axis vertical = the log's normal, opening 1.25 d
        [300, 220, 90, 10, 50],  # off any log
        [300, 320, 90, 10, 50],  # on the covered log
        [300, 120, 60, 10, 50],  # 30 degrees off the normal
        [300, 120, -90, 10, 30],  # 0.75 d: too small (and -90 is the same axis as 90)
        [300, 120, 85, 10, 80],  # 2 d: too big
        [300, 120, -75, 10, 44],  # 15 degrees off across the wrap: valid
    ]
    v = grasp_validity(cands, seg, obj, fx, max_angle_deg=20, min_open=0.9, max_open=1.8)
    assert list(v["fail"]) == ["", "off_log", "log_covered", "angle", "too_small", "too_big", ""]
    assert list(v["valid"]) == [True, False, False, False, False, False, True]
    assert v.loc[3, "angle_err_deg"] == pytest.approx(30)
    assert v.loc[5, "open_ratio"] == pytest.approx(2.0)


def test_rect_metric_known_iou_and_angles():
    ref = np.array([[100, 100, 0, 20, 40]])
    # shifted by 20 px along h: IoU = 20*20 / (2*800 - 400) = 1/3 > 0.25, same angle -> match
    assert R.rect_matches([[120, 100, 0, 20, 40]], ref)[0]
    # shifted by 28 px: IoU = 12*20 / (1600 - 240) = 0.176 -> no match
    assert R.rotated_iou([128, 100, 0, 20, 40], ref[0]) == pytest.approx(240 / 1360)
    assert not R.rect_matches([[128, 100, 0, 20, 40]], ref)[0]
    # same box, 29 vs 31 degrees apart
    assert R.rect_matches([[100, 100, 29, 20, 40]], ref)[0]
    assert not R.rect_matches([[100, 100, 31, 20, 40]], ref)[0]
    # wrap at +-90: 88 and -88 are 4 degrees apart
    ref2 = np.array([[100, 100, 88, 20, 40]])
    assert R.rect_matches([[100, 100, -88, 20, 40]], ref2)[0]


def test_summarise_counts_top1_per_image():
    from autograsp.evaluate import summarise

    scored = pd.DataFrame(
        dict(
            frame_key=["a", "a", "b"],
            rank=[0, 1, 0],
            valid=[True, False, True],
            match=[True, False, False],
            match_free=[True, False, True],
            fail=["", "angle", ""],
        )
    )
    m = summarise(scored, ["a", "b", "c"], {"a", "b", "c"}, label_source="auto")
    assert m["valid_rate"] == pytest.approx(2 / 3)
    assert m["rect_precision"] == pytest.approx(1 / 3)
    assert m["rect_top1_accuracy"] == pytest.approx(1 / 3)  # image c has no candidate: a miss
    assert m["rect_top1_accuracy_free"] == pytest.approx(2 / 3)  # b's top-1 is on another free log
    assert m["rect_precision_free"] == pytest.approx(2 / 3)
    assert m["images_without_candidates"] == 1 and m["fail_angle"] == pytest.approx(1 / 3)
    assert m["n_test_images"] == 3 and m["n_candidates"] == 3
    # an image without truth is judged by the manual labels only: out of the valid and _free denominators
    nt = pd.concat(
        [
            scored,
            pd.DataFrame(
                dict(frame_key=["d"], rank=[0], valid=[np.nan], match=[True], match_free=[np.nan], fail=["no_truth"])
            ),
        ],
        ignore_index=True,
    )
    m2 = summarise(nt, ["a", "b", "c", "d"], {"a", "b", "c"}, label_source="auto")
    assert m2["valid_rate"] == pytest.approx(2 / 3) and m2["rect_top1_accuracy_free"] == pytest.approx(2 / 3)
    assert m2["rect_top1_accuracy"] == pytest.approx(2 / 4) and m2["n_truth_images"] == 3


def _three_logs(tmp_path):
    """A 240 x 320 frame with truth files: logs 1 and 2 free (horizontal, 40 px thick at z = 1 m), log 3
    covered. Log 1 is the one taken next (its rectangles are the manual labels)."""
    from autograsp.io.images import write_png
    from autograsp.io.tables import write_table

    fx = 600.0
    seg = np.zeros((240, 320), np.uint16)
    rows = []
    for lid, v, free in ((1, 39.5, True), (2, 119.5, True), (3, 199.5, False)):
        seg[int(v - 19.5) : int(v + 20.5), 40:281] = lid
        rows.append(
            dict(
                frame=0,
                log_id=lid,
                u0_px=40.0,
                v0_px=v,
                u1_px=280.0,
                v1_px=v,
                z0_cam_m=1.0,
                z1_cam_m=1.0,
                radius0_m=20 / fx,
                radius1_m=20 / fx,
                axis_angle_deg=0.0,
                free=free,
                removal_frame=1 if lid == 1 else -1,
            )
        )
    write_png(tmp_path / "truth/seg/0000.png", seg)
    write_table(tmp_path / "truth/objects.parquet", pd.DataFrame(rows))
    frame = pd.Series(
        dict(
            split="test",
            sequence="s",
            frame=0,
            fx=fx,
            seg_path="truth/seg/0000.png",
            objects_path="truth/objects.parquet",
        )
    )
    return seg, pd.DataFrame(rows), fx, frame


def test_free_log_rects_known_geometry(tmp_path):
    from autograsp.evaluate import free_log_rects

    seg, obj, fx, _ = _three_logs(tmp_path)
    r = free_log_rects(obj, seg, fx, jaw_width_m=0.04, open_factor=1.3, per_log=5)
    assert r.shape == (10, 5)  # logs 1 and 2, not the covered log 3
    assert np.allclose(r[:5, 1], 39.5) and np.allclose(r[5:, 1], 119.5)
    # centres between the 15 % and 85 % quantiles of the visible axis samples (all visible: 5 % .. 95 %)
    assert r[0, 0] == pytest.approx(40 + 240 * (0.05 + 0.15 * 0.9)) and r[4, 0] == pytest.approx(
        40 + 240 * (0.05 + 0.85 * 0.9)
    )
    assert np.allclose(r[:, 2], -90)  # normal to a horizontal axis
    assert np.allclose(r[:, 3], 0.04 * fx) and np.allclose(r[:, 4], 40 * 1.3)
    # axis samples every 3.6 px from x = 52: two visible give no rectangle, three give five on that stretch
    hidden = seg.copy()
    hidden[100:140, 40:281] = 0
    hidden[100:140, 50:57] = 2
    assert len(free_log_rects(obj[obj.log_id == 2], hidden, fx, 0.04, 1.3, 5)) == 0
    hidden[100:140, 50:61] = 2
    r2 = free_log_rects(obj[obj.log_id == 2], hidden, fx, 0.04, 1.3, 5)
    assert len(r2) == 5 and r2[:, 0].min() >= 52 and r2[:, 0].max() <= 59.2


def test_free_log_rects_are_the_simulated_manual_labels(sim_raw):
    from autograsp.evaluate import free_log_rects
    from autograsp.io.recording import scan_recordings
    from autograsp.io.truth import TruthCache
    from autograsp.core.keys import keys_of

    from conftest import small_config

    cfg = small_config()
    scan = scan_recordings(sim_raw, root=sim_raw)
    man = dict(list(scan.manual.groupby(keys_of(scan.manual))))
    truth = TruthCache(sim_raw)
    n_frames, n_free = 0, []
    for _, f in scan.frames.iterrows():
        key = keys_of(f.to_frame().T)[0]
        if key not in man:
            continue
        obj = truth.objects(f)
        taken = obj[obj["removal_frame"] == f["frame"] + 1]
        r = free_log_rects(taken, truth.seg(f), f["fx"], cfg.jaw_width_m, cfg.manual_open_factor, cfg.manual_per_object)
        m = R.from_frame(man[key])
        assert r.shape == m.shape
        assert np.allclose(r[:, [0, 1, 3, 4]], m[:, [0, 1, 3, 4]], atol=0.01)  # Cornell files keep 3 decimals
        assert np.all(R.angle_diff(r[:, 2], m[:, 2]) < 0.01)
        n_frames += 1
        n_free.append(len(free_log_rects(obj, truth.seg(f), f["fx"], cfg.jaw_width_m, cfg.manual_open_factor, 5)) / 5)
    assert n_frames >= 6
    assert max(n_free) >= 2  # some frame has another free log than the one taken next


def test_a_grasp_on_another_free_log_is_not_a_miss(tmp_path):
    from autograsp.config import EvaluateParams, ValidityParams
    from autograsp.evaluate import free_log_rects, score_candidates, summarise

    seg, obj, fx, frame = _three_logs(tmp_path)
    ev, val = EvaluateParams(), ValidityParams()
    manual = free_log_rects(obj[obj.log_id == 1], seg, fx, 0.04, 1.3, 5)
    cands = pd.DataFrame(
        dict(
            frame_key="test/s/0000",
            x=[160.0, 160.0, 160.0],
            y=[119.5, 39.5, 199.5],
            theta=[90.0, 90.0, 90.0],
            w=[24.0] * 3,
            h=[52.0] * 3,
            score=[0.9, 0.8, 0.7],
        )
    )
    info = {"test/s/0000": dict(row=frame, fx=fx, manual=manual)}
    s = score_candidates(cands, info, tmp_path, ev, val, jaw_width_m=0.04, open_factor=1.3)
    assert list(s["valid"]) == [True, True, False] and s.loc[2, "fail"] == "log_covered"
    assert list(s["match"]) == [False, True, False]  # only log 1 has manual labels
    assert list(s["match_free"]) == [True, True, False]  # log 2 is free too; log 3 is not
    s["rank"] = range(3)
    m = summarise(s, ["test/s/0000"], {"test/s/0000"}, "auto")
    assert m["rect_top1_accuracy"] == 0.0 and m["rect_top1_accuracy_free"] == 1.0
    assert m["rect_precision"] == pytest.approx(1 / 3) and m["rect_precision_free"] == pytest.approx(2 / 3)


def _counts(valid_per_image):
    from autograsp.evaluate import COUNTS

    one = dict.fromkeys(COUNTS, 1)
    return pd.DataFrame([{**one, "n_valid": int(v)} for v in valid_per_image], columns=list(COUNTS))


def test_bootstrap_interval_matches_the_binomial_spread():
    from autograsp.evaluate import bootstrap_intervals

    c = _counts([1, 0] * 50)  # 100 images of one candidate each, half valid: se = 0.05
    ci = bootstrap_intervals(c, 2000, np.random.default_rng(1))
    lo, hi = ci["valid_rate_ci"]
    assert lo == pytest.approx(0.5 - 1.96 * 0.05, abs=0.02) and hi == pytest.approx(0.5 + 1.96 * 0.05, abs=0.02)
    assert ci["rect_precision_ci"] == [1.0, 1.0]  # every image matches: no spread
    # the same seed gives the same interval, another seed almost the same
    assert bootstrap_intervals(c, 2000, np.random.default_rng(1)) == ci
    assert bootstrap_intervals(c, 2000, np.random.default_rng(2))["valid_rate_ci"] == pytest.approx([lo, hi], abs=0.03)
    # four times the images: half the width
    lo4, hi4 = bootstrap_intervals(_counts([1, 0] * 200), 2000, np.random.default_rng(1))["valid_rate_ci"]
    assert (hi4 - lo4) == pytest.approx((hi - lo) / 2, rel=0.2)
    assert all(np.isnan(bootstrap_intervals(c.iloc[:0], 100, np.random.default_rng(0))["valid_rate_ci"]))


def test_bootstrap_resamples_images_not_candidates():
    from autograsp.evaluate import bootstrap_intervals, image_counts

    # image a: 9 valid of 9 candidates; image b: 0 valid of 1. Candidate-level resampling would give a
    # narrow interval around 0.9; per image, a resample is all-a (1.0), all-b (0.0) or mixed (0.9).
    scored = pd.DataFrame(
        dict(
            frame_key=["a"] * 9 + ["b"],
            rank=list(range(9)) + [0],
            valid=[True] * 9 + [False],
            match=False,
            match_free=False,
            fail=[""] * 9 + ["angle"],
        )
    )
    c = image_counts(scored, ["a", "b"], {"a", "b"})
    assert c.loc["a", "n"] == 9 and c.loc["b", "n_valid"] == 0 and c["truth_image"].tolist() == [1, 1]
    lo, hi = bootstrap_intervals(c, 1000, np.random.default_rng(0))["valid_rate_ci"]
    assert lo == 0.0 and hi == 1.0


@pytest.mark.slow  # renders four matplotlib figures (each one twice: byte-identical)
def test_plots_are_written_and_deterministic(tmp_path):
    import cv2

    from autograsp.io.images import BadInput
    from autograsp.report.plots import loss_curves_figure, read_dvclive_tsvs, valid_curve_figure

    d = tmp_path / "plots" / "metrics" / "train"
    d.mkdir(parents=True)
    rng = np.random.default_rng(0)
    for name in ("loss", "loss_classifier"):
        pd.DataFrame({"step": np.arange(200), name: np.exp(-np.arange(200) / 50) + rng.normal(0, 0.05, 200)}).to_csv(
            d / f"{name}.tsv", sep="\t", index=False
        )
    curves = read_dvclive_tsvs(tmp_path / "plots")
    assert list(curves) == ["train/loss", "train/loss_classifier"] and len(curves["train/loss"]) == 200
    curve = pd.DataFrame(
        dict(
            threshold=[0.1, 0.3, 0.5],
            valid_rate=[0.7, 0.8, 0.9],
            rect_precision=[0.2, 0.3, 0.3],
            n_candidates=[300, 200, 100],
        )
    )
    for out in ("a", "b"):
        loss_curves_figure(tmp_path / out / "loss.png", curves)
        valid_curve_figure(tmp_path / out / "valid.png", curve, 0.3)
    for f in ("loss.png", "valid.png"):
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes()
        img = cv2.imread(str(tmp_path / "a" / f))
        assert img is not None and img.shape[0] > 200 and img.std() > 10  # a drawn figure, not a blank page
    assert not list((tmp_path / "a").glob(".*tmp"))
    (d / "loss_objectness.tsv").write_text("step\tvalue\n0\t1\n")
    with pytest.raises(BadInput, match="loss_objectness.tsv"):
        read_dvclive_tsvs(tmp_path / "plots")


class _Oracle:
    """A detector stand-in that answers, image after image, given rectangles (output pixels); run on the centre
    square (its settings, as a model file's)."""

    class cfg:
        input = "rgb"

    from autograsp.config.inference import InferenceParams

    settings = InferenceParams(view="centre")
    del InferenceParams

    def __init__(self, answers):
        self.answers = iter(answers)

    def predict_resized(self, rgb, depth):
        r = next(self.answers)
        return r, np.linspace(0.9, 0.5, len(r)), np.zeros(len(r), int)


def test_evaluate_counts_a_grasp_on_another_free_log(sim_raw, tmp_path):
    from autograsp.augment import augment_jobs, read_shards, write_shards
    from autograsp.core.views import Transform, warp_rects
    from autograsp.config import AugmentParams, EvaluateParams, ValidityParams
    from autograsp.evaluate import evaluate, free_log_rects
    from autograsp.io import schemas
    from autograsp.io.recording import scan_recordings
    from autograsp.io.truth import TruthCache
    from autograsp.core.keys import parse_key

    scan = scan_recordings(sim_raw, root=sim_raw)
    frames, manual = scan.frames, scan.manual
    none = schemas.empty(schemas.GRASPS)
    jobs = augment_jobs(frames, schemas.empty(schemas.PAIRS), schemas.empty(schemas.QA), none, manual, sim_raw, 1)
    write_shards(
        [j for j in jobs if j["split"] == "test"], AugmentParams(size=227, crop_px=240), 0, tmp_path / "aug", 1
    )
    test = read_shards(tmp_path / "aug" / "test")
    truth = TruthCache(sim_raw)
    fr = frames.set_index(["split", "sequence", "frame"])
    answers, only_taken = [], 0
    for row in test.itertuples(index=False):
        split, seq, f = parse_key(row.frame_key)
        fi = fr.loc[(split, seq, f)].copy()
        fi["frame"] = f
        obj = truth.objects(fi)
        others = obj[obj["removal_frame"] != f + 1]
        r = free_log_rects(others, truth.seg(fi), fi["fx"], 0.04, 1.3, 5)
        if len(r) == 0:  # only the log taken next is free: answer its rectangles
            r = free_log_rects(obj, truth.seg(fi), fi["fx"], 0.04, 1.3, 5)
            only_taken += 1
        tf = Transform(np.asarray(row.transform, float).reshape(2, 3), row.angle_deg, row.scale)
        answers.append(warp_rects(r, tf))
    args = (test, frames, manual, sim_raw, EvaluateParams(), ValidityParams(), "auto", 0.04, 1.3, 0)
    m, chosen, curve = evaluate(_Oracle(answers), *args)
    n = len(test)
    assert m["n_test_images"] == n and m["n_truth_images"] == n and n >= 5
    assert m["rect_top1_accuracy_free"] == 1.0 and m["rect_precision_free"] == 1.0
    assert m["rect_top1_accuracy"] == pytest.approx(only_taken / n) and only_taken < n
    assert m["valid_rate"] > 0.9
    for k in ("valid_rate", "rect_precision", "rect_top1_accuracy", "rect_precision_free", "rect_top1_accuracy_free"):
        lo, hi = m[f"{k}_ci"]
        assert lo <= m[k] <= hi, k
    assert m["rect_top1_accuracy_ci"][1] - m["rect_top1_accuracy_ci"][0] > 0  # images differ: a spread
    schemas.check_frame(chosen, schemas.CANDIDATES, "candidates")
    assert {"threshold", "valid_rate", "rect_precision_free", "n_candidates"} <= set(curve.columns)
    m2, _, _ = evaluate(_Oracle(answers), *args)
    assert m2 == m  # seeded bootstrap: the same metrics.json


class _FrameOracle:
    """A detector stand-in for ``view="frame"``: answers, frame after frame, given rectangles in frame px."""

    class cfg:
        input = "rgb"

    def __init__(self, answers):
        from autograsp.config.inference import InferenceParams

        self.answers = iter(answers)
        self.calls = []
        self.settings = InferenceParams()  # the default block: view frame

    def predict_with_info(self, rgb, depth, camera, score_threshold=None, top_k=None, nms_iou=None, view=None, **rest):
        self.calls.append((rgb.shape, view, camera.width, camera.height, depth.shape))
        self.rest = rest  # evaluate leaves the ridge scan, workspace and scales to the model's own settings
        r = next(self.answers)
        return [
            dict(x=g[0], y=g[1], theta=g[2], w=g[3], h=g[4], score=s, angle_class=0)
            for g, s in zip(r, np.linspace(0.9, 0.5, len(r)))
        ], {}


def test_evaluate_frame_view_reads_the_whole_frame_and_counts_logs_outside_the_centre(sim_raw, tmp_path):
    # evaluate.view frame: the detector sees each whole test frame (not the centre crop of its augmented
    # image) and answers in frame px; the true rectangles of every free log, also those outside the centre
    # crop_px square, then score as valid and as matches of rect_*_free
    from autograsp.augment import augment_jobs, read_shards, write_shards
    from autograsp.config import AugmentParams, EvaluateParams, ValidityParams
    from autograsp.evaluate import evaluate, free_log_rects
    from autograsp.io import schemas
    from autograsp.io.recording import scan_recordings
    from autograsp.io.truth import TruthCache
    from autograsp.core.keys import parse_key

    scan = scan_recordings(sim_raw, root=sim_raw)
    frames, manual = scan.frames, scan.manual
    none = schemas.empty(schemas.GRASPS)
    jobs = augment_jobs(frames, schemas.empty(schemas.PAIRS), schemas.empty(schemas.QA), none, manual, sim_raw, 1)
    crop = 80  # a small centre square: the logs of these 5-log piles reach beyond it
    write_shards(
        [j for j in jobs if j["split"] == "test"], AugmentParams(size=227, crop_px=crop), 0, tmp_path / "aug", 1
    )
    test = read_shards(tmp_path / "aug" / "test")
    truth = TruthCache(sim_raw)
    fr = frames.set_index(["split", "sequence", "frame"])
    answers, outside = [], 0
    for row in test.itertuples(index=False):
        split, seq, f = parse_key(row.frame_key)
        fi = fr.loc[(split, seq, f)].copy()
        fi["frame"] = f
        obj = truth.objects(fi)
        r = free_log_rects(obj[obj["removal_frame"] != f + 1], truth.seg(fi), fi["fx"], 0.04, 1.3, 5)
        if len(r) == 0:
            r = free_log_rects(obj, truth.seg(fi), fi["fx"], 0.04, 1.3, 5)
        W, H = int(fi["width"]), int(fi["height"])
        outside += int(((np.abs(r[:, 0] - (W - 1) / 2) > crop / 2) | (np.abs(r[:, 1] - (H - 1) / 2) > crop / 2)).sum())
        answers.append(r)
    assert outside > 0  # some true grasps lie outside the centre square: the centre view could not see them
    det = _FrameOracle(answers)
    args = (test, frames, manual, sim_raw, EvaluateParams(), ValidityParams(), "auto", 0.04, 1.3, 0)
    assert det.settings.view == "frame"  # the default
    m, chosen, _ = evaluate(det, *args)
    assert len(det.calls) == len(test) and all(v == "frame" for _, v, *_ in det.calls)
    assert all(shape[:2] == (h, w) == d for shape, _, w, h, d in det.calls)  # whole frames, with their depth
    assert all(v is None for v in det.rest.values())  # the ridge scan's params: the model's own
    assert m["rect_top1_accuracy_free"] == 1.0 and m["valid_rate"] > 0.9
    off = (np.abs(chosen["x"] - 159.5) > crop / 2) | (np.abs(chosen["y"] - 119.5) > crop / 2)
    assert off.any() and chosen.loc[off, "valid"].mean() > 0.9  # outside the centre square: scored, and valid
