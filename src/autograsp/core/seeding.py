"""Deterministic random generators keyed by params seed and an item's id (independent of order/workers)."""

from __future__ import annotations

import zlib

import numpy as np


def rng_for(seed: int, *keys) -> np.random.Generator:
    """A Generator seeded from ``seed`` and the string form of ``keys`` (stable across runs and platforms)."""
    words = [int(seed) & 0xFFFFFFFF] + [zlib.crc32(str(k).encode()) for k in keys]
    return np.random.default_rng(words)
