"""tools/rescore.py's overrides: only the re-scored stages' blocks, keys of today's params.yaml, an
experiment's params.yaml that predates a key."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
from rescore import set_key  # noqa: E402

TODAY = {
    "evaluate": {"view_scales": [1.0], "covered_end": "fall"},
    "trials": {"gripper": {"max_opening_m": 0.085}},
    "train": {"seed": 0},
}


def test_an_override_sets_a_value_that_the_experiment_predates_and_a_nested_one():
    old = {"evaluate": {"view_scales": [1.0]}, "trials": {"gripper": {"max_opening_m": 0.085}}, "train": {"seed": 2}}
    set_key(old, TODAY, "evaluate.covered_end", "support")
    set_key(old, TODAY, "evaluate.view_scales", "[1.0, 0.7, 0.5, 0.35]")
    set_key(old, TODAY, "trials.gripper.max_opening_m", "0.1")
    assert old == {
        "evaluate": {"view_scales": [1.0, 0.7, 0.5, 0.35], "covered_end": "support"},
        "trials": {"gripper": {"max_opening_m": 0.1}},
        "train": {"seed": 2},
    }


def test_an_override_of_the_data_or_the_weights_or_of_no_key_is_refused():
    old = {"evaluate": {}, "train": {"seed": 2}}
    with pytest.raises(SystemExit, match="train.seed: only inference"):
        set_key(old, TODAY, "train.seed", "1")
    with pytest.raises(SystemExit, match="no such key"):
        set_key(old, TODAY, "evaluate.covered_ends", "support")
    with pytest.raises(SystemExit, match="no block 'grip'"):
        set_key(old, TODAY, "trials.grip.max_opening_m", "0.1")
    assert old == {"evaluate": {}, "train": {"seed": 2}}
