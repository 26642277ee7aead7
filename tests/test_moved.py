"""label/pair.py moved_away: a neighbour that rolled or slid when a log was taken is not a second object.

On heaps a removal often makes a neighbour roll a few centimetres: the strip it uncovered changed by a log's
thickness and shows something else, like a second removal, and QA rejected the clean pair as
``multiple_objects`` (4.7 % of the clean heap pairs). What tells the two apart: the rolled log's surface is
still there in the after frame, moved a little and at most a little lower; a log taken is gone. These scenes
are logs (half-cylinders in depth, 1 mm steps, 1.5 mm noise) on a plane 0.8 m from a camera with fx 300 px,
with known answers.
"""

import numpy as np
import pytest

from autograsp.config import DiffParams, RefineParams
from autograsp.label.pair import mask_pair, moved_away

PX_M = 0.8 / 300  # metres a pixel at 0.8 m


def _log(z: np.ndarray, yc_px: float, r_m: float, x0: int, x1: int, lift_m: float = 0.0) -> None:
    """Lay a log along x (columns x0:x1) with its axis at row ``yc_px``, radius ``r_m``, its underside
    ``lift_m`` above the plane at 0.8 m (in place: the nearer surface wins)."""
    dy = (np.arange(z.shape[0]) - yc_px) * PX_M
    on = np.abs(dy) < r_m
    top = np.where(on, 0.8 - lift_m - r_m - np.sqrt(np.clip(r_m**2 - dy**2, 0, None)), np.inf)
    z[:, x0:x1] = np.minimum(z[:, x0:x1], top[:, None])


def _scene(b_after_px: float | None, b_before_px: float = 95, lift_m: float = 0.008):
    """Log A (radius 3 cm, row 70) is taken. Neighbour B (radius 2.5 cm, lying ``lift_m`` up on A's flank at
    row ``b_before_px``) rolls to row ``b_after_px`` onto the plane (None: B is taken too)."""
    rng = np.random.default_rng(0)
    before, after = np.full((200, 300), 0.8), np.full((200, 300), 0.8)
    _log(before, 70, 0.03, 40, 200)
    _log(before, b_before_px, 0.025, 60, 220, lift_m)
    if b_after_px is not None:
        _log(after, b_after_px, 0.025, 60, 220)
    before += rng.normal(0, 0.0015, before.shape)
    after += rng.normal(0, 0.0015, after.shape)
    q = lambda z: (np.round(z / 1e-3) * 1e-3).astype(np.float32)  # noqa: E731
    return q(before), q(after)


def _stats(scene, moved_max_m: float):
    before, after = scene
    rm, st = mask_pair(before, after, DiffParams(), RefineParams(moved_max_m=moved_max_m), 300.0)
    return rm, st


@pytest.mark.parametrize("b_after_px", [88, 86])
def test_a_neighbour_that_rolled_into_the_gap_is_not_a_second_object(b_after_px):
    rm, off = _stats(_scene(b_after_px), 0.0)
    assert rm.n_large_components == 2 and off["n_large_components"] == 2  # the test off: two objects
    _, on = _stats(_scene(b_after_px), 0.04)
    assert (on["n_large_components"], on["n_settled"]) == (1, 1)
    assert on["largest_share"] == 1.0
    assert on["area_px"] == off["area_px"]  # the mask itself is unchanged: only the count


@pytest.mark.parametrize("b_row", [115, 150])
def test_a_second_log_taken_stays_a_second_object(b_row):
    scene = _scene(None, b_row, 0.0)
    _, st = _stats(scene, 0.04)
    assert (st["n_large_components"], st["n_settled"]) == (2, 0)
    # ... while a bound above the log's height (5 cm) lets its top match the plane below: the limit
    _, loose = _stats(scene, 0.06)
    assert loose["n_settled"] == 1


def test_moved_away_finds_the_shift_and_not_on_a_gone_surface():
    before, after = _scene(86)
    comp = np.zeros(before.shape, bool)
    comp[99:105, 60:220] = True  # the lower edge of B's old place (rows 86-104), uncovered by the roll of 9 px
    found, new, dx, dy = moved_away(before, after, comp, 15)
    assert found >= 0.5 and new >= 0.5 and dx == 0 and abs(dy + 9) <= 3  # to 1 cm a curved edge matches +-3 px
    gone = np.full_like(after, 0.8)
    assert moved_away(before, gone, comp, 15)[1] == 0.0  # the plane 3-5 cm below is beyond the offset bound
    assert moved_away(before, after, comp, 0) == (0.0, 0.0, 0, 0)  # no move allowed: nothing found


