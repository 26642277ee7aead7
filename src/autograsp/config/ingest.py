"""Block ``ingest``: where the recordings are read from (stage ingest, and every stage reading raw frames)."""

from __future__ import annotations

from dataclasses import dataclass

from autograsp.config.core import Block


@dataclass(frozen=True)
class IngestParams(Block):
    BLOCK = "ingest"
    raw_dir: str = "data/raw"
