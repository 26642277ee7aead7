"""Print the README's bad-input table: run every case of tests/bad_inputs_cases.py (the cases the tests
assert) and report the message each one actually produced.

    .venv/bin/python tools/bad_inputs_table.py > /tmp/bad_inputs.md

Ingest cases damage ``raw/train/a`` of a small synthetic recording (``train/b`` and ``test/c`` stay clean and
are always processed); predict cases run ``autograsp predict f.png --model model.pt --depth d.png --camera
camera.json`` (or the arguments the case names) on a tiny untrained detector. Paths in the messages are
relative to the case's workspace.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))
sys.path.insert(0, str(REPO / "src"))

import bad_inputs_cases as C  # noqa: E402


def _cell(text: str) -> str:
    """One markdown table cell: no newlines, pipes escaped."""
    return " ".join(text.split()).replace("|", "\\|")


def rows() -> list[tuple[str, str, str]]:
    """(stage, input, what happens) per case, in registry order."""
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        models = tmp / "models"
        C.make_predict_workspace(models)
        for i, case in enumerate(C.CASES):
            ws = tmp / f"case{i:02d}"
            ws.mkdir()
            res = C.run_case(case, ws, models_from=models)
            out.append((case.stage, case.input, res.message))
    return out


def main() -> None:
    print("| stage | input | what happens |")
    print("|---|---|---|")
    for stage, what, msg in rows():
        print(f"| {stage} | {_cell(what)} | {_cell(msg)} |")


if __name__ == "__main__":
    main()
