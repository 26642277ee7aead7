"""The results table: one row per run, read from the run's own reports; the README's and docs/results.md's table.

Rows: the default run (``reports/`` of this checkout: ``dvc repro``) and every saved run in ``docs/results/NAME/``
(a recipe's run: ``make recipe R=NAME`` saves it; ``run.yaml`` names the recipe and its extra overrides).
Columns: labels (valid share of the QA-kept auto labels, QA's fault recall and false rejects: reports/labels.json),
the detector on the test frames (valid share of its grasps with the 95 % interval, top-1 on a free object:
reports/metrics.json) and the simulated grasp trials (top-1 lifts with the interval, piles cleared:
reports/trials.json). A value the run did not measure is ``-``.

Usage:
  python tools/results.py               print the table (markdown)
  python tools/results.py --write       and write it between the ``<!-- results:begin -->`` / ``<!-- results:end
                                        -->`` markers of README.md and docs/results.md (tests check they agree)
  python tools/results.py save NAME RECIPE [REV] [OVERRIDE ...]
                                        copy a DVC experiment's reports (git ``refs/exps``, or the workspace with
                                        REV ``workspace``) into docs/results/NAME/ with a run.yaml
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
RUNS = ROOT / "docs" / "results"
REPORTS = {"labels": "reports/labels.json", "metrics": "reports/metrics.json", "trials": "reports/trials.json"}
BEGIN, END = "<!-- results:begin -->", "<!-- results:end -->"
HEADER = (
    "| run | recipe | auto labels valid | QA fault recall / false rejects | detector: valid grasps [95 % CI] "
    "| top-1 on a free object | grasp trials: top-1 lifts [95 % CI] | clearing: objects removed |"
)


def _pct(v, ci=None) -> str:
    if v is None:
        return "-"
    text = f"{100 * v:.1f} %"
    if ci:
        text += f" [{100 * ci[0]:.1f}, {100 * ci[1]:.1f}]"
    return text


def _num(v) -> str:
    return "-" if v is None else f"{v:.2f}"


def row(name: str, recipe: str, reports: dict) -> str:
    """One table row from a run's reports (``{"labels": dict | None, "metrics": ..., "trials": ...}``)."""
    lab, met, tri = (reports.get(k) or {} for k in ("labels", "metrics", "trials"))
    qa = (
        "-"
        if lab.get("qa_fault_recall") is None
        else f"{_pct(lab['qa_fault_recall'])} / {_pct(lab.get('qa_false_reject_rate'))}"
    )
    return (
        f"| {name} | {recipe} | {_pct(lab.get('label_valid_rate'))} | {qa} "
        f"| {_pct(met.get('valid_rate'), met.get('valid_rate_ci'))} | {_num(met.get('rect_top1_accuracy_free'))} "
        f"| {_pct(tri.get('grasp_success_rate'), tri.get('grasp_success_rate_ci'))} "
        f"| {_pct(tri.get('clearance_rate'))} |"
    )


def _read(path: Path):
    return json.loads(path.read_text()) if path.is_file() else None


def runs() -> list[tuple[str, str, dict]]:
    """(name, recipe, reports) of the default run and of each saved run, the default first."""
    out = [("default", "`recipes/default.txt`", {k: _read(ROOT / rel) for k, rel in REPORTS.items()})]
    for d in sorted(p for p in RUNS.iterdir() if (p / "run.yaml").is_file()) if RUNS.is_dir() else []:
        meta = yaml.safe_load((d / "run.yaml").read_text())
        extra = " ".join(f"`{o}`" for o in meta.get("overrides", []))
        recipe = f"`recipes/{meta['recipe']}.txt`" + (f" {extra}" if extra else "")
        out.append((d.name, recipe, {k: _read(d / f"{k}.json") for k in REPORTS}))
    return out


def table() -> str:
    lines = [HEADER, "|" + "---|" * (HEADER.count("|") - 1)]
    lines += [row(*r) for r in runs()]
    return "\n".join(lines) + "\n"


def replace_between(text: str, body: str, where: str) -> str:
    """``text`` with what lies between the markers replaced by ``body``; SystemExit naming ``where`` without them."""
    if BEGIN not in text or END not in text:
        raise SystemExit(f"{where}: no {BEGIN} ... {END} markers")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    return f"{head}{BEGIN}\n{body}{END}{tail}"


def _ref(rev: str) -> str:
    """A git revision, or a DVC experiment's name -> its newest ``refs/exps/...`` ref."""
    refs = subprocess.run(
        ["git", "for-each-ref", "--sort=committerdate", "--format=%(refname)", "refs/exps"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    ).stdout.split()
    named = [r for r in refs if r.rsplit("/", 1)[-1] == rev]
    return named[-1] if named else rev


def save(name: str, recipe: str, rev: str = "workspace", overrides=()) -> Path:
    """Copy a run's reports into docs/results/NAME/ (from the workspace, or a git revision / experiment ref)."""
    if not (ROOT / "recipes" / f"{recipe}.txt").is_file():
        raise SystemExit(f"recipes/{recipe}.txt: no such recipe")
    out = RUNS / name
    out.mkdir(parents=True, exist_ok=True)
    for key, rel in REPORTS.items():
        if rev == "workspace":
            text = (ROOT / rel).read_text() if (ROOT / rel).is_file() else None
        else:
            got = subprocess.run(["git", "show", f"{_ref(rev)}:{rel}"], cwd=ROOT, capture_output=True, text=True)
            text = got.stdout if got.returncode == 0 else None
        if text is not None:
            (out / f"{key}.json").write_text(text)
    meta = {"recipe": recipe, "overrides": list(overrides), "source": rev}
    (out / "run.yaml").write_text(yaml.safe_dump(meta, sort_keys=False))
    return out


def main(argv) -> None:
    if argv[:1] == ["save"]:
        if len(argv) < 3:
            raise SystemExit(__doc__)
        name, recipe, *rest = argv[1:]
        rev = rest[0] if rest and "=" not in rest[0] else "workspace"
        print(f"wrote {save(name, recipe, rev, [o for o in rest if '=' in o])}")
        return
    body = table()
    print(body, end="")
    if "--write" in argv:
        for rel in ("README.md", "docs/results.md"):
            path = ROOT / rel
            path.write_text(replace_between(path.read_text(), body, rel))
            print(f"wrote the table into {rel}")


if __name__ == "__main__":
    main(sys.argv[1:])
