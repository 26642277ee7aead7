"""Procedural albedo: bark on log sides, lighter cut ends with rings, a soil-like ground, and plain
cardboard, plastic or glazed colours for the other objects of a mixed pile.

The renderer gives shading only (white materials); these albedos are looked up per pixel from the
surface point in the object's own frame, so the texture moves with the log.
"""

from __future__ import annotations

import cv2
import numpy as np


def value_noise(shape, rng: np.random.Generator, scale_px: float) -> np.ndarray:
    """Smooth noise in [0, 1] of the given shape (blurred white noise)."""
    n = rng.random(shape).astype(np.float32)
    n = cv2.GaussianBlur(n, (0, 0), scale_px)
    n -= n.min()
    return n / max(float(n.max()), 1e-6)


class GroundTexture:
    """A tiled soil texture, sampled by world (x, y) in metres."""

    def __init__(self, rng: np.random.Generator, size_m: float = 3.0, px: int = 768):
        self.size_m = size_m
        self.px = px
        coarse = value_noise((px, px), rng, 12)
        fine = value_noise((px, px), rng, 1.5)
        t = 0.6 * coarse + 0.4 * fine
        base = np.array([0.42, 0.36, 0.27], np.float32)
        self.albedo = np.clip(base[None, None] * (0.7 + 0.6 * t[..., None]), 0, 1)

    def sample(self, xy: np.ndarray) -> np.ndarray:
        i = ((xy / self.size_m + 0.5) * self.px).astype(np.int64) % self.px
        return self.albedo[i[:, 1], i[:, 0]]


class PlainGround(GroundTexture):
    """A plain support of one albedo (painted wood, a plastic bin) with faint blotches and scuffs, sampled by
    world (x, y) in metres like :class:`GroundTexture` (``sim.domain``)."""

    def __init__(self, rng: np.random.Generator, rgb, size_m: float = 3.0, px: int = 512):
        self.size_m = size_m
        self.px = px
        t = 0.7 * value_noise((px, px), rng, 10) + 0.3 * value_noise((px, px), rng, 1.0)
        base = np.asarray(rgb, np.float32)
        self.albedo = np.clip(base[None, None] * (0.88 + 0.24 * t[..., None]), 0, 1)


class BarkTexture:
    """Bark albedo for one log, a function of (arc length around, position along) in metres."""

    def __init__(self, rng: np.random.Generator):
        hue = rng.uniform(-0.06, 0.06)
        self.bark = np.array([0.36 + hue, 0.25 + hue / 2, 0.15], np.float32) * rng.uniform(0.8, 1.15)
        self.end = np.array([0.80, 0.66, 0.45], np.float32) * rng.uniform(0.9, 1.05)
        self.furrow_m = rng.uniform(0.006, 0.012)
        self.ring_m = rng.uniform(0.002, 0.004)
        self.phase = rng.uniform(0, 2 * np.pi, 3)
        self.patch = value_noise((64, 64), rng, 4)

    def side(self, arc_m: np.ndarray, axial_m: np.ndarray) -> np.ndarray:
        wobble = 0.004 * np.sin(axial_m * 40 + self.phase[0]) + 0.002 * np.sin(axial_m * 130 + self.phase[1])
        furrow = 0.5 + 0.5 * np.sin(2 * np.pi * (arc_m + wobble) / self.furrow_m)
        i = (np.abs(axial_m) * 120).astype(np.int64) % 64
        j = (np.abs(arc_m) * 120).astype(np.int64) % 64
        patch = self.patch[i, j]
        shade = 0.55 + 0.35 * furrow**3 + 0.3 * patch
        return np.clip(self.bark[None] * shade[:, None], 0, 1)

    def cut_end(self, radial_m: np.ndarray) -> np.ndarray:
        rings = 0.88 + 0.12 * np.sin(2 * np.pi * radial_m / self.ring_m + self.phase[2])
        return np.clip(self.end[None] * rings[:, None], 0, 1)


#: base colours (RGB albedo 0..1) a mixed pile's objects draw from, by kind
PALETTES = {
    "box": ((0.62, 0.47, 0.30), (0.70, 0.56, 0.38), (0.85, 0.84, 0.80), (0.35, 0.45, 0.62)),
    "cylinder": ((0.80, 0.18, 0.15), (0.15, 0.45, 0.75), (0.20, 0.62, 0.30), (0.88, 0.78, 0.20), (0.9, 0.9, 0.9)),
    "bowl": ((0.92, 0.90, 0.85), (0.30, 0.50, 0.70), (0.75, 0.35, 0.25), (0.25, 0.25, 0.28)),
}


class PlainTexture:
    """A plain albedo with a faint blotchy print for a box, cylinder or bowl, sampled by the surface point
    in the object's own frame (metres), so it moves with the object."""

    def __init__(self, rng: np.random.Generator, kind: str):
        pal = PALETTES.get(kind, PALETTES["box"])
        self.base = np.array(pal[int(rng.integers(len(pal)))], np.float32) * rng.uniform(0.85, 1.1)
        self.patch = value_noise((64, 64), rng, 3)

    def sample(self, local_m: np.ndarray) -> np.ndarray:
        i = (np.abs(local_m[:, 0] + local_m[:, 2]) * 300).astype(np.int64) % 64
        j = (np.abs(local_m[:, 1] - local_m[:, 2]) * 300).astype(np.int64) % 64
        shade = 0.85 + 0.3 * self.patch[i, j]
        return np.clip(self.base[None] * shade[:, None], 0, 1)
