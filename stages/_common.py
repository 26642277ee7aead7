"""Shared plumbing of the stage scripts: params, logging. Stages stay thin; the library does the work."""

from __future__ import annotations

import logging
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]


def params() -> dict:
    return yaml.safe_load((ROOT / "params.yaml").read_text())


def logger(name: str) -> logging.Logger:
    logging.basicConfig(level=logging.INFO, format=f"[{name}] %(levelname)s %(message)s", stream=sys.stderr)
    return logging.getLogger(name)
