"""qa.py: the QA reasons are one table (qa.RULES: name, the qa.* params it reads, check) that drives QA."""

import dataclasses

import pandas as pd

from autograsp.config import QAParams
from autograsp.qa import REASONS, RULES, Rule, qa_reasons


def _pair(pid, **kw):
    row = dict(
        pair_id=pid,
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
    return {**row, **kw}


def _spine(pid, **kw):
    row = dict(pair_id=pid, spine_length_px=150.0, spine_length_cm=23.0, elongation=3.5, n_rects=10, h_median_px=45.0)
    return {**row, **kw}


def test_reasons_are_the_rule_table_and_every_threshold_has_a_rule():
    """A qa.* threshold no rule reads, or a rule outside REASONS, was a silent gap."""
    assert REASONS == tuple(r.name for r in RULES) and len(set(REASONS)) == len(REASONS)
    read = {p for r in RULES for p in r.params}
    fields = {f.name for f in dataclasses.fields(QAParams)} - {"bad_iou"}  # bad_iou: fault_scores, not a rule
    assert read == fields, read ^ fields


def test_a_rule_added_to_the_table_is_applied_and_reported_in_table_order():
    """A new rule is one row of the table: qa_reasons applies it with no other change."""
    pairs = pd.DataFrame(
        [
            _pair("train/s/0000", area_cm2=900.0),
            _pair("train/s/0001"),
            _pair("train/s/0002", error="x.png: corrupt", area_cm2=900.0),
        ]
    )
    spines = pd.DataFrame([_spine("train/s/0000"), _spine("train/s/0001", spine_length_cm=1.0)])
    big = Rule("over_500_cm2", ("max_area_cm2",), lambda r, c: r.area_cm2 > 500)
    qa = qa_reasons(pairs, spines, QAParams(), rules=(*RULES[:3], big, *RULES[3:])).set_index("pair_id")
    assert qa.loc["train/s/0000", "reasons"] == "over_500_cm2"
    assert qa.loc["train/s/0001", "reasons"] == "skeleton_short"  # the table's own rules still apply
    assert qa.loc["train/s/0002", "reasons"] == "unreadable"  # an 'alone' rule: nothing else is looked at
    assert qa_reasons(pairs, spines, QAParams()).set_index("pair_id").loc["train/s/0000", "keep"]


def test_camera_moved_by_an_unverified_fit_above_max_motion_fit_px_unless_corrected():
    """The registration's fit counts even when the depth does not verify it, above qa.max_motion_fit_px (px)."""
    c = QAParams()
    pairs = pd.DataFrame(
        [
            _pair("train/s/0000", motion_px=0.0, motion_fit_px=c.max_motion_fit_px + 1.0),
            _pair("train/s/0001", motion_px=0.0, motion_fit_px=c.max_motion_fit_px - 1.0),
            _pair("train/s/0002", motion_px=1.2, motion_fit_px=c.max_motion_fit_px + 1.0, motion_corrected=True),
            _pair("train/s/0003", motion_px=0.0, motion_fit_px=float("nan")),
        ]
    )
    spines = pd.DataFrame([_spine(f"train/s/000{i}") for i in range(4)])
    qa = qa_reasons(pairs, spines, c).set_index("pair_id")
    assert qa["reasons"].tolist() == ["camera_moved", "", "", ""]


def test_no_grasps_spares_a_pair_whose_only_centres_ran_off_the_frame():
    """A log cut by the image border (grasps.border dropped every centre: its width cannot be measured)
    is a right pair with no label, not a failed one; a mask with no rectangle for another reason is
    still ``no_grasps``, and a spines table without the column (from before grasps.border) counts 0."""
    pairs = pd.DataFrame([_pair("train/s/0000"), _pair("train/s/0001")])
    spines = pd.DataFrame(
        [_spine("train/s/0000", n_rects=0, border_dropped=7), _spine("train/s/0001", n_rects=0, border_dropped=0)]
    )
    qa = qa_reasons(pairs, spines, QAParams()).set_index("pair_id")
    assert qa["reasons"].tolist() == ["", "no_grasps"]
    old = qa_reasons(pairs, spines.drop(columns="border_dropped"), QAParams())
    assert old["reasons"].tolist() == ["no_grasps", "no_grasps"]
