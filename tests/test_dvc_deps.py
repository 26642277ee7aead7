"""dvc.yaml lists everything each stage reads: its code (imports walked transitively), its data files
(:mod:`autograsp.paths`), its params keys (attribute reads of the typed params in the stage script)."""

from __future__ import annotations

import ast
import functools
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
CONFIG = SRC / "autograsp" / "config"
# the whole params.yaml: imports every block's module to check it all (see its docstring for the dep rule)
ASSEMBLY = CONFIG / "params.py"


def module_file(name: str) -> Path | None:
    if not name.startswith("autograsp"):
        return None
    base = SRC / Path(*name.split("."))
    for cand in (base.with_suffix(".py"), base / "__init__.py"):
        if cand.is_file():
            return cand
    return None


@functools.cache
def lazy_exports(init: Path) -> dict[str, str]:
    """name -> submodule of a package whose __init__ re-exports lazily (a literal ``EXPORTS`` mapping of
    submodule -> names, resolved by its PEP 562 ``__getattr__``): ``from autograsp.config import SimParams``
    imports autograsp.config.sim and no other block's module."""
    for node in ast.parse(init.read_text()).body:
        if isinstance(node, ast.Assign) and [getattr(t, "id", None) for t in node.targets] == ["EXPORTS"]:
            return {n: mod for mod, names in ast.literal_eval(node.value).items() for n in names}
    return {}


@functools.cache
def _file_imports(f: Path) -> tuple[Path, ...]:
    """The files one file's imports run (parsed once per file: every stage's walk goes through the same)."""
    out: list[Path] = []
    for node in ast.walk(ast.parse(f.read_text())):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module:
            if node.level:
                continue
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            if node.module == "_common":
                out.append(REPO / "stages" / "_common.py")
            init = module_file(node.module)
            if init is not None and init.name == "__init__.py":
                lazy = lazy_exports(init)
                names += [f"{node.module}.{lazy[a.name]}" for a in node.names if a.name in lazy]
        for n in names:
            parts = n.split(".")
            for i in range(1, len(parts) + 1):  # parent packages run their __init__
                mf = module_file(".".join(parts[:i]))
                if mf is not None:
                    out.append(mf)
    return tuple(out)


def imported_files(script: Path, through_assembly: bool = False) -> set[Path]:
    """Every autograsp source file (and stages/ helper) a stage script imports, transitively, including
    imports inside functions and each package's __init__.py. The imports of :data:`ASSEMBLY` (every
    block's module, to check the whole params.yaml) are not followed unless ``through_assembly``:
    :func:`config_deps_needed` adds the modules of the blocks a stage reads instead."""
    seen: set[Path] = set()
    todo = [script]
    while todo:
        f = todo.pop()
        if f in seen:
            continue
        seen.add(f)
        if f != ASSEMBLY or through_assembly:
            todo.extend(_file_imports(f))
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
        if (
            isinstance(node, ast.Attribute)
            and isinstance(node.value, ast.Attribute)
            and isinstance(node.value.value, ast.Name)
            and node.value.value.id == "p"
        ):
            keys.add(f"{node.value.attr}.{node.attr}")
        if (
            isinstance(node, ast.Attribute)
            and isinstance(node.value, ast.Name)
            and node.value.id == "P"
            and node.attr in PATH_PARAMS
        ):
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
        if (
            isinstance(node, ast.Attribute)
            and node.attr == block
            and isinstance(node.value, ast.Name)
            and node.value.id == "p"
            and not isinstance(parents.get(node), ast.Attribute)
        ):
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
    # masks -> autograsp.label.batch -> autograsp.io.truth, autograsp.core.rect (through batch and schemas)
    files = {f.relative_to(REPO).as_posix() for f in imported_files(REPO / "stages" / "masks.py")}
    assert {
        "src/autograsp/io/truth.py",
        "src/autograsp/core/rect.py",
        "src/autograsp/config/label.py",
        "src/autograsp/config/__init__.py",
        "src/autograsp/config/params.py",
        "stages/_common.py",
        "src/autograsp/label/__init__.py",
    } <= files
    # the lazy re-export resolves to the block's module only; the assembly's imports are not followed
    assert "src/autograsp/config/trials.py" not in files
    assert "src/autograsp/config/trials.py" in {
        f.relative_to(REPO).as_posix() for f in imported_files(REPO / "stages" / "masks.py", through_assembly=True)
    }


# --- config deps follow the blocks a stage reads -----------------------------------------------------------


def block_module(key: str) -> Path:
    """The config module that defines a params key's top-level block (``sim.jaw_width_m`` -> config/sim.py;
    ``profiles`` -> where its default lives; ``seed`` -> the assembly)."""
    import dataclasses
    import sys
    import typing

    from autograsp.config import Params

    block = key.split(".")[0]
    f = {x.name: x for x in dataclasses.fields(Params)}[block]
    tp = typing.get_type_hints(Params)[block]
    if dataclasses.is_dataclass(tp):
        return Path(sys.modules[tp.__module__].__file__)
    if f.default_factory is not dataclasses.MISSING:
        return Path(sys.modules[f.default_factory.__module__].__file__)
    return ASSEMBLY


