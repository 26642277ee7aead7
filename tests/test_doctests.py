"""The documentation runs and cannot drift: the modules' doctests pass, and the generated parts of
``docs/design.md`` (the stage table, the table schemas, the params blocks, the module map) equal what the
code says.

A generated part sits between ``<!-- generated: NAME -->`` and ``<!-- end: NAME -->``. After changing
``autograsp.paths``, ``autograsp.io.schemas``, ``autograsp.config``, dvc.yaml or adding a module, rewrite
them with ``.venv/bin/python tests/test_doctests.py --write`` (only the generated parts change).
"""

from __future__ import annotations

import ast
import dataclasses
import doctest
import importlib
import os
import re
import sys
import tempfile
import typing
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
DOC = REPO / "docs" / "design.md"
SRC = REPO / "src" / "autograsp"
FLAGS = doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS

# modules whose examples must exist (attempted > 0) and pass; the others must pass when they have some
WITH_EXAMPLES = [
    "autograsp.core.rect",
    "autograsp.core.keys",
    "autograsp.judge.validity",
    "autograsp.label.diff",
    "autograsp.label.refine",
    "autograsp.label.spine",
    "autograsp.label.proposals",
]
MAY_HAVE_EXAMPLES = [
    "autograsp.io.rejects",
    "autograsp.config",
    "autograsp.qa",
    "autograsp.label.batch",
    "autograsp.io.schemas",
    "autograsp.paths",
    "autograsp.label.propagate",
    "autograsp.judge.shapes",
    "autograsp.judge.reference",
]


# --- doctests -------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", WITH_EXAMPLES + MAY_HAVE_EXAMPLES)
def test_doctests_pass(name):
    mod = importlib.import_module(name)
    res = doctest.testmod(mod, optionflags=FLAGS, report=True, verbose=False)
    assert res.failed == 0, f"{name}: {res.failed} of {res.attempted} doctest examples failed (output above)"
    if name in WITH_EXAMPLES:
        assert res.attempted > 0, f"{name}: no doctest examples found"


def test_a_wrong_example_fails():
    # the runner used above does catch a wrong expected output (so a passing run means something)
    import types

    m = types.ModuleType("fake_doc_module")
    m.__doc__ = ">>> 1 + 1\n3\n"
    res = doctest.testmod(m, optionflags=FLAGS, report=False)
    assert (res.failed, res.attempted) == (1, 1)


# --- generated parts of docs/design.md ------------------------------------------------------------------


def _code(s: str) -> str:
    return f"`{s}`"


def gen_stages() -> str:
    """The stage table from ``autograsp.paths.STAGE_IO`` and dvc.yaml's params."""
    from autograsp import paths as P

    dvc = yaml.safe_load((REPO / "dvc.yaml").read_text())["stages"]
    rows = ["| stage | reads (data) | writes | params |", "|---|---|---|---|"]
    for stage, (deps, outs) in P.STAGE_IO.items():
        params = dvc[stage].get("params", [])
        rows.append(
            f"| {stage} | {', '.join(map(_code, deps)) or '—'} | {', '.join(map(_code, outs))} | "
            f"{', '.join(_code(str(k)) for k in params) or '—'} |"
        )
    return "\n".join(rows)


def _schema_comments() -> dict[str, str]:
    """NAME -> the ``#:`` comment above ``NAME: Schema = ...`` in io/schemas.py."""
    lines = (SRC / "io" / "schemas.py").read_text().splitlines()
    out = {}
    for i, line in enumerate(lines):
        m = re.match(r"^([A-Z][A-Z0-9_]*): Schema = ", line)
        if m:
            j, doc = i - 1, []
            while j >= 0 and lines[j].startswith("#:"):
                doc.insert(0, lines[j][2:].strip())
                j -= 1
            out[m.group(1)] = " ".join(doc)
    return out


def gen_tables() -> str:
    """Every table schema of ``autograsp.io.schemas``, rendered by ``schemas.markdown``."""
    from autograsp.io import schemas

    parts = []
    for name, comment in _schema_comments().items():
        # a '|' inside a meaning ("train | test") would split the markdown cell
        schema = {c: (k, m.replace("|", "\\|")) for c, (k, m) in getattr(schemas, name).items()}
        parts.append(f"**`schemas.{name}`** — {comment}\n\n{schemas.markdown(schema)}")
    return "\n\n".join(parts)


