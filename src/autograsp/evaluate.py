"""Detector evaluation on the test frames: objective valid-grasp rate and the rectangle metric.

- ``valid_rate``: share of predicted candidates valid by :func:`autograsp.judge.validity.grasp_validity` (the
  seed's Table 1, judged by the simulator's truth instead of a person), with the share failing each rule.
- the rectangle metric against the manual labels: a candidate matches when its exact rotated IoU with some
  reference rectangle is > ``rect_iou`` and the axis angles differ by < ``rect_angle_deg`` (the wrap at
  +-90 degrees included). ``rect_top1_accuracy``: share of images whose top-scoring candidate matches;
  ``rect_precision``: share of all candidates that match.
- ``rect_top1_accuracy_free`` / ``rect_precision_free``: the same metric against the true rectangles of
  *every* free log of the frame (simulation truth), built as the simulator builds its manual labels
  (:func:`free_log_rects`): a valid grasp on another free log is not a miss. Only frames with truth count.
- ``auto_agreement_top1`` / ``auto_agreement_precision``: the same metric against the test frame's own
  QA-kept auto labels (:func:`kept_auto_rects`; labels the detector never trained on): a number a real
  recording gives without labelling anything. Only test images with such labels count.
- ``candidates_per_image``, ``score_p10`` / ``score_p50`` / ``score_p90``, ``top1_score_p50``: what the
  detector proposes at ``inference.score_threshold``, with or without any reference.
- ``<rate>_ci``: per-image bootstrap 95 % interval of each rate of :data:`RATES`: the test images resampled
  with replacement ``evaluate.bootstrap`` times (a Generator seeded by the top-level ``seed``), each rate
  recomputed as a ratio of summed per-image counts (:func:`image_counts`, :func:`bootstrap_intervals`).

How: with ``inference.view: frame`` (the default) each test frame of the augmentation shards'
``data/augmented/test`` is read whole from the recording and goes through the detector as a robot runs it
(:meth:`autograsp.model.predict.Detector.predict_with_info`, ``view="frame"``: tiles whose side in metres
matches the training crop's, merged by rotated NMS); with ``view: centre`` its augmented image (the centre
``augment.crop_px`` square) does, and the candidates are mapped back to the source frame's pixels
(:func:`autograsp.augment.unwarp_rects`). Either way candidates above the lowest threshold of
:data:`THRESHOLDS` are kept by rotated NMS and scored in the source frame's pixels (:func:`score_candidates`) with the truth of :mod:`autograsp.io.truth` and the ``validity``
params, the same block the qa stage's label metrics use. A real recording has no truth: its candidates get
``fail = "no_truth"`` and count only in the rectangle metric. :func:`summarise` turns a scored table into
``reports/metrics.json`` (also ``fail_<rule>``: share of judged candidates breaking each rule of
:data:`autograsp.judge.validity.RULES`, and ``images_without_candidates``); :func:`evaluate` returns it with the
per-candidate table at ``inference.score_threshold`` (:data:`autograsp.io.schemas.CANDIDATES`, rectangles
in source px and degrees) and the valid-rate-vs-threshold curve. Units and conventions: docs/design.md.

A rate that cannot be measured (no truth, no manual label, no candidate) is ``None`` in metrics.json with
a sibling ``<rate>_reason`` saying why (:func:`finite_metrics`): the file is strict JSON, never NaN.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import cv2
import numpy as np
import pandas as pd

from autograsp.core import rect as R
from autograsp.judge import reference
from autograsp.core.views import Transform, unwarp_rects
from autograsp.config import EvaluateParams, ValidityParams
from autograsp.config.model import DEPTH_INPUTS
from autograsp.io.images import decode_png
from autograsp.io.truth import TruthCache, visible_axis_positions
from autograsp.core.keys import frame_key, keys_of, parse_key
from autograsp.core.seeding import rng_for
from autograsp.judge.validity import rules_of, validity_of

THRESHOLDS = np.round(np.arange(0.05, 1.0, 0.05), 2)
#: the rates of metrics.json that get a bootstrap interval ``<rate>_ci``
RATES = (
    "valid_rate",
    "rect_precision",
    "rect_top1_accuracy",
    "rect_precision_free",
    "rect_top1_accuracy_free",
    "auto_agreement_precision",
    "auto_agreement_top1",
)
#: per-image counts (:func:`image_counts`) the rates are ratios of
COUNTS = (
    "n",
    "n_match",
    "top1_match",
    "n_judged",
    "n_valid",
    "n_match_free",
    "top1_match_free",
    "image",
    "truth_image",
    "manual_image",
    "n_on_manual",
    "auto_image",
    "n_on_auto",
    "n_match_auto",
    "top1_match_auto",
)
_RATIO = {
    "valid_rate": ("n_valid", "n_judged"),
    "rect_precision": ("n_match", "n_on_manual"),
    "rect_top1_accuracy": ("top1_match", "manual_image"),
    "rect_precision_free": ("n_match_free", "n_judged"),
    "rect_top1_accuracy_free": ("top1_match_free", "truth_image"),
    "auto_agreement_precision": ("n_match_auto", "n_on_auto"),
    "auto_agreement_top1": ("top1_match_auto", "auto_image"),
}
#: the images a rate is measured on (a COUNTS column) and why it is null when there are none
_NEEDS = {
    "valid_rate": ("truth_image", "no simulation truth (truth/ absent)"),
    "rect_precision_free": ("truth_image", "no simulation truth (truth/ absent)"),
    "rect_top1_accuracy_free": ("truth_image", "no simulation truth (truth/ absent)"),
    "rect_precision": ("manual_image", "no manual labels on the test frames (labels_manual/ absent)"),
    "rect_top1_accuracy": ("manual_image", "no manual labels on the test frames (labels_manual/ absent)"),
    "auto_agreement_precision": ("auto_image", "no QA-kept auto label on a test frame"),
    "auto_agreement_top1": ("auto_image", "no QA-kept auto label on a test frame"),
}


def select(rects, scores, score_threshold: float, nms_iou: float, top_k: int) -> np.ndarray:
    """Indices of the candidates kept: score >= threshold, rotated NMS, at most top_k, best first."""
    idx = np.nonzero(np.asarray(scores) >= score_threshold)[0]
    if len(idx) == 0:
        return idx
    keep = R.rotated_nms(R.as_rects(rects)[idx], np.asarray(scores)[idx], nms_iou)
    return idx[keep][:top_k]


def free_log_rects(
    objects: pd.DataFrame, seg: np.ndarray, fx: float, jaw_width_m: float, open_factor: float, per_log: int, camera=None
) -> np.ndarray:
    """The true rectangles of every free log (or object) of a frame, made as the simulator makes its manual
    labels (``sim/record.py:manual_rects``), from truth/objects.parquet and the segmentation alone; with
    ``camera``, a standing cylinder or a bowl from above by its top (:func:`autograsp.judge.reference.top_rects`).

    Centres at ``per_log`` quantiles (15 % .. 85 %) of the visible stretch of the projected axis (61 samples
    from 5 % to 95 % of it, visible where ``seg`` shows the log; fewer than 3 visible: no rectangle);
    closing axis normal to the projected axis; opening ``h`` = apparent diameter x ``open_factor``; jaw
    extent ``w`` = ``jaw_width_m`` at the axis point's depth. Depth and radius are linear along the axis
    (camera depth is an affine function of the 3-D point), so no camera model is needed.

    Parameters
    ----------
    objects : DataFrame
        The frame's rows of truth/objects.parquet (log_id, free, u0_px, v0_px, u1_px, v1_px, z0_cam_m,
        z1_cam_m, radius0_m, radius1_m, axis_angle_deg).
    seg : (H, W) uint16
        Truth instance ids of the frame (0 = ground).
    fx : float
        Focal length, px.
    jaw_width_m : float
        Jaw extent of the reference gripper, m (``sim.jaw_width_m``).
    open_factor : float
        Opening / apparent diameter (``sim.manual_open_factor``).
    per_log : int
        Rectangles per log (``evaluate.free_rects_per_log``).
    camera : tuple, optional
        ``((fx, fy, cx, cy), T_world_camera)`` of the frame (``TruthCache.camera``): needed for upright
        round objects (:func:`autograsp.judge.reference.upright_round`); None: every object as a lying one.

    Returns
    -------
    (N, 5) float64 ``x, y, theta, w, h`` (px, degrees), logs in log_id order.
    """
    out = []
    project = reference.projector(*camera) if camera is not None else None
    for _, log in objects[objects["free"].astype(bool)].sort_values("log_id").iterrows():
        if project is not None and reference.upright_round(log):
            out.append(reference.top_rects(log, seg, project, fx, per_log, jaw_width_m, open_factor))
            continue
        p0 = np.array([log["u0_px"], log["v0_px"]], float)
        p1 = np.array([log["u1_px"], log["v1_px"]], float)
        pick = visible_axis_positions(log, seg, per_log)
        if pick is None:
            continue
        c = p0[None] + pick[:, None] * (p1 - p0)[None]
        z = log["z0_cam_m"] + pick * (log["z1_cam_m"] - log["z0_cam_m"])
        r = log["radius0_m"] + pick * (log["radius1_m"] - log["radius0_m"])
        theta = np.full(len(pick), float(R.normal_angle(log["axis_angle_deg"])))
        out.append(np.stack([c[:, 0], c[:, 1], theta, jaw_width_m * fx / z, 2 * r * fx / z * open_factor], 1))
    return np.concatenate(out) if out else np.zeros((0, 5))


def score_candidates(
    cands: pd.DataFrame,
    frame_info: dict,
    root,
    ev: EvaluateParams,
    validity: ValidityParams,
    jaw_width_m: float,
    open_factor: float,
) -> pd.DataFrame:
    """Validity and rectangle-metric columns for candidates of many images (source-pixel rects).

    ``frame_info``: frame key -> dict(row = the FRAMES row, fx, manual = (M, 5) manual rects, optionally
    auto = (A, 5) QA-kept auto rects). ``jaw_width_m``, ``open_factor``: how the free logs' true rectangles
    are made (:func:`free_log_rects`). Adds log_id, angle_err_deg, open_ratio, fail, valid, match,
    match_auto (vs the auto rects; False without) and match_free (NaN without truth)."""
    truth = TruthCache(root)
    out = []
    for key, g in cands.groupby("frame_key", sort=True):
        info = frame_info[key]
        g = g.reset_index(drop=True)
        r = R.from_frame(g)
        g["match"] = R.rect_matches(r, info["manual"], ev.rect_iou, ev.rect_angle_deg)
        g["match_auto"] = R.rect_matches(r, info.get("auto", np.zeros((0, 5))), ev.rect_iou, ev.rect_angle_deg)
        if truth.has_truth(info["row"]):
            seg, objs = truth.seg(info["row"]), truth.objects(info["row"])
            cam = truth.camera_if_shapes(info["row"], objs)
            v = validity_of(r, seg, objs, info["fx"], validity, cam)
            free = free_log_rects(objs, seg, info["fx"], jaw_width_m, open_factor, ev.free_rects_per_log, cam)
            g["match_free"] = pd.Series(R.rect_matches(r, free, ev.rect_iou, ev.rect_angle_deg), dtype=object)
        else:  # a real recording: no truth, only the rectangle metric against the manual labels
            v = pd.DataFrame(
                dict(log_id=-1, angle_err_deg=np.nan, open_ratio=np.nan, fail="no_truth", valid=np.nan),
                index=range(len(g)),
            )
            g["match_free"] = pd.Series([np.nan] * len(g), dtype=object)
        out.append(pd.concat([g, v], axis=1))
    return pd.concat(out, ignore_index=True) if out else pd.DataFrame()


def image_counts(scored: pd.DataFrame, image_keys, truth_keys, manual_keys=None, auto_keys=()) -> pd.DataFrame:
    """Per test image, the counts every rate is a ratio of (:data:`COUNTS`).

    Parameters
    ----------
    scored : DataFrame
        Candidates kept at one threshold: frame_key, rank (0 = top-1), valid, match, fail ('no_truth' where
        the frame has no truth), where scored against the truth match_free, and optionally match_auto.
    image_keys : sequence of str
        Every test image (an image without a candidate counts: a top-1 miss).
    truth_keys : collection of str
        The images that have simulation truth (the denominator of ``rect_top1_accuracy_free``).
    manual_keys : collection of str, optional
        The images with manual labels (the rect_* denominators); None: every image.
    auto_keys : collection of str
        The images with QA-kept auto labels (the auto_agreement_* denominators).

    Returns
    -------
    DataFrame of int64, one row per image in ``image_keys`` order (index frame_key), columns :data:`COUNTS`:
    n candidates, n_match, top1_match (0/1), n_judged (candidates with truth), n_valid, n_match_free,
    top1_match_free (0/1), image (1), truth_image (0/1), manual_image (0/1), n_on_manual (its candidates),
    auto_image (0/1), n_on_auto, n_match_auto, top1_match_auto (0/1).
    """
    keys = list(image_keys)
    truth_keys, auto_keys = set(truth_keys), set(auto_keys)
    manual_keys = set(keys) if manual_keys is None else set(manual_keys)
    c = pd.DataFrame(0, index=pd.Index(keys, name="frame_key"), columns=list(COUNTS), dtype=np.int64)
    c["image"] = 1
    c["truth_image"] = np.array([k in truth_keys for k in keys], np.int64)
    c["manual_image"] = np.array([k in manual_keys for k in keys], np.int64)
    c["auto_image"] = np.array([k in auto_keys for k in keys], np.int64)
    s = scored[scored["frame_key"].isin(keys)] if len(scored) else scored
    if not len(s):
        return c
    judged = (s["fail"] != "no_truth").to_numpy()
    top = (s["rank"] == 0).to_numpy()
    m = s["match"].astype(bool).to_numpy()
    mf = (
        s["match_free"].astype(object).fillna(False).astype(bool).to_numpy()
        if "match_free" in s.columns
        else np.zeros(len(s), bool)
    ) & judged
    ok = s["valid"].astype(object).fillna(False).astype(bool).to_numpy() & judged
    on_man = s["frame_key"].isin(manual_keys).to_numpy()
    on_auto = s["frame_key"].isin(auto_keys).to_numpy()
    ma = (s["match_auto"].astype(bool).to_numpy() if "match_auto" in s.columns else np.zeros(len(s), bool)) & on_auto
    m = m & on_man
    per = pd.DataFrame(
        dict(
            n=1,
            n_match=m,
            top1_match=m & top,
            n_judged=judged,
            n_valid=ok,
            n_match_free=mf,
            top1_match_free=mf & top,
            n_on_manual=on_man,
            n_on_auto=on_auto,
            n_match_auto=ma,
            top1_match_auto=ma & top,
        ),
        index=s.index,
    ).astype(np.int64)
    agg = per.groupby(s["frame_key"].to_numpy()).sum()
    c.loc[agg.index, agg.columns] = agg.to_numpy()
    return c


def rates_of(sums) -> dict:
    """The :data:`RATES` as ratios of summed counts.

    ``sums``: a mapping or Series of the :data:`COUNTS` (-> floats), or an (..., len(COUNTS)) array in that
    column order (-> arrays). NaN where the denominator is 0."""
    if isinstance(sums, (dict, pd.Series)):
        a = np.array([sums[k] for k in COUNTS], float)
    else:
        a = np.asarray(sums, float)
    ix = {k: i for i, k in enumerate(COUNTS)}
    out = {}
    for name, (num, den) in _RATIO.items():
        d = a[..., ix[den]]
        r = np.divide(a[..., ix[num]], d, out=np.full(np.shape(d), np.nan), where=d > 0)
        out[name] = float(r) if np.ndim(r) == 0 else r
    return out


def bootstrap_intervals(counts: pd.DataFrame, n_resamples: int, rng: np.random.Generator) -> dict:
    """Per-image bootstrap 95 % percentile intervals of the :data:`RATES`.

    Parameters
    ----------
    counts : DataFrame
        :func:`image_counts` of the test images, one row per image.
    n_resamples : int
        Bootstrap resamples; each draws len(counts) images with replacement.
    rng : numpy.random.Generator
        The seeded generator: the same seed gives the same intervals.

    Returns
    -------
    dict ``<rate>_ci`` -> [lo, hi] floats ([NaN, NaN] when no resample has a denominator for that rate).

    Examples
    --------
    >>> one = dict(n=1, n_match=1, top1_match=1, n_judged=1, n_valid=1, n_match_free=1, top1_match_free=1,
    ...            image=1, truth_image=1)
    >>> c = pd.DataFrame([one] * 10 + [{**one, "n_valid": 0}] * 10)
    >>> ci = bootstrap_intervals(c, 2000, np.random.default_rng(0))
    >>> lo, hi = ci["valid_rate_ci"]
    >>> bool(0.2 < lo < 0.5 < hi < 0.8), ci["rect_precision_ci"]
    (True, [1.0, 1.0])
    """
    n = len(counts)
    nan2 = [float("nan"), float("nan")]
    if n == 0 or n_resamples <= 0:
        return {f"{k}_ci": list(nan2) for k in RATES}
    idx = rng.integers(0, n, size=(n_resamples, n))
    weights = np.zeros((n_resamples, n))
    np.add.at(weights, (np.repeat(np.arange(n_resamples), n), idx.ravel()), 1.0)
    rates = rates_of(weights @ counts[list(COUNTS)].to_numpy(float))
    out = {}
    for k in RATES:
        v = rates[k][np.isfinite(rates[k])]
        out[f"{k}_ci"] = [float(x) for x in np.quantile(v, [0.025, 0.975])] if len(v) else list(nan2)
    return out


def summarise(scored: pd.DataFrame, image_keys, truth_keys, label_source: str, manual_keys=None, auto_keys=()) -> dict:
    """Point metrics of the candidates kept at one threshold over the test images ``image_keys`` (those in
    ``truth_keys`` have simulation truth, those in ``manual_keys`` manual labels (None: all), those in
    ``auto_keys`` QA-kept auto labels): the :data:`RATES` (see the module docstring), n_test_images,
    n_truth_images, n_manual_images, n_auto_label_images, n_candidates, images_without_candidates,
    ``fail_<rule>`` shares, candidates_per_image and the score quantiles. NaN where a rate has no
    denominator (:func:`finite_metrics` makes them null with a reason)."""
    keys = list(image_keys)
    counts = image_counts(scored, keys, truth_keys, manual_keys, auto_keys)
    sums = counts.sum()
    n = int(sums["n"])
    s = scored[scored["frame_key"].isin(keys)] if len(scored) else scored
    judged = s[s["fail"] != "no_truth"] if len(s) else s
    m = {
        "label_source": label_source,
        "n_test_images": len(keys),
        "n_truth_images": int(sums["truth_image"]),
        "n_manual_images": int(sums["manual_image"]),
        "n_auto_label_images": int(sums["auto_image"]),
        "n_candidates": n,
        "images_without_candidates": int((counts["n"] == 0).sum()),
        **rates_of(sums),
    }
    # as before: no candidate is no match (where there is something to match)
    if sums["n_on_manual"] == 0 and sums["manual_image"] > 0:
        m["rect_precision"] = 0.0
    if sums["n_on_auto"] == 0 and sums["auto_image"] > 0:
        m["auto_agreement_precision"] = 0.0
    for rule in rules_of(judged["fail"]):
        m[f"fail_{rule}"] = float((judged["fail"] == rule).mean()) if len(judged) else float("nan")
    m.update(score_stats(s, len(keys)))
    return m


def score_stats(chosen: pd.DataFrame, n_images: int) -> dict:
    """What the detector proposes, with or without any reference: ``candidates_per_image`` (mean over the
    ``n_images`` test images, those without a candidate included), ``score_p10`` / ``score_p50`` /
    ``score_p90`` (quantiles of the kept candidates' scores) and ``top1_score_p50`` (median score of each
    image's best candidate). NaN where there is nothing to measure."""
    nan = float("nan")
    sc = chosen["score"].to_numpy(float) if len(chosen) and "score" in chosen.columns else np.zeros(0)
    top = (
        chosen.loc[chosen["rank"] == 0, "score"].to_numpy(float)
        if len(sc) and "rank" in chosen.columns
        else np.zeros(0)
    )
    q = np.quantile(sc, [0.1, 0.5, 0.9]) if len(sc) else [nan] * 3
    return {
        "candidates_per_image": len(chosen) / n_images if n_images else nan,
        "score_p10": float(q[0]),
        "score_p50": float(q[1]),
        "score_p90": float(q[2]),
        "top1_score_p50": float(np.median(top)) if len(top) else nan,
    }


def _why_null(key: str, m: dict) -> str:
    """Why the metric ``key`` of the point metrics ``m`` could not be measured (see :func:`finite_metrics`)."""
    if m.get("n_test_images", 0) == 0:
        return "no test images (data/augmented/test is empty: no test frame to evaluate on)"
    rate = "valid_rate" if key.startswith("fail_") else key
    if rate in _NEEDS:
        images = {
            "truth_image": "n_truth_images",
            "manual_image": "n_manual_images",
            "auto_image": "n_auto_label_images",
        }[_NEEDS[rate][0]]
        if m.get(images, 0) == 0:
            return _NEEDS[rate][1]
        return "no candidate at inference.score_threshold on the test images it is measured on"
    if m.get("n_candidates", 0) == 0:
        return "no candidate at inference.score_threshold"
    return "not measurable on these test images"


def finite_metrics(m: dict, ci_reason: str | None = None) -> dict:
    """metrics.json as strict JSON: every non-finite number becomes ``None`` with a sibling
    ``<key>_reason`` (a null ``<rate>_ci`` shares ``<rate>_reason``; with a finite rate it gets its own
    ``<rate>_ci_reason``: ``ci_reason`` when given, e.g. no resamples, else why no resample had a
    denominator). Raises ValueError if anything non-finite is left (``json.dumps(allow_nan=False)``).

    >>> finite_metrics({"n_test_images": 3, "n_truth_images": 0, "valid_rate": float("nan"),
    ...                 "valid_rate_ci": [float("nan")] * 2, "n_candidates": 4})["valid_rate_reason"]
    'no simulation truth (truth/ absent)'
    """

    def bad(v):
        return isinstance(v, float) and not math.isfinite(v)

    out = {}
    for k, v in m.items():
        if isinstance(v, (list, tuple)) and any(bad(float(x)) for x in v):
            out[k] = None
            rate = k[:-3] if k.endswith("_ci") else k
            if not bad(m.get(rate, float("nan"))):
                out[f"{k}_reason"] = ci_reason or _why_null(rate, m)
        elif isinstance(v, (float, np.floating)) and bad(float(v)):
            out[k] = None
        else:
            out[k] = v.item() if isinstance(v, np.generic) else v
    for k, v in list(out.items()):
        if v is None and not k.endswith("_ci") and f"{k}_reason" not in out:
            out[f"{k}_reason"] = _why_null(k, m)
    json.dumps(out, allow_nan=False)
    return out


def kept_auto_rects(grasps: pd.DataFrame, qa: pd.DataFrame, split: str = "test") -> dict[str, np.ndarray]:
    """The QA-kept auto labels of each frame of ``split``: frame key -> (N, 5) rects (source px, degrees).

    A row of data/grasps.parquet counts when QA kept its source pair (``pair_id``; data/qa.parquet
    ``keep``), as the train split's labels in :func:`autograsp.augment.augment_jobs`: a frame's own pair
    and, with ``grasps.propagate``, later removals propagated back to it, in (removal_rank, pair_id)
    order. Frames without such a row are absent."""
    if not len(grasps) or not len(qa):
        return {}
    keep = set(qa.loc[qa["keep"].astype(bool), "pair_id"])
    g = grasps[(grasps["split"] == split) & grasps["pair_id"].isin(keep)].copy()
    if "removal_rank" not in g.columns:
        g["removal_rank"] = 0
    g = g.sort_values(["split", "sequence", "frame", "removal_rank", "pair_id"], kind="stable")
    return {frame_key(*t): R.from_frame(x) for t, x in g.groupby(["split", "sequence", "frame"], sort=True)}


def _predict_frame(detector, frame_row, root, score_threshold: float):
    """The detector on one whole source frame (``view="frame"``) with its own settings (``detector.settings``:
    the ridge scan, the workspace, the view scales, the lead) but ``score_threshold`` and no top-k: (rects
    (N, 5) in frame px and degrees, scores, angle classes), every candidate above ``score_threshold`` after
    rotated NMS, best first (``Detector.predict``)."""
    from autograsp.io.camera import Camera
    from autograsp.io.images import read_depth, read_rgb

    root = Path(root)
    rgb = read_rgb(root / frame_row["rgb_path"])
    depth = read_depth(
        root / frame_row["depth_path"], float(frame_row["depth_scale_m"]), float(frame_row["depth_offset_m"])
    )
    cam = Camera(
        int(frame_row["width"]),
        int(frame_row["height"]),
        float(frame_row["fx"]),
        float(frame_row["fy"]),
        float(frame_row["cx"]),
        float(frame_row["cy"]),
        float(frame_row["depth_scale_m"]),
    )
    out, _ = detector.predict_with_info(rgb, depth, cam, score_threshold, 10**6, view="frame")
    rects = np.array([[g["x"], g["y"], g["theta"], g["w"], g["h"]] for g in out], float).reshape(-1, 5)
    return rects, np.array([g["score"] for g in out], float), np.array([g["angle_class"] for g in out], int)


def evaluate(
    detector,
    test_table: pd.DataFrame,
    frames: pd.DataFrame,
    manual: pd.DataFrame,
    root,
    ev: EvaluateParams,
    validity: ValidityParams,
    label_source: str,
    jaw_width_m: float,
    open_factor: float,
    seed: int,
    auto: dict | None = None,
) -> tuple[dict, pd.DataFrame, pd.DataFrame]:
    """Run the detector on every test frame of the augmentation shards (the whole frame or its augmented centre
    image, as ``detector.settings.view`` says) and score it, run with the detector's own settings (the
    ``inference`` block its file carries: threshold, NMS, top-k, view, ridge scan, workspace, view scales).

    ``jaw_width_m``, ``open_factor``: how the simulator made its manual labels (``sim.jaw_width_m``,
    ``sim.manual_open_factor``), for the free logs' true rectangles; ``seed``: the bootstrap's seed;
    ``auto``: the test frames' QA-kept auto labels (:func:`kept_auto_rects`) for the auto_agreement_* rates.

    Returns (metrics with the ``<rate>_ci`` intervals, strict JSON (:func:`finite_metrics`), per-candidate
    table at the params' threshold (with a match_auto column), valid-rate-vs-threshold curve). No test
    image: metrics with every rate null and its reason, empty tables.
    """
    auto = auto or {}
    st = detector.settings
    fr = frames.set_index(["split", "sequence", "frame"])
    man_by_key = dict(list(manual.groupby(np.array(keys_of(manual), dtype=object)))) if len(manual) else {}
    truth = TruthCache(root)
    info = {}
    truth_keys = set()
    raw = []
    for row in test_table.itertuples(index=False):
        split, seq, f = parse_key(row.frame_key)
        fi = fr.loc[(split, seq, f)].copy()
        fi["frame"] = f
        man = man_by_key.get(row.frame_key, manual.iloc[:0])
        info[row.frame_key] = dict(
            row=fi, fx=float(fi["fx"]), manual=R.from_frame(man), auto=auto.get(row.frame_key, np.zeros((0, 5)))
        )
        if truth.has_truth(fi):
            truth_keys.add(row.frame_key)
        lowest = min(THRESHOLDS.min(), st.score_threshold)
        if st.view == "frame":
            full, sc, cl = _predict_frame(detector, fi, root, lowest)
        else:
            rgb = cv2.cvtColor(decode_png(row.rgb_png), cv2.COLOR_BGR2RGB)
            dep = decode_png(row.depth_png) if detector.cfg.input in DEPTH_INPUTS else None
            rects, scores, cls = detector.predict_resized(rgb, dep)
            tf = Transform(np.asarray(row.transform, float).reshape(2, 3), row.angle_deg, row.scale)
            keep = select(rects, scores, lowest, st.nms_iou, 10**6)
            full, sc, cl = unwarp_rects(rects[keep], tf), scores[keep], cls[keep]
        for k, (g, s, c) in enumerate(zip(full, sc, cl)):
            raw.append(
                dict(
                    frame_key=row.frame_key,
                    x=g[0],
                    y=g[1],
                    theta=g[2],
                    w=g[3],
                    h=g[4],
                    score=float(s),
                    angle_class=int(c),
                    nms_rank=k,
                )
            )
    allc = pd.DataFrame(raw, columns=["frame_key", "x", "y", "theta", "w", "h", "score", "angle_class", "nms_rank"])
    scored_all = (
        score_candidates(allc, info, root, ev, validity, jaw_width_m, open_factor)
        if len(allc)
        else allc.assign(
            match=[], match_auto=[], match_free=[], log_id=[], angle_err_deg=[], open_ratio=[], fail=[], valid=[]
        )
    )
    keys = list(test_table["frame_key"])
    manual_keys = [k for k in keys if len(info[k]["manual"])]
    auto_keys = [k for k in keys if len(info[k]["auto"])]

    def at(th):
        s = scored_all[scored_all["score"] >= th].copy()
        s["rank"] = s.groupby("frame_key").cumcount()
        return s[s["rank"] < st.top_k]

    sets = (truth_keys, manual_keys, auto_keys)
    chosen = at(st.score_threshold)
    metrics = summarise(chosen, keys, truth_keys, label_source, manual_keys, auto_keys)
    metrics.update(
        bootstrap_intervals(image_counts(chosen, keys, *sets), ev.bootstrap, rng_for(seed, "evaluate", "bootstrap"))
    )
    curve_keys = ("valid_rate", "rect_precision", "rect_precision_free", "n_candidates")
    sums = [(t, summarise(at(t), keys, truth_keys, label_source, manual_keys, auto_keys)) for t in THRESHOLDS]
    curve = pd.DataFrame([dict(threshold=float(t), **{k: m[k] for k in curve_keys}) for t, m in sums])
    ci_reason = "evaluate.bootstrap is 0: no resamples" if ev.bootstrap <= 0 else None
    return finite_metrics(metrics, ci_reason), chosen.reset_index(drop=True), curve


def predictions_figure(
    out_png, chosen: pd.DataFrame, test_table: pd.DataFrame, frames: pd.DataFrame, root, n: int = 8
) -> None:
    """A grid of test frames with their candidates: valid in green, invalid in red (the seed's Figure 7);
    on a frame without simulation truth, not judged: every candidate in yellow, the title says so. No test
    image: one panel saying so."""
    from autograsp.io.images import read_rgb
    from autograsp.report.viz import _plt, draw_rects

    plt = _plt()
    keys = list(test_table["frame_key"])[:: max(len(test_table) // n, 1)][:n]
    cols = 4
    rows = max((len(keys) + cols - 1) // cols, 1)
    fig, ax = plt.subplots(rows, cols, figsize=(4 * cols, 3.2 * rows), squeeze=False)
    root = Path(root)
    paths = dict(zip(keys_of(frames), frames["rgb_path"]))
    for a in ax.ravel():
        a.axis("off")
    if not keys:
        ax[0, 0].text(0.5, 0.5, "no test images", ha="center", va="center")
    for a, key in zip(ax.ravel(), keys):
        img = read_rgb(root / paths[key])
        c = chosen[chosen["frame_key"] == key]
        judged = (c["fail"] != "no_truth").to_numpy(bool)
        if len(c) and not judged.any():  # a real recording: nothing to judge the candidates by
            a.imshow(draw_rects(img, R.from_frame(c), color=(255, 220, 0), thickness=2))
            a.set_title(f"{key}: {len(c)} candidates (no truth)", fontsize=9)
            continue
        ok = c["valid"].astype(object).fillna(False).astype(bool)
        img = draw_rects(img, R.from_frame(c[~ok]), color=(255, 40, 40), thickness=2)
        img = draw_rects(img, R.from_frame(c[ok]), color=(40, 255, 40), thickness=2)
        a.imshow(img)
        a.set_title(f"{key}: {int(c['valid'].sum())}/{len(c)} valid", fontsize=9)
    fig.tight_layout()
    Path(out_png).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=80, metadata={"Software": None})
    plt.close(fig)
