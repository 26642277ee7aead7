"""Measure a recording's depth sensor from the recording itself, judge it, and suggest params.

``autograsp calibrate RECORDING`` runs :func:`calibrate_recording`. Every consecutive pair of frames
contributes its static part (what the removal did not change, found by the noise-adaptive detector of
``label/noise.py`` and grown by a margin): from it the noise curve sigma(z) of one frame and the depth
quantum; every frame its share of holes; every pair its *flicker* (static pixels with a reading in exactly
one of the two frames: holes that come and go) and the camera motion between them: the registration of
``label/motion.py`` *verified on the depth* exactly as the masks stage verifies it for QA's ``camera_moved``
(``label.pair.label_pair``: away from the removed object's mask grown by a margin), so a pair whose
registration finds a motion that warping does not confirm (a still camera over a large removal) reads 0 px
here as it does in QA.

Each check prints a verdict (``ok``, ``warn``, ``bad``) and the params snippet turns the measurement into
``diff.*`` and ``qa.*`` values:

- ``diff.k``: the multiple of the difference's noise that counts as a change (the adaptive detector),
  lowered from the one asked for when the threshold would not stay under half the smallest change;
- ``diff.min_m``, ``diff.a`` (``b`` = ``c`` = 0): the same threshold for today's ``metric`` method,
  ``k sqrt(2) (s0 + s2 z^2) + quantum`` = ``min_m + a z^2`` with (s0, s2) fitted to the measured curve;
- ``qa.max_outside_change``, ``qa.max_motion_px``: above what the static scene already shows at that
  threshold (95th percentile over the pairs x 3, never below ``floor`` values).

Frames are listed as ingest lists them (``io.recording.validate_sequence``: ``N.png`` in numeric order, any
letter case of the extension), and ``max_frames`` reads only the frames it keeps.

Depth in metres, pixels x right / y down, as everywhere in autograsp.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import yaml

from autograsp.config import DiffParams, RefineParams
from autograsp.io.atomic import write_text_atomic
from autograsp.io.depthcodec import decode_depth
from autograsp.io.images import BadInput, read_depth_raw, read_rgb
from autograsp.io.recording import validate_sequence
from autograsp.label.pair import label_pair
from autograsp.label.noise import NoiseEstimate, depth_quantum, estimate_noise, estimate_pair_noise

#: verdict limits: (ok below, warn below; bad above)
HOLES_LIMITS = (0.10, 0.30)  # share of a frame without a reading
FLICKER_LIMITS = (0.05, 0.15)  # share of static pixels that are a hole in one frame of a pair only
MOTION_LIMITS_PX = (0.5, 3.0)  # largest pixel displacement between two frames of a pair (verified motion)
K_POOL_SHARE = 0.9  # pooled diff.k: the largest k that keeps the 2x margin on at least this share of the pairs


@dataclass(frozen=True)
class Check:
    """One verdict: ``name``, the measured ``value`` in ``unit``, ``verdict`` ok | warn | bad, a sentence."""

    name: str
    value: float
    unit: str
    verdict: str
    message: str

    def line(self) -> str:
        return f"{self.verdict:>4}  {self.message}"


@dataclass(frozen=True)
class Calibration:
    """What :func:`calibrate_pairs` measured on a recording.

    Attributes
    ----------
    noise : NoiseEstimate
        Noise of one frame vs depth over the static pixels of every steady pair, and the quantum.
    median_depth_m : float
        Median depth of the static readings, m (where the noise matters most).
    holes_share : float
        Mean share of pixels without a reading per frame.
    flicker_share : float
        Mean over pairs of the share of static pixels with a reading in exactly one frame.
    motion_px : tuple of float
        Per pair: largest displacement of a pixel between the two frames, px, as QA reads it (``motion_px`` of
        the PAIRS table): the registration's motion when warping by it cuts the depth mismatch away from the
        change by a quarter, else 0.
    motion_fit_px : tuple of float
        Per pair: what the registration found before that check, px (``motion_fit_px`` of PAIRS).
    k_asked, k : float
        The ``diff.k`` asked for, and the one suggested: ``k_asked`` lowered (not below ``K_MIN``) until the
        change threshold at the median depth is at most half of ``min_change_m``.
    min_change_m : float
        The smallest depth change a removal causes, m (the caller's).
    static_change_share, static_shrunk_share : tuple of float
        Per steady pair: share of the valid frame outside the change that the threshold at ``k`` (with
        ``noise``) calls changed (either direction) / shrunk.
    n_steady : int
        Pairs that went into the noise estimate (camera steady: verified motion under 0.5 px and a
        registration under 1 px).
    checks : tuple of Check
    """

    noise: NoiseEstimate
    median_depth_m: float
    holes_share: float
    flicker_share: float
    motion_px: tuple
    k_asked: float
    k: float
    min_change_m: float
    static_change_share: tuple
    static_shrunk_share: tuple
    n_steady: int
    checks: tuple = field(default=())
    motion_fit_px: tuple = field(default=())

    def snippet(self, floor_outside_change: float = 0.1, floor_motion_px: float = 0.7) -> dict:
        """The params suggested by the measurement (``diff.*``, ``qa.*``) as a params.yaml-shaped dict.

        ``diff.method: adaptive`` with the suggested ``k``; ``diff.min_m`` and ``diff.a`` give the ``metric``
        method the same threshold at ``k`` (for a user who keeps it); ``qa.max_outside_change`` is 3x the 95th
        percentile of what the static scene shows at that threshold and ``qa.max_motion_px`` 3x the steady
        pairs' verified motion (what QA would read on them), never below the floors (the defaults)."""
        s0, s2 = self.noise.fit_quadratic()
        s0, s2 = max(s0, 0.0), max(s2, 0.0)
        r2 = float(np.sqrt(2.0))
        out_p95 = float(np.percentile(self.static_change_share, 95))
        steady = [m for m in self.motion_px if m < MOTION_LIMITS_PX[0]] or list(self.motion_px) or [0.0]
        jitter = float(np.percentile(steady, 95))
        return {
            "diff": {
                "method": "adaptive",
                "k": _r(self.k),
                "min_m": _r(self.k * r2 * s0 + self.noise.quantum_m),
                "a": _r(self.k * r2 * s2),
                "b": 0.0,
                "c": 0.0,
            },
            "qa": {
                "max_outside_change": _r(max(floor_outside_change, 3 * out_p95)),
                "max_motion_px": _r(max(floor_motion_px, 3 * jitter)),
            },
        }

    def report(self) -> str:
        """One line per check: verdict and sentence."""
        return "\n".join(c.line() for c in self.checks)


K_MIN = 2.5  # below this many standard deviations the static scene's own noise floods the change mask


def _r(v: float) -> float:
    return float(f"{v:.3g}")


def _verdict(value: float, limits: tuple[float, float]) -> str:
    return "ok" if value < limits[0] else "warn" if value < limits[1] else "bad"


def calibrate_pairs(
    frames, k: float, min_change_m: float, *, fx: float, bin_m: float = 0.05, min_pixels: int = 500, margin_px: int = 5
) -> Calibration:
    """Measure the sensor on consecutive frames of one camera.

    Parameters
    ----------
    frames : sequence of (rgb, depth) tuples
        RGB (H, W, 3) uint8 and depth (H, W) float metres (0 = no reading), in recording order; at least 2.
    k : float
        Standard deviations of the difference's noise that count as a change (``diff.k``) to start from.
    min_change_m : float
        The smallest depth change a removal causes over the object (the lowest object's height over what
        it lay on; a log's radius), metres: the threshold must stay well below it.
    fx : float
        Focal length, px: the camera motion is the masks stage's (``label.pair.label_pair`` with
        ``diff.method: adaptive`` at ``k``, the default ``refine``, no correction), verified away from the
        removed object grown by its metric margin.
    bin_m, min_pixels
        Depth bins of the noise curve (:func:`autograsp.label.noise.estimate_noise`).
    margin_px : int
        Growth (px) of each pair's change before its complement counts as static.

    Returns
    -------
    Calibration
    """
    frames = [(rgb, np.asarray(d, np.float32)) for rgb, d in frames]
    if len(frames) < 2:
        raise ValueError(f"calibration needs at least 2 frames, got {len(frames)}")
    holes = [float((d <= 0).mean()) for _, d in frames]
    quantum = depth_quantum(np.stack([d for _, d in frames[: min(len(frames), 8)]]))
    ker = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * margin_px + 1,) * 2)
    statics, flicker, motion, fit = [], [], [], []
    diff, refine = DiffParams(method="adaptive", k=float(k)), RefineParams()
    for (rgb_a, d_a), (rgb_b, d_b) in zip(frames[:-1], frames[1:]):
        est = estimate_pair_noise(d_a, d_b, k, bin_m=bin_m, min_pixels=min_pixels, exclude_px=margin_px)
        valid = (d_a > 0) & (d_b > 0)
        thr = est.threshold_pair(d_a, d_b, k)
        region = cv2.dilate((valid & (np.abs(d_b - d_a) > thr)).astype(np.uint8), ker) > 0
        statics.append(~region)
        ms = (
            label_pair(d_a, d_b, rgb_a, rgb_b, diff, refine, fx)[2]
            if (d_a > 0).any()
            else {"motion_px": 0.0, "motion_fit_px": 0.0}
        )  # QA's motion_px (an unreadable pair has none)
        motion.append(ms["motion_px"])
        fit.append(ms["motion_fit_px"])
        flicker.append(float(((d_a <= 0) ^ (d_b <= 0))[~region].mean()) if (~region).any() else 0.0)
    # steady: no verified motion, and no registration of 1 px or more the depth did not confirm either
    steady = [i for i, (m, f) in enumerate(zip(motion, fit)) if m < MOTION_LIMITS_PX[0] and f < 1.0]
    use = steady or list(range(len(motion)))  # a moved camera inflates the noise: steady pairs only
    sv = [statics[i] & (frames[i][1] > 0) & (frames[i + 1][1] > 0) for i in use]
    b = np.concatenate([frames[i][1][m] for i, m in zip(use, sv)])
    a = np.concatenate([frames[i + 1][1][m] for i, m in zip(use, sv)])
    noise = estimate_noise(b, a, bin_m=bin_m, min_pixels=min_pixels, quantum_m=quantum)
    z_med = float(np.median(0.5 * (a + b)))
    sig = float(noise.sigma(z_med))
    k_fit = (0.5 * min_change_m - noise.quantum_m) / (np.sqrt(2.0) * sig) if sig > 0 else k
    k_new = float(min(k, max(K_MIN, k_fit)))
    out_share, shr_share = [], []
    for i in use:  # what QA must tolerate: the static scene of pairs where the camera stood still
        d_a, d_b = frames[i][1], frames[i + 1][1]
        valid = (d_a > 0) & (d_b > 0)
        delta = d_b - d_a
        thr = noise.threshold_pair(d_a, d_b, k_new)
        s = statics[i] & valid
        nv = max(int(valid.sum()), 1)
        out_share.append(float((s & (np.abs(delta) > thr)).sum() / nv))
        shr_share.append(float((s & (delta < -thr)).sum() / nv))
    cal = Calibration(
        noise,
        z_med,
        float(np.mean(holes)),
        float(np.mean(flicker)),
        tuple(motion),
        float(k),
        k_new,
        float(min_change_m),
        tuple(out_share),
        tuple(shr_share),
        len(steady),
        motion_fit_px=tuple(fit),
    )
    return dataclasses.replace(cal, checks=tuple(_checks(cal)))