def _type_name(tp) -> str:
    origin = typing.get_origin(tp)
    if origin is typing.Literal:
        return " \\| ".join(map(str, typing.get_args(tp)))
    if dataclasses.is_dataclass(tp):
        return tp.__name__
    s = getattr(tp, "__name__", None) if origin is None else None
    return s or str(tp).replace("typing.", "")


def gen_params() -> str:
    """The params blocks from ``autograsp.config.Params``: dataclass, keys with types and defaults, stages."""
    from autograsp import config as C

    dvc = yaml.safe_load((REPO / "dvc.yaml").read_text())["stages"]
    hints = typing.get_type_hints(C.Params)
    rows = ["| block | dataclass | keys (type = default) | listed by stages |", "|---|---|---|---|"]
    for f in dataclasses.fields(C.Params):
        tp = hints[f.name]
        users = [
            s
            for s, d in dvc.items()
            if any(str(k) == f.name or str(k).startswith(f.name + ".") for k in d.get("params", []))
        ]
        if dataclasses.is_dataclass(tp):
            sub = typing.get_type_hints(tp)
            keys = []
            for g in dataclasses.fields(tp):
                if dataclasses.is_dataclass(sub[g.name]):
                    keys.append(f"`{g.name}.*` ({sub[g.name].__name__})")
                else:
                    keys.append(f"`{g.name}`: {_type_name(sub[g.name])} = {getattr(tp(), g.name)!r}")
            rows.append(f"| `{f.name}` | `{tp.__name__}` | {'; '.join(keys)} | {', '.join(users) or '—'} |")
        else:
            default = getattr(C.Params(), f.name)
            shown = ", ".join(default) if isinstance(default, dict) else repr(default)
            rows.append(f"| `{f.name}` | — | {_type_name(tp)} = {shown} | {', '.join(users) or '—'} |")
    return "\n".join(rows)


def _first_line(path: Path) -> str:
    doc = ast.get_docstring(ast.parse(path.read_text())) or ""
    return " ".join(doc.split("\n\n")[0].split()).replace("|", "\\|")


def modules() -> list[str]:
    """Every module of the library, as a path relative to src/autograsp."""
    return sorted(p.relative_to(SRC).as_posix() for p in SRC.rglob("*.py") if "__pycache__" not in p.parts)


def gen_modules() -> str:
    """The module map: each module and the first paragraph of its docstring."""
    rows = ["| module | what it is (its docstring) |", "|---|---|"]
    rows += [f"| `{m}` | {_first_line(SRC / m)} |" for m in modules()]
    return "\n".join(rows)


GENERATORS = {"stages": gen_stages, "tables": gen_tables, "params": gen_params, "modules": gen_modules}
# parts checked for exact equality; the module map only for listing every module (its prose may lag)
EXACT = ("stages", "tables", "params")
_BLOCK = re.compile(r"<!-- generated: (\w+) -->\n(.*?)<!-- end: \1 -->", re.S)


def doc_blocks(text: str) -> dict[str, str]:
    return {m.group(1): m.group(2).strip("\n") for m in _BLOCK.finditer(text)}


def regenerate(text: str) -> str:
    def sub(m):
        name = m.group(1)
        body = GENERATORS[name]() if name in GENERATORS else m.group(2).strip("\n")
        return f"<!-- generated: {name} -->\n{body}\n<!-- end: {name} -->"

    return _BLOCK.sub(sub, text)


def test_doc_has_every_generated_part():
    blocks = doc_blocks(DOC.read_text())
    assert set(GENERATORS) <= set(blocks), f"docs/design.md lacks generated part(s) {set(GENERATORS) - set(blocks)}"


@pytest.mark.parametrize("name", EXACT)
def test_doc_generated_part_is_current(name):
    blocks = doc_blocks(DOC.read_text())
    assert blocks.get(name) == GENERATORS[name](), (
        f"docs/design.md, part {name!r}, differs from the code: run `.venv/bin/python tests/test_doctests.py "
        f"--write` and review the diff"
    )


