"""Tables of DVC experiments for the README (issue 10): headline rows over seeds, the ablation, the
fine-tune curve. Reads each experiment's committed reports straight from git (``refs/exps/...``), so it
needs no DVC call and sees every experiment of every baseline commit.

Usage:
  python tools/exp_table.py rows NAME...                 one row per experiment (HEAD = the workspace's commit)
  python tools/exp_table.py table1 NAME...               the same with the family, which manual labels and the trials
  python tools/exp_table.py seeds LABEL=NAME,NAME,... ... mean and spread of the valid rate over seeds
  python tools/exp_table.py finetune N=NAME ... [--auto NAME] [--manual NAME]
        -> reports/plots/finetune_curve.csv and reports/figures/finetune_curve.png (N = -1: all frames)
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))


def _git(*args) -> str:
    return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, check=True).stdout


def exp_refs() -> dict[str, str]:
    """{experiment name: ref}; the newest of a name wins. ``HEAD`` is the current commit; any other git
    revision (a commit of main) is accepted too by :func:`read`."""
    out = {"HEAD": "HEAD"}
    rows = _git("for-each-ref", "--sort=committerdate", "--format=%(refname)", "refs/exps", "refs/rescore").split()
    for ref in rows:
        name = ref.rsplit("/", 1)[-1]
        if not any(f"/{x}/" in ref for x in ("exec", "celery", "apply", "temp")):
            out[name] = ref
    return out


def read(name: str, refs: dict, rel: str = "reports/metrics.json"):
    if name not in refs:  # a git revision: a commit of main whose reports are those of its default run
        rev = subprocess.run(
            ["git", "rev-parse", "--verify", "--quiet", f"{name}^{{commit}}"], cwd=ROOT, capture_output=True, text=True
        ).stdout.strip()
        if rev:
            refs[name] = rev
    if name not in refs:
        raise SystemExit(f"no experiment named {name!r} (have: {', '.join(sorted(refs))})")
    text = _git("show", f"{refs[name]}:{rel}")
    return yaml.safe_load(text) if rel.endswith(".yaml") else json.loads(text)


def trials(name: str, refs: dict) -> dict:
    """The experiment's ``reports/trials.json``, {} where it has none (an older experiment)."""
    try:
        return read(name, refs, "reports/trials.json")
    except subprocess.CalledProcessError:
        return {}


def row(name: str, refs: dict) -> dict:
    m, p = read(name, refs), read(name, refs, "params.yaml")
    t = trials(name, refs)
    m = {k: np.nan if v is None else v for k, v in m.items()}  # null: no candidate above the threshold
    lo, hi = m["valid_rate_ci"] if isinstance(m.get("valid_rate_ci"), list) else (np.nan, np.nan)
    return dict(
        name=name,
        labels=m.get("label_source", p["train"]["labels"]),
        seed=p["train"].get("seed", 0),
        ablate=p["grasps"].get("ablate", "none"),
        pile=p["sim"].get("pile", "scatter"),
        input=p["model"].get("input", "rgb"),
        finetune=p.get("finetune", {}).get("frames", 0),
        valid_rate=m["valid_rate"],
        ci_low=lo,
        ci_high=hi,
        n_candidates=m["n_candidates"],
        n_test_images=m["n_test_images"],
        top1_free=m.get("rect_top1_accuracy_free", np.nan),
        covered=m.get("fail_log_covered", np.nan),
        too_small=m.get("fail_too_small", np.nan),
        too_big=m.get("fail_too_big", np.nan),
        family=p["model"].get("family", "frcnn"),
        manual=p["sim"].get("manual_logs", "next") if m.get("label_source") == "manual" else "",
        trial=t.get("grasp_success_rate", np.nan),
        trial_ci=t.get("grasp_success_rate_ci") or [np.nan] * 2,
        clearance=t.get("clearance_rate", np.nan),
        clearance_ci=t.get("clearance_rate_ci") or [np.nan] * 2,
    )


