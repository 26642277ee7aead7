"""Score a DVC experiment again with other ``evaluate`` / ``trials`` params and today's code, on that
experiment's own data and weights, without retraining it.

``dvc exp run`` reruns the train stage of every experiment (its reports are ``cache: false`` outputs, so
the run-cache cannot restore it): re-scoring a run at another robot-time setting would cost its training
again, about 10 minutes a run here, for the same weights. This tool instead makes a scratch clone of the
repository at HEAD (today's committed code), puts in the experiment's ``params.yaml``, ``dvc.lock`` and git-tracked
reports, checks out the experiment's data and models from this repository's DVC cache, applies the
overrides, and runs ``dvc repro --force --single-item`` of the stages named (default: finetune, evaluate, trials).
The result is committed in the clone and fetched here as ``refs/rescore/NEW``, so that
``python tools/exp_table.py rows NEW`` and ``git show refs/rescore/NEW:reports/trials.json`` read it like an
experiment. The clone is removed afterwards (``--keep`` leaves it).

Usage: python tools/rescore.py EXPERIMENT NEW [block.key=value ...] [--stages finetune,evaluate,trials] [--keep]
  e.g. python tools/rescore.py mixed-real mixed-real-ms "inference.view_scales=[1.0,0.6]"

A stage's upstream is not rerun: overrides of other blocks (``sim.*``, ``train.*``) are refused, since the
data and weights would no longer be theirs.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

RESCORABLE = ("inference", "evaluate", "trials")  # the blocks read by the stages re-run (finetune stamps the
# inference block into models/final.pt; with finetune.frames 0 that is a copy), and by nothing upstream of them


def run(cmd, cwd) -> str:
    got = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    if got.returncode != 0:
        raise SystemExit(f"{' '.join(map(str, cmd))} (in {cwd}) failed:\n{got.stdout[-2000:]}\n{got.stderr[-4000:]}")
    return got.stdout


def set_key(params: dict, today: dict, dotted: str, text: str) -> None:
    """``params[a][b]... = yaml value of text`` for ``dotted`` = ``a.b...``. The key must be one of today's
    params.yaml (``today``); the experiment's may predate it (a new key: its default until now)."""
    keys = dotted.split(".")
    if keys[0] not in RESCORABLE:
        raise SystemExit(
            f"{dotted}: only {', '.join(b + '.*' for b in RESCORABLE)} can be re-scored (the rest "
            "changes the data or the weights: run it with dvc exp run)"
        )
    ref = today
    for k in keys[:-1]:
        if not isinstance(ref.get(k), dict):
            raise SystemExit(f"{dotted}: params.yaml has no block {k!r} there")
        ref = ref[k]
    if keys[-1] not in ref:
        raise SystemExit(f"{dotted}: today's params.yaml has no such key")
    node = params
    for k in keys[:-1]:  # checked above: nothing is made before the key is known
        node = node.setdefault(k, {})
    node[keys[-1]] = yaml.safe_load(text)


def main(argv) -> int:
    keep = "--keep" in argv
    argv = [a for a in argv if a != "--keep"]
    stages = ["finetune", "evaluate", "trials"]
    if "--stages" in argv:
        i = argv.index("--stages")
        stages = argv[i + 1].split(",")
        del argv[i : i + 2]
    if len(argv) < 2 or any("=" in a for a in argv[:2]):
        print(__doc__)
        return 2
    name, new, overrides = argv[0], argv[1], argv[2:]
    from exp_table import exp_refs

    ref = exp_refs().get(name, name)
    run(["git", "rev-parse", "--verify", f"{ref}^{{commit}}"], ROOT)
    work = Path(tempfile.mkdtemp(prefix=f"rescore-{new}-"))
    try:
        run(["git", "clone", "-q", str(ROOT), str(work)], ROOT)
        run(["git", "fetch", "-q", str(ROOT), f"{ref}:refs/heads/rescored"], work)
        tracked = run(["git", "ls-tree", "-r", "--name-only", "rescored", "--", "reports"], work).split()
        run(["git", "checkout", "rescored", "--", "params.yaml", "dvc.lock", *tracked], work)
        dvc = [sys.executable, "-m", "dvc"]
        run([*dvc, "config", "--local", "cache.dir", str(ROOT / ".dvc" / "cache")], work)
        run([*dvc, "checkout", "-q"], work)
        params = yaml.safe_load((work / "params.yaml").read_text())
        today = yaml.safe_load((ROOT / "params.yaml").read_text())
        for o in overrides:
            if "=" not in o:
                raise SystemExit(f"{o}: expected block.key=value")
            set_key(params, today, *o.split("=", 1))
        (work / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
        print(
            f"{name} ({ref}) -> {new}: {' '.join(overrides) or 'no override'}; dvc repro -f -s {' '.join(stages)}",
            flush=True,
        )
        subprocess.run([*dvc, "repro", "-f", "-s", *stages], cwd=work, check=True)
        run(["git", "add", "-A", "params.yaml", "dvc.lock", "reports"], work)
        run(
            [
                "git",
                "-c",
                "user.name=rescore",
                "-c",
                "user.email=rescore@localhost",
                "commit",
                "-q",
                "-m",
                f"rescore {name} as {new}: {' '.join(overrides)}",
            ],
            work,
        )
        run(["git", "fetch", "-q", str(work), f"+HEAD:refs/rescore/{new}"], ROOT)
        print(f"refs/rescore/{new}: python tools/exp_table.py rows {new}")
    finally:
        if keep:
            print(f"kept {work}")
        else:
            shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