def test_doc_module_map_lists_every_module():
    listed = set(re.findall(r"^\| `([^`]+\.py)` \|", doc_blocks(DOC.read_text()).get("modules", ""), re.M))
    assert listed == set(modules()), (
        f"docs/design.md module map: missing {sorted(set(modules()) - listed)}, "
        f"stale {sorted(listed - set(modules()))}; run tests/test_doctests.py --write"
    )


def test_doc_column_lists_equal_the_schemas():
    # the same check stated directly: every schema's columns appear in the doc, in order, and only those
    from autograsp.io import schemas

    tables = doc_blocks(DOC.read_text()).get("tables", "")
    sections = re.split(r"^\*\*`schemas\.(\w+)`\*\*.*$", tables, flags=re.M)
    found = {sections[i]: re.findall(r"^\| `(\w+)` \|", sections[i + 1], re.M) for i in range(1, len(sections), 2)}
    expected = {n: list(getattr(schemas, n)) for n in _schema_comments()}
    assert found == expected


def test_the_drift_check_can_fail():
    text = DOC.read_text()
    broken = text.replace("| `pair_id` | str |", "| `pair_key` | str |", 1)
    assert broken != text
    assert doc_blocks(broken)["tables"] != gen_tables()
    assert doc_blocks(regenerate(broken))["tables"] == gen_tables()


# --- the rules docs/design.md section 2 states -----------------------------------------------------------

CORE = (
    "core/rect.py",
    "core/views.py",
    "label/diff.py",
    "label/refine.py",
    "label/spine.py",
    "label/proposals.py",
    "judge/validity.py",
    "qa.py",
)
IO_MAY_IMPORT = ("autograsp.io", "autograsp.core", "autograsp.config")  # core: the geometry types, no I/O


def _imports(path: Path) -> set[str]:
    """Dotted names a module imports (``from a import b`` gives ``a`` and ``a.b``), at any depth."""
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            out.add(node.module)
            out |= {f"{node.module}.{a.name}" for a in node.names}
    return out


def _autograsp_modules(names: set[str]) -> set[str]:
    """The imported names that are autograsp modules (``from autograsp.core import rect`` -> autograsp.core.rect)."""
    found = set()
    for n in names:
        if n.startswith("autograsp.") and (
            (SRC.parent / Path(*n.split("."))).with_suffix(".py").is_file()
            or (SRC.parent / Path(*n.split(".")) / "__init__.py").is_file()
        ):
            found.add(n)
    return found


def test_the_library_never_imports_a_stage():
    bad = {m: sorted(n for n in _imports(SRC / m) if n.split(".")[0] in ("stages", "_common")) for m in modules()}
    assert not {m: v for m, v in bad.items() if v}


def test_only_config_and_the_cli_read_params_yaml():
    readers = set()
    for m in modules():
        for node in ast.walk(ast.parse((SRC / m).read_text())):
            if isinstance(node, ast.Call):
                f = node.func
                name = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")
                if name in ("load_params", "safe_load"):
                    readers.add(m)
    assert readers <= {"config/params.py", "cli.py"}, (
        f"params read inside the library: {sorted(readers - {'config/params.py', 'cli.py'})}"
    )


def test_io_imports_only_io_and_the_core_types():
    bad = {}
    for m in modules():
        if m.startswith("io/"):
            other = sorted(n for n in _autograsp_modules(_imports(SRC / m)) if not n.startswith(IO_MAY_IMPORT))
            if other:
                bad[m] = other
    assert not bad, f"io/ modules importing outside io/, core/, config: {bad}"


@pytest.mark.parametrize("module", CORE)
def test_core_modules_do_no_io(module):
    names = _imports(SRC / module)
    io_mods = sorted(n for n in _autograsp_modules(names) if n.startswith("autograsp.io"))
    assert not io_mods, f"{module} imports {io_mods}: the core takes arrays, io/ reads files"
    calls = {
        node.func.id
        for node in ast.walk(ast.parse((SRC / module).read_text()))
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
    }
    assert "open" not in calls, f"{module} opens a file"


def _write_atomic(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.replace(tmp, path)


if __name__ == "__main__":
    sys.path.insert(0, str(REPO / "src"))
    new = regenerate(DOC.read_text())
    if "--write" in sys.argv[1:]:
        _write_atomic(DOC, new)
        print(f"rewrote the generated parts of {DOC.relative_to(REPO)}")
    else:
        print(new)
