"""``sim.pile: heap`` (the seed's Figure 2) builds a heap; ``sim.pile: scatter`` (the default) is unchanged."""

import dataclasses
import doctest

import numpy as np
import pytest

from autograsp.config import Params, ParamsError, SimParams
from autograsp.sim.pipeline import config_from_params
from autograsp.sim.record import build_pile
from autograsp.sim import scene
from autograsp.sim.scene import resting_share, support_layers

from conftest import small_config

HEAP_SEQ = "pile00"


def heap_configs():
    sim = dataclasses.replace(Params().sim, pile="heap")
    return {split: config_from_params(sim, 0, split) for split in ("train", "test")}


def poses(pile) -> np.ndarray:
    return np.array([np.concatenate(pile.pose(i)) for i in pile.present])


@pytest.fixture(scope="module")
def heap():
    """The heap as frame 0 sees it; ``frame0`` keeps its poses (a test may step the pile on)."""
    pile = build_pile(heap_configs()["train"], "train", HEAP_SEQ)
    pile.frame0 = poses(pile)
    yield pile
    pile.close()


def test_heap_is_a_heap(heap):
    h = Params().sim.heap
    n = len(heap.present)
    assert h.logs_min <= n <= h.logs_max and 16 <= n <= 24
    assert resting_share(heap.rests_on()) >= 0.6
    # two layers or more: a log's centre higher than two largest radii, on a chain of logs resting on logs
    r_max = max(s.radius for s in heap.specs.values())
    assert max(heap.pose(i)[0][2] for i in heap.present) > 2 * r_max
    assert max(heap.layers().values()) >= 2
    # nothing stands on its end (the lay-down loop)
    assert all(abs(heap.rotation(i)[2, 2]) < 0.5 for i in heap.present)


def test_both_eyes_see_the_centre_of_every_log(heap):
    for cfg in heap_configs().values():
        cam = cfg.camera()
        uv, z = cam.project(heap.frame0[:, :3])
        assert np.all(z > 0) and np.all((uv >= 0) & (uv < [cfg.width, cfg.height])), cfg.eye


def test_heap_is_deterministic(heap):
    again = build_pile(heap_configs()["train"], "train", HEAP_SEQ)
    try:
        assert again.present == heap.present and again.attempts == heap.attempts
        assert np.array_equal(poses(again), heap.frame0)
    finally:
        again.close()


def test_heap_has_settled(heap):
    # half a second more moves no log by more than 5 mm (this steps the fixture's pile on: the last heap test)
    heap.settle(seconds=0.5, max_seconds=0.5)
    assert np.abs(poses(heap)[:, :3] - heap.frame0[:, :3]).max() < 0.005


@pytest.mark.slow
def test_scatter_is_unchanged():
    # frame 0 of conftest's small pile (seed 7, train/pile00), recorded with the code before sim.pile existed
    pinned = {
        1: (-0.030035990689557052, 0.09424272086062155, 0.02851606252216884),
        2: (-0.06324051124528947, -0.13316297074836073, 0.03373023290066402),
        3: (-0.26938685323505074, 0.05477171117549405, 0.03388480510554674),
        4: (0.01591898036246213, 0.017919521042569633, 0.04488721022647966),
        5: (-0.10903163246493816, 0.046815495190607036, 0.08499643657639133),
    }
    radii = {
        1: 0.02786160791168752,
        2: 0.03302046569931685,
        3: 0.032927084878759255,
        4: 0.028100880851338793,
        5: 0.032762022196055535,
    }
    cfg = small_config()
    assert cfg.pile == "scatter"
    pile = build_pile(cfg, "train", "pile00")
    try:
        assert pile.present == sorted(pinned) and pile.attempts == 1
        for i, xyz in pinned.items():
            assert tuple(pile.pose(i)[0]) == pytest.approx(xyz, abs=1e-9), i
            assert pile.specs[i].radius == pytest.approx(radii[i], abs=1e-12), i
        assert pile.free_logs() == [4, 5]
    finally:
        pile.close()


def test_support_layers_cut_cycles():
    # 2 rests on 1 and 1 on 2 (two contacts of one pair): the walk from 1 cuts the cycle at 1
    assert support_layers({1: {2}, 2: {1}, 3: set()}) == {1: 2, 2: 1, 3: 1}


def test_scene_examples():
    res = doctest.testmod(scene, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert res.failed == 0 and res.attempted >= 2


def test_heap_params_are_checked():
    d = SimParams().to_dict()
    d["pile"] = "stack"
    with pytest.raises(ParamsError, match=r"sim\.pile: 'stack' is not one of"):
        SimParams.from_dict(d)
    d = SimParams().to_dict()
    d["heap"]["logs_min"] = 30
    with pytest.raises(ParamsError, match=r"sim\.heap: heap: need 1 <= logs_min <= logs_max"):
        SimParams.from_dict(d)
