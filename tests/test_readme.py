"""The README stays a user's page: short, its results table generated, every file and target it names real."""

from __future__ import annotations

import re
import sys

from conftest import REPO as ROOT

sys.path.insert(0, str(ROOT / "tools"))
import results  # noqa: E402

README = (ROOT / "README.md").read_text()


def between_markers(text: str) -> str:
    return text.split(results.BEGIN, 1)[1].split(results.END, 1)[0].strip("\n") + "\n"


def test_the_readme_is_short_and_has_no_dates_or_machines():
    assert len(README.splitlines()) <= 250
    assert not re.search(r"\b20\d\d-\d\d-\d\d\b", README), "a date: dates go to docs/results.md's archive"
    assert not re.search(r"EPYC|Intel|VNNI|AVX", README), "a machine: machines go to docs/results.md's archive"


def test_the_results_tables_are_the_generated_one():
    want = results.table()
    assert between_markers(README) == want, "README.md: run python tools/results.py --write"
    assert between_markers((ROOT / "docs" / "results.md").read_text()) == want, (
        "docs/results.md: run python tools/results.py --write"
    )


def test_every_recipe_is_in_the_readme_and_every_named_file_and_target_exists():
    for recipe in (ROOT / "recipes").glob("*.txt"):
        assert f"`{recipe.stem}`" in README, f"recipes/{recipe.name} is not in the README's recipes table"
    for rel in set(re.findall(r"\b((?:bench|tools|docs|recipes|tests)/[\w./-]+\.(?:py|md|txt|png|jpg))", README)):
        assert (ROOT / rel).exists(), f"README names {rel}, which does not exist"
    targets = set(re.findall(r"^([\w-]+):", (ROOT / "Makefile").read_text(), re.M))
    for target in set(re.findall(r"`make ([\w-]+)", README)):
        assert target in targets, f"README names make {target}, which the Makefile lacks"


def test_a_row_says_dash_for_what_a_run_did_not_measure():
    line = results.row(
        "r",
        "`recipes/x.txt`",
        {
            "labels": None,
            "metrics": {"valid_rate": 0.5, "valid_rate_ci": [0.4, 0.6]},
            "trials": {"grasp_success_rate": None},
        },
    )
    assert line == "| r | `recipes/x.txt` | - | - | 50.0 % [40.0, 60.0] | - | - | - |"
