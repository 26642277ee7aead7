"""Score a trained detector again with other ``evaluate`` or ``inference`` params, without retraining: the evaluate stage's
own function on the workspace's test data, one table row per model.

A model is a checkpoint path, or the name of a DVC experiment (or a git revision) whose ``models/final.pt``
is read from the DVC cache through that experiment's dvc.lock. The workspace's test frames, truth and labels
are used, so an experiment's row is only its own when it was trained on the same data (the default data:
every ``train.*`` or ``model.*`` experiment; not a ``sim.*`` one). Nothing is written.

Usage: python tools/reevaluate.py MODEL... [block.key=value ...]
  e.g. python tools/reevaluate.py HEAD fit-s1 fit-s2 inference.covered_rise_m=0.01
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "tools"))


def cache_file(md5: str) -> Path:
    """The DVC cache's file of an output's md5 (a directory's ``.dir`` listing included)."""
    return ROOT / ".dvc" / "cache" / "files" / "md5" / md5[:2] / md5[2:]


def revision_outs(name: str) -> dict[str, str]:
    """{output path: md5} of the dvc.lock of a DVC experiment (by name) or git revision."""
    from exp_table import exp_refs

    ref = exp_refs().get(name, name)
    got = subprocess.run(["git", "show", f"{ref}:dvc.lock"], cwd=ROOT, capture_output=True, text=True)
    if got.returncode != 0:
        raise SystemExit(
            f"{name}: not a checkpoint file, a DVC experiment or a git revision with a dvc.lock ({got.stderr.strip()})"
        )
    lock = yaml.safe_load(got.stdout)
    return {out["path"]: out["md5"] for stage in lock["stages"].values() for out in stage.get("outs", [])}


def model_path(name: str) -> Path:
    """A checkpoint file, or ``models/final.pt`` of an experiment / git revision from the DVC cache."""
    p = Path(name)
    if p.is_file():
        return p
    outs = revision_outs(name)
    if "models/final.pt" not in outs:
        raise SystemExit(f"{name}: its dvc.lock has no models/final.pt")
    md5 = outs["models/final.pt"]
    f = cache_file(md5)
    if not f.is_file():
        raise SystemExit(f"{name}: models/final.pt ({md5}) is not in the DVC cache (dvc pull?)")
    return f


def run_settings(det, params, overrides):
    """How to run ``det``: its file's inference settings (``params.inference``, the run's own block, for a file
    written before models carried them), with the ``inference.key=value`` items of ``overrides`` laid over."""
    import yaml

    base = det.settings if det.settings_from_file else params.inference
    given = {}
    for item in overrides:
        key, _, value = item.partition("=")
        if key.startswith("inference."):
            given[key.split(".", 1)[1]] = yaml.safe_load(value)
    return base.overridden(**given)


def main(names, overrides) -> None:
    import torch

    from autograsp import paths as P
    from autograsp.augment import read_shards
    from autograsp.config import load_params
    from autograsp.evaluate import evaluate, kept_auto_rects
    from autograsp.io import schemas
    from autograsp.io.tables import read_table
    from autograsp.model.predict import Detector

    p = load_params(ROOT / "params.yaml", overrides)
    torch.set_num_threads(p.train.threads)
    test = read_shards(ROOT / P.AUGMENTED / "test")
    frames = read_table(ROOT / P.FRAMES, schemas.FRAMES)
    manual = read_table(ROOT / P.MANUAL, schemas.MANUAL)
    auto = kept_auto_rects(read_table(ROOT / P.GRASPS, schemas.GRASPS), read_table(ROOT / P.QA, schemas.QA))
    print(f"overrides: {' '.join(overrides) or 'none'}")
    print("| model | valid rate [95 % CI] | candidates | on covered logs | too small / too big | top-1 free |")
    print("|---|---|---|---|---|---|")
    for name in names:
        det = Detector.load(model_path(name))
        det.settings = run_settings(det, p, overrides)
        m, _, _ = evaluate(
            det,
            test,
            frames,
            manual,
            ROOT,
            p.evaluate,
            p.validity,
            p.train.labels,
            p.sim.jaw_width_m,
            p.sim.manual_open_factor,
            p.seed,
            auto=auto,
        )
        lo, hi = m["valid_rate_ci"] or (float("nan"), float("nan"))
        print(
            f"| {name} | {100 * m['valid_rate']:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}] | {m['n_candidates']} | "
            f"{100 * m['fail_log_covered']:.1f} % | {100 * m['fail_too_small']:.1f} / {100 * m['fail_too_big']:.1f} % | "
            f"{m['rect_top1_accuracy_free']:.2f} |",
            flush=True,
        )


if __name__ == "__main__":
    args = sys.argv[1:]
    if not [a for a in args if "=" not in a]:
        raise SystemExit(__doc__)
    main([a for a in args if "=" not in a], [a for a in args if "=" in a])
