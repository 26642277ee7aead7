"""The project's shape in numbers: params keys, lines of src/, long functions, flat modules, big modules.

Usage: python tools/project_counts.py [REPO, default this checkout]   (e.g. a `git worktree` of an older commit)

- ``params keys``: the leaves of params.yaml (a list is one key);
- ``src lines``: lines of ``src/autograsp/**/*.py``;
- ``functions over 80 lines of code``: functions and methods whose body, without blank lines, comment lines and
  the docstring, exceeds 80 lines (each listed with ``--list``);
- ``flat modules``: ``src/autograsp/*.py`` beside the subpackages, less ``__init__`` and the CLI;
- ``modules over 500 lines``.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import yaml


def leaves(d) -> int:
    """Leaf keys of a params mapping (a list counts as one value)."""
    return sum(leaves(v) if isinstance(v, dict) else 1 for v in d.values())


def code_lines(node: ast.AST, source: list[str]) -> int:
    """Lines of a function's body that hold code: not blank, not a comment, not its docstring."""
    body = node.body
    first = body[0]
    skip = set()
    if (
        isinstance(first, ast.Expr)
        and isinstance(getattr(first, "value", None), ast.Constant)
        and isinstance(first.value.value, str)
    ):
        skip = set(range(first.lineno, first.end_lineno + 1))
    n = 0
    for ln in range(body[0].lineno, node.end_lineno + 1):
        text = source[ln - 1].strip()
        if ln in skip or not text or text.startswith("#"):
            continue
        n += 1
    return n


def long_functions(src: Path, limit: int = 80, whole: bool = False) -> list[tuple[str, int]]:
    """(``file:line name``, lines) of the functions over ``limit`` lines of code (``whole``: all their lines,
    signature, docstring and comments included)."""
    out = []
    for f in sorted(src.rglob("*.py")):
        text = f.read_text()
        lines = text.splitlines()
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1 if whole else code_lines(node, lines)
                if n > limit:
                    out.append((f"{f.relative_to(src.parent)}:{node.lineno} {node.name}", n))
    return out


def counts(repo: Path) -> dict:
    src = repo / "src" / "autograsp"
    files = sorted(src.rglob("*.py"))
    sizes = {f: len(f.read_text().splitlines()) for f in files}
    flat = [f for f in src.glob("*.py") if f.name not in ("__init__.py", "cli.py")]
    return {
        "params keys": leaves(yaml.safe_load((repo / "params.yaml").read_text())),
        "src lines": sum(sizes.values()),
        "functions over 80 lines of code": len(long_functions(src)),
        "functions over 80 lines (docstrings included)": len(long_functions(src, whole=True)),
        "flat modules (besides __init__, cli)": len(flat),
        "modules over 500 lines": sum(n > 500 for n in sizes.values()),
    }


def main(argv) -> None:
    repo = Path(next((a for a in argv if not a.startswith("--")), Path(__file__).resolve().parents[1]))
    print(f"| {repo} | count |\n|---|---|")
    for k, v in counts(repo).items():
        print(f"| {k} | {v} |")
    if "--list" in argv:
        for name, n in long_functions(repo / "src" / "autograsp"):
            print(f"{n:4d}  {name}")


if __name__ == "__main__":
    main(sys.argv[1:])
