"""The DVC remote: a local folder beside the clone by default, so ``dvc push`` / ``dvc pull`` need no set-up.

A tiny DVC project (two stages, a param, a few bytes of output) with the project's own ``.dvc/config`` is
reproduced and pushed from one clone; a fresh ``git clone`` beside it pulls, and there ``dvc status`` is
clean and ``dvc repro`` runs nothing (each stage command appends to a log outside both clones).
"""

from __future__ import annotations

import configparser
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DVC = Path(sys.executable).parent / "dvc"
REMOTE_NAME = "autograsp-dvc-remote"

STAGES = """\
stages:
  make:
    cmd: {py} make.py {log}
    deps: [make.py]
    params: [n]
    outs: [data/a.txt]
  count:
    cmd: {py} count.py {log}
    deps: [count.py, data/a.txt]
    outs: [data/b.json]
"""
MAKE = """import sys, yaml
open("data/a.txt", "w").write("x" * yaml.safe_load(open("params.yaml"))["n"])
open(sys.argv[1], "a").write("make\\n")
"""
COUNT = """import json, sys
json.dump({"len": len(open("data/a.txt").read())}, open("data/b.json", "w"))
open(sys.argv[1], "a").write("count\\n")
"""


def _config() -> configparser.ConfigParser:
    cp = configparser.ConfigParser()
    cp.read(REPO / ".dvc" / "config")
    return cp


def _run(cwd: Path, *args: str) -> str:
    env = {
        **os.environ,
        "DVC_NO_ANALYTICS": "1",
        "GIT_AUTHOR_NAME": "t",
        "GIT_AUTHOR_EMAIL": "t@example.com",
        "GIT_COMMITTER_NAME": "t",
        "GIT_COMMITTER_EMAIL": "t@example.com",
    }
    r = subprocess.run(list(args), cwd=cwd, env=env, text=True, capture_output=True, timeout=120)
    assert r.returncode == 0, f"{' '.join(args)} in {cwd}:\n{r.stdout}\n{r.stderr}"
    return r.stdout


def test_project_config_has_a_default_local_remote_outside_the_clone():
    cp = _config()
    assert cp["core"]["analytics"] == "false" and cp["core"]["check_update"] == "false"
    remote = cp["core"]["remote"]
    url = cp[f"'remote \"{remote}\"'"]["url"]
    assert "://" not in url and not os.path.isabs(url), url  # a folder, relative: every clone finds its own
    # DVC resolves a relative url against .dvc/; the folder sits beside the clone, not inside it
    where = (REPO / ".dvc" / url).resolve()
    assert where == REPO.parent / REMOTE_NAME


@pytest.mark.slow
def test_push_from_one_clone_and_pull_into_a_fresh_one(tmp_path):
    log = tmp_path / "runs.log"
    first = tmp_path / "first"
    first.mkdir()
    _run(first, "git", "init", "-q", "-b", "main")
    _run(first, str(DVC), "init", "-q")
    shutil.copyfile(REPO / ".dvc" / "config", first / ".dvc" / "config")  # the project's config as it is
    (first / "data").mkdir()
    (first / "params.yaml").write_text("n: 5\n")
    (first / "dvc.yaml").write_text(STAGES.format(py=sys.executable, log=log))
    (first / "make.py").write_text(MAKE)
    (first / "count.py").write_text(COUNT)
    _run(first, str(DVC), "repro")
    assert log.read_text() == "make\ncount\n"
    _run(
        first,
        "git",
        "add",
        ".dvc/config",
        ".dvcignore",
        ".dvc/.gitignore",
        "params.yaml",
        "dvc.yaml",
        "dvc.lock",
        "data/.gitignore",
        "make.py",
        "count.py",
    )
    _run(first, "git", "commit", "-q", "-m", "tiny pipeline")
    _run(first, str(DVC), "push", "-q")
    remote = tmp_path / REMOTE_NAME
    assert remote.is_dir() and sum(1 for p in remote.rglob("*") if p.is_file()) == 2  # a.txt and b.json

    fresh = tmp_path / "fresh"
    _run(tmp_path, "git", "clone", "-q", str(first), str(fresh))
    assert not (fresh / "data" / "b.json").exists()
    _run(fresh, str(DVC), "pull", "-q")
    assert (fresh / "data" / "a.txt").read_text() == "xxxxx"
    assert json.loads((fresh / "data" / "b.json").read_text()) == {"len": 5}
    assert json.loads(_run(fresh, str(DVC), "status", "--json")) == {}
    out = _run(fresh, str(DVC), "repro")
    assert "Running stage" not in out and log.read_text() == "make\ncount\n", out  # nothing reran
    assert _run(fresh, "git", "status", "--porcelain") == ""