def _noise_check(cal: Calibration) -> Check:
    """The noise check: the sensor's noise at the median depth against the smallest change that must be seen."""
    z, mc = cal.median_depth_m, cal.min_change_m
    sig = float(cal.noise.sigma(z))
    s0, s2 = cal.noise.fit_quadratic()
    thr = float(cal.noise.threshold(z, cal.k))
    v = "ok" if thr <= 0.5 * mc + 1e-9 else "warn" if thr < mc else "bad"
    k_note = f"diff.k={cal.k:.3g}" + (f" (lowered from {cal.k_asked:.3g})" if cal.k < cal.k_asked else "")
    tail = {
        "ok": f" - ok with {k_note}",
        "warn": f" - {k_note} leaves less than a 2x margin under a {mc * 1000:.0f} mm change: the rims of the "
        "lowest objects are lost",
        "bad": f" - a {mc * 1000:.0f} mm change is below it even at {k_note}: move the camera closer or use a "
        "less noisy sensor",
    }[v]
    return Check(
        "noise",
        sig,
        "m",
        v,
        f"noise at {z:.2f} m: {sig * 1000:.1f} mm per frame (fit: {s0 * 1000:.2f} mm "
        f"+ {s2 * 1000:.2f} mm/m^2 z^2), change threshold {thr * 1000:.1f} mm{tail}",
    )


