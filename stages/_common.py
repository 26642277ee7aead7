"""Shared plumbing of the stage scripts: typed params, paths, logging. Stages stay thin; the library works."""

from __future__ import annotations

import logging
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# the library of this checkout, not whatever an editable install points at: `dvc exp run --temp` runs the
# stages in a copy of the repository, and must run the copy's code
sys.path.insert(0, str(ROOT / "src"))

from autograsp.config import Params, load_params  # noqa: E402


def params() -> Params:
    """params.yaml, checked (a typo in a key or an enum value stops the stage with the key named)."""
    return load_params(ROOT / "params.yaml")


def path(rel: str, p: Params | None = None) -> Path:
    """A path of :mod:`autograsp.paths` under the repository root (``${ingest.raw_dir}``-style params resolved)."""
    if rel.startswith("${"):
        block, key = rel[2:-1].split(".")
        rel = getattr(getattr(p or params(), block), key)
    return ROOT / rel


def logger(name: str) -> logging.Logger:
    logging.basicConfig(level=logging.INFO, format=f"[{name}] %(levelname)s %(message)s", stream=sys.stderr)
    return logging.getLogger(name)
