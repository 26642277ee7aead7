"""Depth sensor model: depth-dependent Gaussian noise, quantisation, dropout at discontinuities.

All depths in metres; 0 means "no reading".
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class NoiseModel:
    """sigma(z) = sigma0 + k * (z - z0)^2 metres (RealSense-like; defaults from the issue)."""

    sigma0_m: float = 0.0012
    k_per_m: float = 0.0019
    z0_m: float = 0.4
    edge_jump_m: float = 0.02  # a 3x3 depth range above this is a discontinuity
    edge_dropout: float = 0.5  # probability of a missing reading on a discontinuity pixel
    random_dropout: float = 0.003  # probability of a missing reading anywhere

    def sigma(self, z):
        z = np.asarray(z, dtype=np.float64)
        return self.sigma0_m + self.k_per_m * (z - self.z0_m) ** 2


def apply_noise(depth_m: np.ndarray, model: NoiseModel, rng: np.random.Generator) -> np.ndarray:
    """Clean z-depth (metres) -> noisy z-depth with missing readings as 0 (float32, metres).

    Quantisation to the depth scale happens when the frame is written as uint16 PNG.
    """
    z = depth_m.astype(np.float32)
    noisy = z + rng.standard_normal(z.shape).astype(np.float32) * model.sigma(z).astype(np.float32)
    k = np.ones((3, 3), np.uint8)
    jump = cv2.dilate(z, k) - cv2.erode(z, k)
    drop = (jump > model.edge_jump_m) & (rng.random(z.shape) < model.edge_dropout)
    drop |= rng.random(z.shape) < model.random_dropout
    noisy[drop] = 0.0
    noisy[(z <= 0) | ~np.isfinite(z)] = 0.0
    return noisy