def config_deps_needed(stage: str) -> set[str]:
    """The config modules a stage must list: those its code imports (not through the assembly), and those
    of the blocks in its ``params:`` with what they import."""
    script = REPO / "stages" / f"{stage}.py"
    files = imported_files(script)
    for key in DVC[stage].get("params", []):
        files |= imported_files(block_module(str(key)))
    return {f.relative_to(REPO).as_posix() for f in files if CONFIG in f.parents}


def config_deps_listed(stage: str) -> set[str]:
    out = set()
    for d in map(str, DVC[stage].get("deps", [])):
        p = REPO / d
        if p == CONFIG or CONFIG in p.parents:
            out |= {f.relative_to(REPO).as_posix() for f in ([p] if p.is_file() else p.rglob("*.py"))}
    return out


@pytest.mark.parametrize("stage", sorted(DVC))
def test_stage_config_deps_are_the_blocks_it_reads(stage):
    needed, listed = config_deps_needed(stage), config_deps_listed(stage)
    assert listed == needed, (
        f"dvc.yaml stage {stage!r}: config modules missing {sorted(needed - listed)}, "
        f"not read {sorted(listed - needed)}"
    )


def stages_listing(module: str) -> set[str]:
    return {s for s in DVC if f"src/autograsp/config/{module}.py" in config_deps_listed(s)}


def test_a_new_key_makes_only_the_stages_reading_its_block_stale():
    # a changed code dep makes a stage stale: these are the stages a new key in each module reruns
    assert stages_listing("sim") == {"simulate", "evaluate"}  # evaluate reads sim.jaw_width_m
    assert stages_listing("trials") == {"trials"}
    assert stages_listing("finetune") == {"finetune", "evaluate"}  # evaluate reads finetune.frames
    assert stages_listing("qa") == {"qa"}
    assert stages_listing("evaluate") == {"evaluate"}
    assert stages_listing("ingest") == {"ingest"}
    assert stages_listing("label") == {"masks", "grasps", "qa"}
    assert stages_listing("sensor") == {"simulate", "evaluate", "trials"}  # trials: sim.rebuild runs sim.record
    # every stage checks the whole file, so the core and the assembly are everyone's
    assert stages_listing("core") == stages_listing("params") == set(DVC)


def test_the_rule_can_fail():
    # a stage that reads a block without listing its module is caught, and so is one listing too much
    stage = dict(DVC["train"])
    DVC["train"] = {**stage, "params": [*stage["params"], "trials"]}
    try:
        assert "src/autograsp/config/trials.py" in config_deps_needed("train") - config_deps_listed("train")
    finally:
        DVC["train"] = stage
    assert "src/autograsp/config/trials.py" not in config_deps_needed("train")


@pytest.mark.slow
def test_dvc_itself_reruns_only_the_readers_of_a_new_sim_key(tmp_path, monkeypatch):
    """In a copy of the code and params with dvc.yaml's stages (code deps and params only, ``cmd: true``),
    committed, then a key added to config/sim.py: `dvc status` names simulate and evaluate, nothing else
    (what the last wave's ``sim.manual_logs`` would have rerun)."""
    import shutil

    from dvc.repo import Repo

    shutil.copytree(SRC, tmp_path / "src", ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
    shutil.copytree(REPO / "stages", tmp_path / "stages", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(REPO / "params.yaml", tmp_path)
    stages = {
        n: {
            "cmd": "true",
            "deps": [d for d in map(str, st["deps"]) if d.startswith(("src/", "stages/"))],
            "params": st.get("params", []),
        }
        for n, st in DVC.items()
    }
    (tmp_path / "dvc.yaml").write_text(yaml.safe_dump({"stages": stages}))
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("DVC_NO_ANALYTICS", "1")
    repo = Repo.init(str(tmp_path), no_scm=True)
    repo.commit(force=True)
    assert repo.status() == {}
    sim = tmp_path / "src" / "autograsp" / "config" / "sim.py"
    text = sim.read_text()
    assert '    BLOCK = "sim"\n' in text
    sim.write_text(text.replace('    BLOCK = "sim"\n', '    BLOCK = "sim"\n    new_key: int = 0\n'))
    assert set(repo.status()) == {"simulate", "evaluate"}


@pytest.mark.slow  # imports DVC (a second or two)
def test_bytecode_caches_are_not_code_deps(tmp_path):
    # Python writes __pycache__/*.pyc beside the code it runs (unless PYTHONDONTWRITEBYTECODE): DVC must not
    # hash them into a stage's code deps, or every run of anything makes every stage stale
    from dvc.ignore import DvcIgnoreFilter
    from dvc.fs import LocalFileSystem

    fs = LocalFileSystem()
    ignore = DvcIgnoreFilter(fs, str(REPO))
    pyc = REPO / "src" / "autograsp" / "io" / "__pycache__" / "camera.cpython-311.pyc"
    assert ignore.is_ignored_dir(str(pyc.parent))
    assert ignore.is_ignored_file(str(REPO / "src" / "autograsp" / "stray.pyc"))
    assert not ignore.is_ignored_file(str(REPO / "src" / "autograsp" / "io" / "camera.py"))