def _motion_check(cal: Calibration) -> Check:
    """The camera-motion check: the largest registered motion over the pairs and how many moved."""
    mot = np.asarray(cal.motion_px, float)
    worst = float(mot.max())
    vm = _verdict(worst, MOTION_LIMITS_PX)
    moved = int((mot >= MOTION_LIMITS_PX[0]).sum())
    fit = (
        f" (registration before the depth check: largest {max(cal.motion_fit_px):.2f} px)" if cal.motion_fit_px else ""
    )
    return Check(
        "motion",
        worst,
        "px",
        vm,
        f"camera motion: largest {worst:.2f} px over {len(mot)} pair(s), "
        f"{moved} moved by {MOTION_LIMITS_PX[0]:g} px or more{fit} (noise measured on {cal.n_steady} "
        "steady pair(s))",
    )


def _checks(cal: Calibration) -> list[Check]:
    """Every check of a calibration, in the report's order: noise, quantum, holes, flicker, motion, static change."""
    q, mc = cal.noise.quantum_m, cal.min_change_m
    out = [_noise_check(cal)]
    vq = "ok" if q < 0.25 * mc else "warn" if q < 0.5 * mc else "bad"
    kind = "coarse steps, as 8-bit depth" if q > 0.003 else "fine steps" if q > 1e-5 else "continuous values"
    out.append(
        Check(
            "quantum",
            q,
            "m",
            vq,
            f"depth quantum: {q * 1000:.2f} mm ({kind}); the threshold adds one "
            "step, so a one-step flicker is no change",
        )
    )
    vh = _verdict(cal.holes_share, HOLES_LIMITS)
    out.append(
        Check(
            "holes",
            cal.holes_share,
            "share",
            vh,
            f"holes: {cal.holes_share:.1%} of a frame without a "
            "reading" + ("" if vh == "ok" else " - what falls in them is missing from the masks"),
        )
    )
    vf = _verdict(cal.flicker_share, FLICKER_LIMITS)
    out.append(
        Check(
            "flicker",
            cal.flicker_share,
            "share",
            vf,
            f"flicker: {cal.flicker_share:.1%} of the static "
            "pixels are a hole in one frame of a pair only"
            + ("" if vf == "ok" else " - holes come and go between frames; refine.open_px removes the specks"),
        )
    )
    out.append(_motion_check(cal))
    p95 = float(np.percentile(cal.static_change_share, 95))
    out.append(
        Check(
            "static_change",
            p95,
            "share",
            "ok" if p95 < 0.01 else "warn",
            f"static change at diff.k={cal.k:.3g}: {p95:.2%} of the valid frame (95th percentile of the pairs)",
        )
    )
    return out