def cmd_rows(names):
    refs = exp_refs()
    print(
        "| experiment | input | labels | seed | ablate | pile | valid rate [95 % CI] | candidates | test frames | "
        "top-1 free | on covered logs | too small / too big |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for n in names:
        r = row(n, refs)
        print(
            f"| {n} | {r['input']} | {r['labels']} | {r['seed']} | {r['ablate']} | {r['pile']} | {100 * r['valid_rate']:.1f} % "
            f"[{100 * r['ci_low']:.1f}, {100 * r['ci_high']:.1f}] | {r['n_candidates']} | {r['n_test_images']} | "
            f"{r['top1_free']:.2f} | {100 * r['covered']:.1f} % | {100 * r['too_small']:.1f} / "
            f"{100 * r['too_big']:.1f} % |"
        )


def cmd_table1(names):
    """Table 1 rows with the family, which manual labels (next log / every free log) and the grasp trials."""
    refs = exp_refs()
    print(
        "| experiment | family | labels | seed | valid rate [95 % CI] | candidates | on covered logs | top-1 free | "
        "trial top-1 success [95 % CI] | clearance [95 % CI] |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for n in names:
        r = row(n, refs)
        lab = r["labels"] + (f" ({r['manual']})" if r["manual"] else "")
        print(
            f"| {n} | {r['family']} | {lab} | {r['seed']} | {100 * r['valid_rate']:.1f} % "
            f"[{100 * r['ci_low']:.1f}, {100 * r['ci_high']:.1f}] | {r['n_candidates']} | {100 * r['covered']:.1f} % | "
            f"{r['top1_free']:.2f} | {100 * r['trial']:.1f} % [{100 * r['trial_ci'][0]:.1f}, {100 * r['trial_ci'][1]:.1f}] | "
            f"{r['clearance']:.2f} [{r['clearance_ci'][0]:.2f}, {r['clearance_ci'][1]:.2f}] |"
        )


def cmd_seeds(groups):
    refs = exp_refs()
    print("| row | seeds | valid rate, mean ± sd (min – max) | each seed | top-1 free, mean | top-1 lifts, mean ± sd |")
    print("|---|---|---|---|---|---|")
    for g in groups:
        label, names = g.rsplit("=", 1)
        rs = [row(n, refs) for n in names.split(",")]
        v = np.array([r["valid_rate"] for r in rs]) * 100
        each = ", ".join(f"{x:.1f}" for x in v)
        print(
            f"| {label} | {len(rs)} | {v.mean():.1f} ± {v.std(ddof=1) if len(v) > 1 else 0:.1f} "
            f"({v.min():.1f} – {v.max():.1f}) | {each} | {np.mean([r['top1_free'] for r in rs]):.2f} | "
            f"{lifts(rs)} |"
        )


def lifts(rs) -> str:
    """The trials' top-1 lift rate over the rows, mean ± sd, percent; '-' where a row has no trials."""
    t = [r.get("trial") for r in rs]
    if any(x is None or x != x for x in t):
        return "-"
    t = np.array(t, float) * 100
    return f"{t.mean():.1f} ± {t.std(ddof=1) if len(t) > 1 else 0:.1f}"


def cmd_finetune(args):
    from autograsp.report.plots import finetune_curve_figure

    refs = exp_refs()
    auto = manual = None
    pts = []
    it = iter(args)
    for a in it:
        if a == "--auto":
            auto = row(next(it), refs)["valid_rate"]
        elif a == "--manual":
            manual = row(next(it), refs)["valid_rate"]
        else:
            n, name = a.split("=", 1)
            r = row(name, refs)
            used = n
            if int(n) != 0:
                used = read(name, refs, "reports/finetune.json")["frames"]
            pts.append(
                dict(
                    frames=int(n),
                    frames_used=int(used),
                    experiment=name,
                    valid_rate=r["valid_rate"],
                    ci_low=r["ci_low"],
                    ci_high=r["ci_high"],
                    n_candidates=r["n_candidates"],
                )
            )
    curve = pd.DataFrame(pts).sort_values("frames_used")
    out = ROOT / "reports/plots/finetune_curve.csv"
    out.parent.mkdir(parents=True, exist_ok=True)
    curve.to_csv(out, index=False, float_format="%.6g")
    finetune_curve_figure(ROOT / "reports/figures/finetune_curve.png", curve, auto, manual)
    print(curve.to_string(index=False))


if __name__ == "__main__":
    if len(sys.argv) < 2 or sys.argv[1] not in ("rows", "table1", "seeds", "finetune"):
        raise SystemExit(__doc__)
    {"rows": cmd_rows, "table1": cmd_table1, "seeds": cmd_seeds, "finetune": cmd_finetune}[sys.argv[1]](sys.argv[2:])
