"""The recipes (recipes/*.txt: ``dvc exp run -S`` overrides, one per line) are valid params and each line matters."""

import re
from pathlib import Path

import pytest

from autograsp.config import load_params, to_dict
from conftest import REPO as ROOT

RECIPES = sorted((ROOT / "recipes").glob("*.txt"))


def read_recipe(path: Path) -> list[str]:
    """The overrides of a recipe file: its lines without comments and blank lines (the Makefile's reading)."""
    return [s for s in (ln.strip() for ln in path.read_text().splitlines()) if s and not s.startswith("#")]


def _get(d: dict, key: str):
    for k in key.split("."):
        d = d[k]
    return d


def test_every_supported_configuration_has_its_recipe():
    names = {p.stem for p in RECIPES}
    assert {
        "default",
        "mixed-real",
        "mixed",
        "heap",
        "sensor-tof",
        "sensor-normalised8",
        "grconv",
        "manual",
        "paper",
    } <= names
    assert read_recipe(ROOT / "recipes" / "default.txt") == []  # the default is params.yaml as it is


@pytest.mark.parametrize("path", RECIPES, ids=lambda p: p.name)
def test_recipe_lines_are_params_that_change_a_default(path):
    lines = read_recipe(path)
    assert lines or path.stem == "default", f"{path.name}: no override"
    for ln in lines:
        # the Makefile passes each line as one shell word in single quotes
        assert re.fullmatch(r"[a-z_.]+=[^\s']+", ln), f"{path.name}: {ln!r} is not block.key=value without spaces"
    keys = [ln.partition("=")[0] for ln in lines]
    assert len(keys) == len(set(keys)), f"{path.name}: a key set twice"
    default = to_dict(load_params(ROOT / "params.yaml"))
    p = to_dict(load_params(ROOT / "params.yaml", lines))  # raises ParamsError on an unknown key or a bad value
    for key in keys:
        assert _get(p, key) != _get(default, key), f"{path.name}: {key} sets params.yaml's default"


def test_mixed_recipe_is_the_measured_one():
    """The run docs/results.md reports as the cleared-frame recipe (``dr-tilt50-zoom-clr3-sK``)."""
    p = load_params(ROOT / "params.yaml", read_recipe(ROOT / "recipes" / "mixed-real.txt"))
    assert p.sim.objects == "mixed" and p.sim.domain.randomise and p.model.input == "rgh"
    assert p.augment.cleared_views == 300 and list(p.augment.zoom) == [0.5, 1.0]
    assert list(p.inference.view_scales) == [1.4, 1.0, 0.7, 0.5]
    assert p.inference.workspace == p.inference.covered_end == "support"


@pytest.mark.parametrize("path", RECIPES, ids=lambda p: p.name)
def test_make_recipe_runs_each_recipe_as_an_experiment_of_its_name(path):
    """``make recipe R=NAME`` (dry run): the recipe's lines as ``-S`` of one ``dvc exp run --temp -n NAME``, its
    reports saved and the table printed; the default is ``dvc repro``."""
    import shutil
    import subprocess

    if shutil.which("make") is None:
        pytest.skip("no make on this machine")
    got = subprocess.run(["make", "-n", "recipe", f"R={path.stem}"], cwd=ROOT, capture_output=True, text=True)
    assert got.returncode == 0, got.stderr
    cmds = [ln for ln in got.stdout.splitlines() if "dvc " in ln or "tools/results.py" in ln]
    if path.stem == "default":
        assert "dvc repro" in cmds[0]
    else:
        assert f"dvc exp run --temp -n {path.stem} " in cmds[0]
        assert re.findall(r"-S '([^']+)'", cmds[0]) == read_recipe(path)
        assert f"tools/results.py save {path.stem} {path.stem} {path.stem}" in cmds[1]
    assert cmds[-1].endswith("tools/results.py")


def test_an_unknown_recipe_is_refused_by_name():
    import shutil
    import subprocess

    if shutil.which("make") is None:
        pytest.skip("no make on this machine")
    got = subprocess.run(["make", "recipe", "R=no-such", "STAMP=Makefile"], cwd=ROOT, capture_output=True, text=True)
    assert got.returncode != 0 and "recipes/no-such.txt: no such recipe" in got.stdout + got.stderr