# --- I/O edge ---------------------------------------------------------------------------------------------


def _sequences(recording: Path) -> list[Path]:
    if (recording / "camera.json").is_file():
        return [recording]
    seqs = sorted(p.parent for p in recording.glob("*/*/camera.json"))
    if not seqs:
        raise BadInput(f"{recording}: no camera.json here nor in <split>/<seq>/ below: not a recording")
    return seqs


def read_sequence_frames(seq_dir, max_frames: int | None = None) -> tuple[list[tuple[np.ndarray, np.ndarray]], float]:
    """(rgb, depth metres) of the frames of one sequence folder, and its fx (px).

    Frames are listed by ingest's own rules (:func:`autograsp.io.recording.validate_sequence` without
    decoding: ``N.png`` in numeric order, ``.PNG`` too, headers checked); only the first ``max_frames`` (None:
    all) are read. Depth decoded by the camera.json's ``depth_encoding`` (``io/depthcodec.py``)."""
    seq = Path(seq_dir)
    sq = validate_sequence(seq, decode=False)
    enc = json.loads((seq / "camera.json").read_text(encoding="utf-8"))
    nums = sq.numbers if max_frames is None else sq.numbers[: max(int(max_frames), 0)]
    frames = []
    for k in nums:
        raw = read_depth_raw(sq.depth[k])
        frames.append((read_rgb(sq.rgb[k]), decode_depth(raw, enc, where=str(seq / "camera.json"))))
    return frames, sq.camera.fx


