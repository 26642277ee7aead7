"""Pixels without a reading (issue 22): a surface nearer than the sensor's minimum range reads nothing, and
a removed object cut into pieces by such pixels is one object with ``refine.join_unread``."""

from __future__ import annotations

import numpy as np
import pytest

from autograsp.config import DiffParams, QAParams, RefineParams
from autograsp.config.sensor import D435Params, ToFParams
from autograsp.label.pair import mask_pair
from autograsp.label.refine import join_through_unread
from types import SimpleNamespace

from autograsp.qa import RULES, pair_reasons
from autograsp.sim.sensor import apply_d435, apply_tof

FX = 200.0  # px: a 36 cm^2 component is about 1400 px at 0.32 m
TABLE = 0.32  # m: a camera close above a table, as in tabletop removal recordings


@pytest.mark.parametrize(
    "apply, params",
    [
        (lambda z, rgb, rng: apply_d435(z, rgb, 600.0, D435Params(), rng), D435Params()),
        (lambda z, rgb, rng: apply_tof(z, rgb, ToFParams(), rng), ToFParams()),
    ],
)
def test_nearer_than_the_minimum_range_reads_nothing(apply, params):
    clean = np.full((60, 80), 0.7, np.float32)
    clean[20:40, 20:40] = params.min_range_m - 0.05  # a box top too near
    clean[20:40, 50:70] = params.min_range_m + 0.05  # one just beyond it
    rgb = np.random.default_rng(0).integers(60, 200, (60, 80, 3), dtype=np.uint8)
    out = apply(clean, rgb, np.random.default_rng(1))
    assert not out[22:38, 22:38].any()
    assert (out[22:38, 52:68] > 0).mean() > 0.9 and (out[5:15, 5:75] > 0).mean() > 0.9


def _standing_box():
    """A standing box seen from close above: its top nearer than the minimum range (no reading), a 16 px
    rim of read sides, whose long sides four 24 px patches without a reading in both frames cut; after its
    removal the table reads everywhere but in those patches. Returns before, after depth (m) and the box's footprint."""
    H, W = 240, 320
    foot = np.zeros((H, W), bool)
    foot[40:200, 60:260] = True
    top = np.zeros((H, W), bool)
    top[56:184, 76:244] = True
    rng = np.random.default_rng(0)
    before = np.full((H, W), TABLE, np.float32)
    before[foot] = 0.27
    before[top] = 0.0
    after = np.full((H, W), TABLE, np.float32)
    before += rng.normal(0, 0.001, (H, W)).astype(np.float32) * (before > 0)
    after += rng.normal(0, 0.001, (H, W)).astype(np.float32)
    for x0 in (110, 200):  # patches without a reading in both frames cut the rim's long sides (wider than the
        for ys in (slice(30, 56), slice(184, 210)):  # fill and the closing bridge)
            before[ys, x0 : x0 + 24] = 0.0
            after[ys, x0 : x0 + 24] = 0.0
    return before, after, foot


MULTIPLE = [r for r in RULES if r.name == "multiple_objects"]


def _multiple(st) -> bool:
    return bool(pair_reasons(SimpleNamespace(**st), QAParams(), MULTIPLE))


def test_pieces_joined_through_the_unread_top_are_one_object():
    before, after, foot = _standing_box()
    diff = DiffParams()
    rm, st = mask_pair(before, after, diff, RefineParams(join_unread=False), FX)
    assert st["n_large_components"] >= 2 and _multiple(st)  # the rim in pieces: two objects taken, for QA
    rm, st = mask_pair(before, after, diff, RefineParams(), FX)  # joined by default
    assert st["n_large_components"] == 1 and not _multiple(st)
    m = rm.mask > 0
    iou = (m & foot).sum() / (m | foot).sum()
    assert iou > 0.85, iou  # the rim's pieces and the top between them: the box's footprint


def test_a_piece_apart_stays_apart():
    p = np.zeros((40, 60), np.uint8)
    p[5:15, 5:20] = 1
    p[5:15, 30:45] = 1
    p[25:35, 5:45] = 1
    unread = np.zeros((40, 60), bool)
    unread[6:14, 20:30] = True  # joins the first two only
    out = join_through_unread(p, unread)
    assert out[6:14, 20:30].all() and not out[16:24].any()
    assert np.array_equal(join_through_unread(p, np.zeros_like(unread)), p)
