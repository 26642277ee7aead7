"""dvc.yaml lists everything each stage reads: its code (imports walked transitively), its data files
(:mod:`autograsp.paths`), its params keys (attribute reads of the typed params in the stage script)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
import yaml

from autograsp import paths as P
from conftest import REPO

DVC = yaml.safe_load((REPO / "dvc.yaml").read_text())["stages"]
SRC = REPO / "src"
# methods of Params that read several blocks, and path constants that read a params key
PARAMS_METHODS = {"effective_model_train": ("model", "train", "profiles")}
PATH_PARAMS = {"RAW": "ingest.raw_dir", "RAW_SIM": "sim.out_dir"}


def module_file(name: str) -> Path | None:
    if not name.startswith("autograsp"):
        return None
    base = SRC / Path(*name.split("."))
    for cand in (base.with_suffix(".py"), base / "__init__.py"):
        if cand.is_file():
            return cand
    return None


def imported_files(script: Path) -> set[Path]:
    """Every autograsp source file (and stages/ helper) a stage script imports, transitively, including
    imports inside functions and each package's __init__.py."""
    seen: set[Path] = set()
    todo = [script]
    while todo:
        f = todo.pop()
        if f in seen:
            continue
        seen.add(f)
        for node in ast.walk(ast.parse(f.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                if node.level:
                    continue
                names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
                if node.module == "_common":
                    todo.append(REPO / "stages" / "_common.py")
            for n in names:
                parts = n.split(".")
                for i in range(1, len(parts) + 1):  # parent packages run their __init__
                    mf = module_file(".".join(parts[:i]))
                    if mf is not None:
                        todo.append(mf)
    return seen


def covered(f: Path, deps: list[str]) -> bool:
    rel = f.relative_to(REPO).as_posix()
    return any(rel == d or rel.startswith(d.rstrip("/") + "/") for d in deps)


@pytest.mark.parametrize("stage", sorted(DVC))
def test_stage_code_deps_cover_imports(stage):
    script = REPO / "stages" / f"{stage}.py"
    assert DVC[stage]["cmd"] == f"python stages/{stage}.py"
    deps = [str(d) for d in DVC[stage].get("deps", [])]
    missing = sorted(f.relative_to(REPO).as_posix() for f in imported_files(script) if not covered(f, deps))
    assert not missing, f"dvc.yaml stage {stage!r} does not list what it imports: {missing}"


@pytest.mark.parametrize("stage", sorted(DVC))
def test_stage_data_deps_and_outs_match_paths(stage):
    deps, outs = P.STAGE_IO[stage]
    d = DVC[stage]
    listed_deps = {str(x) for x in d.get("deps", []) if not str(x).startswith(("src/", "stages/"))}
    listed_outs = set()
    for kind in ("outs", "metrics", "plots"):
        for o in d.get(kind, []):
            listed_outs.add(next(iter(o)) if isinstance(o, dict) else str(o))
    assert listed_deps == set(deps), f"{stage}: dvc.yaml data deps {sorted(listed_deps)} vs paths.py {sorted(deps)}"
    assert listed_outs == set(outs), f"{stage}: dvc.yaml outs {sorted(listed_outs)} vs paths.py {sorted(outs)}"


def params_read(script: Path) -> set[str]:
    """Params keys a stage script reads from ``p = params()``: ``p.block.key`` -> block.key, a whole block
    passed on -> block; Params methods and path constants that read params count too."""
    tree = ast.parse(script.read_text())
    keys: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == "p":
            keys.update(PARAMS_METHODS.get(node.attr, (node.attr,)))
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Attribute) and \
                isinstance(node.value.value, ast.Name) and node.value.value.id == "p":
            keys.add(f"{node.value.attr}.{node.attr}")
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == "P" and \
                node.attr in PATH_PARAMS:
            keys.add(PATH_PARAMS[node.attr])
    # a block read as p.block.key is covered by listing block.key; drop the bare 'block' added by the walk
    blocks_with_keys = {k.split(".")[0] for k in keys if "." in k}
    return {k for k in keys if "." in k or k not in blocks_with_keys or _passed_whole(tree, k)}


def _passed_whole(tree, block: str) -> bool:
    """True when ``p.block`` is used other than as ``p.block.key`` (passed whole to a function)."""
    parents = {}
    for node in ast.walk(tree):
        for ch in ast.iter_child_nodes(node):
            parents[ch] = node
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and node.attr == block and isinstance(node.value, ast.Name) and \
                node.value.id == "p" and not isinstance(parents.get(node), ast.Attribute):
            return True
    return False


@pytest.mark.parametrize("stage", sorted(DVC))
def test_stage_params_listed(stage):
    listed = {str(k) for k in DVC[stage].get("params", [])}
    read = params_read(REPO / "stages" / f"{stage}.py")
    missing = sorted(k for k in read if k not in listed and k.split(".")[0] not in listed)
    assert not missing, f"dvc.yaml stage {stage!r} reads params it does not list: {missing}"
    extra = sorted(k for k in listed if k not in read and not any(r.startswith(k + ".") for r in read))
    assert not extra, f"dvc.yaml stage {stage!r} lists params it does not read: {extra}"


def test_the_walk_finds_a_transitive_import():
    # masks -> autograsp.label.batch -> autograsp.io.truth, autograsp.rect (through batch and schemas)
    files = {f.relative_to(REPO).as_posix() for f in imported_files(REPO / "stages" / "masks.py")}
    assert {"src/autograsp/io/truth.py", "src/autograsp/rect.py", "src/autograsp/config.py",
            "stages/_common.py", "src/autograsp/label/__init__.py"} <= files
