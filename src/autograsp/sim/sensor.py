"""Depth sensor models: what a real sensor makes of the simulator's clean render.

Every model is a pure function of the clean z-depth (metres, 0 = nothing hit), the rendered RGB where the
model needs it, the focal length fx (px) and a ``numpy.random.Generator`` seeded per frame (so holes and
noise change from frame to frame, as on a real sensor). They return float32 metres with 0 = no reading;
quantisation to the sensor's units happens when the frame is written (uint16 PNG at ``depth_scale_m``, or
the ``linear8`` codec of ``io/depthcodec.py``).

Profiles (``sim.sensor``), listed once in :data:`PROFILES` (:class:`SensorProfile`: the depth model, the
config attribute holding its params, whether the RGB drifts, how the depth is stored):

``d435``   active stereo, Intel RealSense D435-like (:func:`apply_d435`), the default.
``tof``    time of flight, Kinect v2-like (:func:`apply_tof`).
``normalised8``  the ``d435`` sensor, shipped as 8-bit depth over a fixed range (``linear8``, :func:`linear8_encoding`).
``ideal``  the original gentle model (:class:`NoiseModel`, :func:`apply_noise`), kept for tests.

RGB frames of every profile but ``ideal`` get a small per-frame exposure and white-balance drift
(:func:`drift_rgb`). :func:`sense` and :func:`depth_encoding` run a profile by name on a config that has
the attributes the profiles name (``sim/record.SimConfig``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from autograsp.config import D435Params, RGBDriftParams, ToFParams
from autograsp.config.sensor import SENSORS as _CONFIG_SENSORS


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


# --- shared pieces ---------------------------------------------------------------------------------------

_K3 = np.ones((3, 3), np.uint8)


def _clean(depth_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    z = np.nan_to_num(np.asarray(depth_m, np.float32), nan=0.0, posinf=0.0, neginf=0.0)
    hit = z > 0
    return np.where(hit, z, 0).astype(np.float32), hit


def _edges(z: np.ndarray, hit: np.ndarray, jump_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Depth edges (3x3 range above ``jump_m``), and the nearest / farthest depth of each 3x3 window."""
    far = cv2.dilate(z, _K3)
    near = cv2.erode(np.where(hit, z, np.float32(np.inf)).astype(np.float32), _K3)
    near = np.where(np.isfinite(near), near, far).astype(np.float32)
    return (far - near > jump_m) & hit, near, far


def _flying(z, edge, near, far, share, rng) -> np.ndarray:
    """Mixed pixels: on a share of edge pixels the reading is a random blend of the near and far depth."""
    out = z.copy()
    fly = edge & (rng.random(z.shape) < share)
    t = rng.random(int(fly.sum())).astype(np.float32)
    out[fly] = t * near[fly] + (1 - t) * far[fly]
    return out