def calibrate_recording(
    recording, k: float, min_change_m: float, max_frames: int | None = None
) -> dict[str, Calibration]:
    """:func:`calibrate_pairs` on every sequence of a recording (a sequence folder or a raw_dir).

    Returns ``{"<split>/<seq>": Calibration}`` (the key is the folder name alone for a sequence folder).
    ``max_frames`` reads only the first frames of each sequence (None: all).
    """
    rec = Path(recording)
    out = {}
    for seq in _sequences(rec):
        frames, fx = read_sequence_frames(seq, max_frames)
        key = seq.name if seq == rec else f"{seq.parent.name}/{seq.name}"
        if len(frames) < 2:
            raise BadInput(f"{seq}: {len(frames)} frame(s); calibration needs at least 2")
        out[key] = calibrate_pairs(frames, k, min_change_m, fx=fx)
    return out


def pooled_k(cals: dict[str, Calibration], share: float = K_POOL_SHARE) -> float:
    """One ``diff.k`` for several sequences: the largest k that keeps the 2x margin under the smallest change
    on at least ``share`` of the pairs, each sequence's suggested k counting once per pair.

    A sequence's k is the most it tolerates (a larger k loses the rims of the lowest objects there), so the
    maximum over sequences, the old pooling, broke the margin on every noisier sequence; the minimum lets one
    bad sequence (a noisier spot, a failed recording) set k for all and flood the others with static change.

    >>> from types import SimpleNamespace as S
    >>> pooled_k({"a": S(k=4.0, motion_px=(0,) * 9), "b": S(k=3.0, motion_px=(0,) * 9), "c": S(k=2.5, motion_px=(0,))})
    3.0
    """
    ks = np.sort(np.concatenate([np.full(max(len(c.motion_px), 1), c.k) for c in cals.values()]))
    return float(ks[int(np.floor((1.0 - share) * len(ks) + 1e-9))])


def pooled_snippet(cals: dict[str, Calibration]) -> dict:
    """One params snippet for several sequences: ``diff.k`` by :func:`pooled_k`; every other key the most
    demanding value over the sequences (the highest threshold and QA limit: what the noisiest one needs)."""
    snips = [c.snippet() for c in cals.values()]
    out = {blk: dict(snips[0][blk]) for blk in snips[0]}
    for s in snips[1:]:
        for blk, kv in s.items():
            for key, v in kv.items():
                out[blk][key] = max(out[blk][key], v)
    out["diff"]["k"] = _r(pooled_k(cals))
    return out


def write_snippet(path, snippet: dict, header: str) -> None:
    """Write the snippet as YAML with a comment header, atomically (:func:`autograsp.io.atomic.write_text_atomic`)."""
    text = "".join(f"# {line}\n" for line in header.splitlines()) + yaml.safe_dump(snippet, sort_keys=False)
    write_text_atomic(path, text)