@pytest.mark.parametrize("b_row, lift_m, c_row", [(140, 0.02, 160), (135, 0.01, 158), (140, 0.03, 158)])
def test_a_log_taken_off_another_log_stays_a_second_object(b_row, lift_m, c_row):
    """B lay on the flank of log C, which stays: C's surface is within the offset bound of B's and beside it,
    but it was there before too, so it is not B found again (a fault of the scatter piles that a rule without
    the 'where the frame changed' share took for a moved neighbour)."""
    rng = np.random.default_rng(0)
    before, after = np.full((200, 300), 0.8), np.full((200, 300), 0.8)
    _log(before, 70, 0.03, 40, 200)
    _log(before, b_row, 0.025, 60, 220, lift_m)
    for z in (before, after):
        _log(z, c_row, 0.03, 50, 230)
    before += rng.normal(0, 0.0015, before.shape)
    after += rng.normal(0, 0.0015, after.shape)
    q = lambda z: (np.round(z / 1e-3) * 1e-3).astype(np.float32)  # noqa: E731
    _, st = _stats((q(before), q(after)), 0.04)
    assert (st["n_large_components"], st["n_settled"]) == (2, 0)


def test_moved_on_by_default_below_the_thinnest_log_and_validated():
    from autograsp.config import SimParams

    thinnest = 2 * SimParams().radius_m[0] * (1 - SimParams().taper)  # a log's smallest diameter, m
    assert 0 < RefineParams().moved_max_m < thinnest
    with pytest.raises(ValueError, match="moved_match"):
        RefineParams(moved_match=0.0).validate()


def test_a_flat_top_is_never_found_again():
    """A box's flat top, taken, would match any flat surface within the offset bound (the table 4 cm below,
    where its own old place changed): a surface flatter than the tolerance says nothing and is not found."""
    rng = np.random.default_rng(1)
    before = (0.8 + rng.normal(0, 0.0015, (200, 300))).astype(np.float32)
    after = (0.8 + rng.normal(0, 0.0015, (200, 300))).astype(np.float32)
    before[140:170, 120:220] -= 0.035  # a 3.5 cm box, taken: its top is 3.5 cm above the table
    comp = np.zeros(before.shape, bool)
    comp[140:170, 120:220] = True
    assert moved_away(before, after, comp, 15) == (0.0, 0.0, 0, 0)


def _slide_scene(b_after_px: float):
    """Log A (row 70) is taken; neighbour B (radius 2.5 cm, on the plane at row 140) slides to ``b_after_px``."""
    rng = np.random.default_rng(1)
    before, after = np.full((200, 300), 0.8), np.full((200, 300), 0.8)
    _log(before, 70, 0.03, 40, 200)
    _log(before, 140, 0.025, 60, 220)
    _log(after, b_after_px, 0.025, 60, 220)
    before += rng.normal(0, 0.0015, before.shape)
    after += rng.normal(0, 0.0015, after.shape)
    q = lambda z: (np.round(z / 1e-3) * 1e-3).astype(np.float32)  # noqa: E731
    return q(before), q(after)


def test_the_sliver_a_sliding_neighbour_leaves_is_not_depth_that_came():
    """``refine.shrunk_min_width_m``: a neighbour that slid 3 px (8 mm) leaves a sliver of nearer depth along
    its leading edge, counted in full with the width 0 and not at all with 1 cm (the default); one that slid 30 px (8 cm)
    came to lie where the floor was, and the width keeps most of that area."""
    for slide, kept in ((3, 0.0), (30, 0.5)):
        before, after = _slide_scene(140 - slide)
        _, off = mask_pair(before, after, DiffParams(), RefineParams(shrunk_min_width_m=0.0), 300.0)
        _, on = mask_pair(before, after, DiffParams(), RefineParams(shrunk_min_width_m=0.01), 300.0)
        assert off["shrunk_cm2"] > 5.0, (slide, off["shrunk_cm2"])
        if kept == 0.0:
            assert on["shrunk_cm2"] == 0.0, on["shrunk_cm2"]
        else:
            assert on["shrunk_cm2"] >= kept * off["shrunk_cm2"], (on["shrunk_cm2"], off["shrunk_cm2"])
        assert on["area_px"] == off["area_px"]  # the mask is not touched