def _grey(rgb: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(np.ascontiguousarray(rgb, np.uint8), cv2.COLOR_RGB2GRAY).astype(np.float32)


# --- active stereo -----------------------------------------------------------------------------------------


def d435_sigma(z, fx: float, p: D435Params) -> np.ndarray:
    """Stereo depth noise sigma(z) = z^2 * subpixel / (fx * baseline) in metres (z in metres, fx in px).

    The depth error of a disparity error of ``p.subpixel_px`` px (Intel, "Tuning depth cameras for best
    performance" / D400 datasheet: RMS error = z^2 * subpixel / (f * B)). With 0.08 px and B = 50 mm:
    1.0 mm at 0.5 m and 4.2 mm at 1 m for fx = 385 (a D435 at 640x480), 2.6 mm at 1 m for fx = 615.
    """
    z = np.asarray(z, np.float64)
    return z * z * p.subpixel_px / (fx * p.baseline_m)


def occlusion_band(z: np.ndarray, fx: float, baseline_m: float, jump_m: float) -> np.ndarray:
    """Pixels that the second imager (or the projector) cannot see: bool (H, W).

    A left-reference stereo camera (the D4xx depth is registered to its left imager; the right imager sits
    ``baseline_m`` to its right) cannot match background points just *left* of a nearer object: they are
    hidden behind it in the right image. A background pixel at depth z_far is lost when a nearer pixel at
    z_near lies s px to its right with s <= fx * B * (1/z_near - 1/z_far), the band Intel's white papers
    show as the "invalid depth band" left of near objects.
    """
    hit = z > 0
    inv = np.where(hit, 1.0 / np.where(hit, z, 1), 0).astype(np.float32)
    if not hit.any():
        return np.zeros(z.shape, bool)
    span = fx * baseline_m * (1.0 / float(z[hit].min()) - 1.0 / float(z[hit].max()))
    smax = int(min(np.ceil(span), z.shape[1] - 1))
    band = np.zeros(z.shape, bool)
    for s in range(1, smax + 1):
        right = np.zeros_like(z)
        right[:, :-s] = z[:, s:]
        rinv = np.zeros_like(inv)
        rinv[:, :-s] = inv[:, s:]
        band |= hit & (right > 0) & (z - right > jump_m) & (fx * baseline_m * (rinv - inv) >= s)
    return band


def apply_d435(depth_m: np.ndarray, rgb: np.ndarray, fx: float, p: D435Params, rng: np.random.Generator) -> np.ndarray:
    """Active stereo (RealSense D435-like) depth from a clean render.

    Parameters
    ----------
    depth_m : ndarray, shape (H, W), float
        Clean z-depth in metres, 0 = nothing hit.
    rgb : ndarray, shape (H, W, 3), uint8
        The rendered colour image (for textureless regions, where matching fails more often).
    fx : float
        Focal length of the depth image in px.
    p : D435Params
        ``subpixel_px`` 0.08 and ``baseline_m`` 0.050: the noise of :func:`d435_sigma` (Intel D400 series
        datasheet, 50 mm baseline; subpixel RMS 0.05-0.1 px in Intel's tuning guide). ``flying_share``,
        ``edge_dropout``, ``lowtex_dropout``, ``random_dropout``: per-frame shares, set so that a frame
        has the few per cent of holes, concentrated along edges, seen in D435 frames of cluttered tables
        (RealSense depth-quality white paper; the GraspNet-1Billion RealSense frames).
    rng : Generator
        Seeded per frame: noise, flying pixels and the flickering holes change from frame to frame; the
        occlusion band (:func:`occlusion_band`) is geometry and stays.

    Returns
    -------
    ndarray, shape (H, W), float32
        Metres, 0 = no reading. Units of 1 mm come from writing it at ``depth_scale_m`` = 0.001.
    """
    z, hit = _clean(depth_m)
    edge, near, far = _edges(z, hit, p.edge_jump_m)
    out = _flying(z, edge, near, far, p.flying_share, rng)
    out += rng.standard_normal(z.shape).astype(np.float32) * d435_sigma(out, fx, p).astype(np.float32)
    drop = occlusion_band(z, fx, p.baseline_m, p.edge_jump_m)
    zone = cv2.dilate(edge.astype(np.uint8), np.ones((2 * p.edge_band_px + 1,) * 2, np.uint8)) > 0
    drop |= zone & (rng.random(z.shape) < p.edge_dropout)
    g = _grey(rgb)
    mean = cv2.blur(g, (5, 5))
    std = np.sqrt(np.maximum(cv2.blur(g * g, (5, 5)) - mean * mean, 0))
    drop |= (std < p.lowtex_std) & (rng.random(z.shape) < p.lowtex_dropout)
    drop |= rng.random(z.shape) < p.random_dropout
    out[drop | ~hit | (z < p.min_range_m)] = 0.0  # nearer than Min-Z: the matcher finds no disparity
    return out.astype(np.float32)


# --- time of flight ---------------------------------------------------------------------------------------


def tof_sigma(z, albedo, p: ToFParams) -> np.ndarray:
    """ToF depth noise in metres: (sigma0 + sigma2 z^2) / sqrt(max(albedo, 0.05) / 0.5).

    Kinect v2: about 1.5 mm at 1 m on a mid-grey target, growing slowly with depth (Fankhauser et al.,
    "Kinect v2 for mobile robot navigation", ICAR 2015: axial noise 1-2 mm up to 2 m; Lachat et al. 2015).
    The noise of a phase measurement falls with the returned amplitude, roughly as 1/sqrt(albedo).
    """
    z = np.asarray(z, np.float64)
    a = np.maximum(np.asarray(albedo, np.float64), 0.05)
    return (p.sigma0_m + p.sigma2_per_m * z * z) / np.sqrt(a / 0.5)


def apply_tof(depth_m: np.ndarray, rgb: np.ndarray, p: ToFParams, rng: np.random.Generator) -> np.ndarray:
    """Time-of-flight (Kinect v2-like) depth from a clean render.

    Parameters
    ----------
    depth_m : ndarray, shape (H, W), float
        Clean z-depth in metres, 0 = nothing hit.
    rgb : ndarray, shape (H, W, 3), uint8
        The rendered colour image; its mean / 255 stands for the infrared albedo (dark surfaces return
        little light: more noise, more dropout).
    p : ToFParams
        ``sigma0_m`` 1.3 mm + ``sigma2_per_m`` 0.3 mm/m^2 (:func:`tof_sigma`); ``multipath_px``: edge zone
        where light from both surfaces mixes (a box blur of the depth there: multipath and the pixel's
        footprint); ``flying_share``: mixed pixels on edges, the ToF hallmark (Kinect v2 papers above);
        ``dark_albedo``, ``dark_dropout``: readings vanish on dark surfaces.
    rng : Generator
        Seeded per frame.

    Returns
    -------
    ndarray, shape (H, W), float32
        Metres, 0 = no reading; 1 mm units when written at ``depth_scale_m`` = 0.001 (Kinect v2 reports mm).
    """
    z, hit = _clean(depth_m)
    albedo = np.asarray(rgb, np.float32).mean(axis=2) / 255.0
    edge, near, far = _edges(z, hit, p.edge_jump_m)
    k = 2 * p.multipath_px + 1
    zone = cv2.dilate(edge.astype(np.uint8), np.ones((k, k), np.uint8)) > 0
    blurred = cv2.blur(z, (k, k))
    out = np.where(zone & hit, blurred, z).astype(np.float32)
    out = _flying(out, edge, near, far, p.flying_share, rng)
    out += rng.standard_normal(z.shape).astype(np.float32) * tof_sigma(out, albedo, p).astype(np.float32)
    p_dark = p.dark_dropout * np.clip(1.0 - albedo / p.dark_albedo, 0.0, 1.0)
    drop = rng.random(z.shape) < p_dark
    drop |= rng.random(z.shape) < p.random_dropout
    out[drop | ~hit | (z < p.min_range_m)] = 0.0  # nearer than its range: the sensor reports none
    return out.astype(np.float32)


# --- colour ------------------------------------------------------------------------------------------------


def drift_rgb(rgb: np.ndarray, p: RGBDriftParams, rng: np.random.Generator) -> np.ndarray:
    """Per-frame exposure and white-balance drift: rgb * g * (1 + e_c), g ~ N(1, exposure_sigma),
    e_c ~ N(0, white_balance_sigma) per channel; (H, W, 3) uint8 in and out (auto-exposure and auto white
    balance of a real camera wander by a per cent or two between frames)."""
    gain = 1.0 + p.exposure_sigma * rng.standard_normal()
    wb = 1.0 + p.white_balance_sigma * rng.standard_normal(3)
    out = np.asarray(rgb, np.float32) * np.float32(gain) * wb.astype(np.float32)
    return np.clip(np.round(out), 0, 255).astype(np.uint8)


# --- the profiles, listed once ------------------------------------------------------------------------------


def linear8_encoding(p, depth_scale_m: float) -> dict:
    """camera.json fields of 8-bit depth linear over ``[p.depth_min_m, p.depth_max_m]`` (io/depthcodec.py):
    the step (m per value) as ``depth_scale_m``; the configured ``depth_scale_m`` is not used."""
    lo, hi = p.depth_min_m, p.depth_max_m
    return {"depth_scale_m": (hi - lo) / 255.0, "depth_encoding": "linear8", "depth_min_m": lo, "depth_max_m": hi}


def _uint16_encoding(p, depth_scale_m: float) -> dict:
    return {"depth_scale_m": depth_scale_m}


@dataclass(frozen=True)
class SensorProfile:
    """One simulated depth sensor (``sim.sensor``).

    Attributes
    ----------
    name : str
        The value of ``sim.sensor``.
    depth : callable
        ``depth(clean_m (H, W) float m, rgb (H, W, 3) uint8, fx px, params, rng) -> (H, W) float32 m``,
        0 = no reading.
    params : str
        The attribute of the sim config (``SimConfig``) that holds ``depth``'s params.
    drift_rgb : bool
        Whether the RGB frames get :func:`drift_rgb` (``sim.rgb_drift``).
    encoding : callable
        ``encoding(encoding params, depth_scale_m) -> camera.json fields`` saying how the stored depth PNG
        decodes to metres (io/depthcodec.py); the default stores uint16 at ``depth_scale_m``.
    encoding_params : str or None
        The config attribute handed to ``encoding`` (None: none).
    """

    name: str
    depth: Callable[[np.ndarray, np.ndarray, float, Any, np.random.Generator], np.ndarray]
    params: str
    drift_rgb: bool = True
    encoding: Callable[[Any, float], dict] = _uint16_encoding
    encoding_params: str | None = None


def _d435(clean_m, rgb, fx, p, rng):
    return apply_d435(clean_m, rgb, fx, p, rng)


def _tof(clean_m, rgb, fx, p, rng):
    return apply_tof(clean_m, rgb, p, rng)


def _ideal(clean_m, rgb, fx, p, rng):
    return apply_noise(clean_m, p, rng)


#: Every simulated sensor profile, by ``sim.sensor`` name. A new profile: its model above, its entry here,
#: its params block (``config/sensor.py`` and params.yaml).
PROFILES: dict[str, SensorProfile] = {
    p.name: p
    for p in (
        SensorProfile("d435", _d435, "d435"),
        SensorProfile("tof", _tof, "tof"),
        SensorProfile("normalised8", _d435, "d435", encoding=linear8_encoding, encoding_params="normalised8"),
        SensorProfile("ideal", _ideal, "noise", drift_rgb=False),
    )
}
SENSORS = tuple(PROFILES)
if SENSORS != _CONFIG_SENSORS:  # the params' list (config/sensor.py) and this registry are one list
    raise ImportError(f"sim.sensor.PROFILES {SENSORS} and config.sensor.SENSORS {_CONFIG_SENSORS} differ")


def profile(name: str) -> SensorProfile:
    """The profile called ``name``; ValueError listing the profiles otherwise."""
    if name not in PROFILES:
        raise ValueError(f"sensor {name!r} is not one of {', '.join(SENSORS)}")
    return PROFILES[name]


def depth_encoding(cfg) -> dict:
    """The camera.json fields that say how ``cfg.sensor``'s stored depth encodes metres (io/depthcodec.py)."""
    p = profile(cfg.sensor)
    return p.encoding(getattr(cfg, p.encoding_params) if p.encoding_params else None, cfg.depth_scale_m)


def sense(
    cfg, rgb: np.ndarray, clean_m: np.ndarray, fx: float, rng: np.random.Generator, rgb_rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """One rendered frame through ``cfg.sensor`` -> (RGB (H, W, 3) uint8, depth (H, W) float32 m, 0 = none).

    ``rng`` draws the depth noise and holes, ``rgb_rng`` the colour drift (``cfg.rgb_drift``); both seeded
    per frame. Quantisation is the caller's (``io/depthcodec.encode_depth`` with :func:`depth_encoding`).
    """
    p = profile(cfg.sensor)
    depth = p.depth(clean_m, rgb, fx, getattr(cfg, p.params), rng)
    return (drift_rgb(rgb, cfg.rgb_drift, rgb_rng) if p.drift_rgb else rgb), depth
