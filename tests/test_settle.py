"""label/pair.py settled_components: a neighbour that settled after a removal is not a second object.

On the default data two clean test pairs were rejected as ``multiple_objects``: the removed log had held a
neighbour that slid about 2 cm lower (median depth change 2.1 and 2.3 cm against 11.8 and 8.1 for the removed
log, colour change 31-51 against 119-153). These scenes have the same shape, with known answers.
"""

import dataclasses

import numpy as np
import pytest

from autograsp.config import DiffParams, RefineParams
from autograsp.label.pair import mask_pair

GROUND, LOG_A, LOG_B = (170, 150, 120), (90, 60, 30), (80, 55, 30)


def _scene(b_after_drop_m: float | None, b_colour_after=LOG_B):
    """A plane at 0.8 m (1.5 mm noise, 1 mm steps). Log A, 60 x 60 px and 5 cm high, is taken. Beside it
    neighbour B, 30 x 100 px and 4 cm high, drops by ``b_after_drop_m`` (None: taken too) and shows
    ``b_colour_after``. Returns depth before, after, rgb before, after."""
    rng = np.random.default_rng(0)
    q = lambda z: np.round(z / 1e-3).astype(np.float32) * np.float32(1e-3)  # noqa: E731
    before = 0.8 + rng.normal(0, 0.0015, (200, 300))
    after = 0.8 + rng.normal(0, 0.0015, (200, 300))
    A, B = (slice(40, 100), slice(40, 100)), (slice(140, 170), slice(120, 220))
    before[A] -= 0.05
    before[B] -= 0.04
    if b_after_drop_m is not None:
        after[B] -= 0.04 - b_after_drop_m
    rgb_b = np.empty((200, 300, 3), np.uint8)
    rgb_b[:] = GROUND
    rgb_b[A] = LOG_A
    rgb_b[B] = LOG_B
    rgb_a = np.empty_like(rgb_b)
    rgb_a[:] = GROUND
    rgb_a[B] = GROUND if b_after_drop_m is None else b_colour_after
    rgb_b = (rgb_b.astype(int) + rng.integers(-3, 4, rgb_b.shape)).clip(0, 255).astype(np.uint8)
    return q(before), q(after), rgb_b, rgb_a


def _stats(scene, refine=RefineParams(), rgb=True):
    before, after, rgb_b, rgb_a = scene
    kw = dict(rgb_before=rgb_b, rgb_after=rgb_a) if rgb else {}
    rm, st = mask_pair(before, after, DiffParams(), refine, 300.0, **kw)
    assert rm.area_px == pytest.approx(3600, rel=0.05)  # the kept component is log A either way
    return st


def test_a_neighbour_that_dropped_two_centimetres_is_settled_not_taken():
    st = _stats(_scene(0.02))
    assert (st["n_large_components"], st["n_settled"]) == (1, 1)
    assert st["largest_share"] > 0.95  # B no longer counts against A
    # the depth alone says the same when there is no colour
    assert _stats(_scene(0.02), rgb=False)["n_settled"] == 1


def test_a_second_log_taken_stays_a_second_object():
    st = _stats(_scene(None))
    assert (st["n_large_components"], st["n_settled"]) == (2, 0)
    assert st["largest_share"] < 0.75  # QA's multiple_objects (qa.min_largest_share) applies


def test_a_thin_object_taken_is_not_settled_when_its_colour_changed():
    """A flat part 2 cm thick taken with the log has a small depth change like a settled neighbour, but
    what shows where it lay is something else: the colour test keeps it a second object."""
    st = _stats(_scene(0.02, b_colour_after=GROUND))
    assert (st["n_large_components"], st["n_settled"]) == (2, 0)


def test_settle_off_counts_every_large_component():
    st = _stats(_scene(0.02), refine=dataclasses.replace(RefineParams(), settle_depth_ratio=0.0))
    assert (st["n_large_components"], st["n_settled"]) == (2, 0)
    with pytest.raises(ValueError, match="settle"):
        RefineParams(settle_rgb_ratio=-1.0).validate()
