"""QA verdicts must not flip on the noise a pair itself shows (issue 18; bench/qa_stability.py measures it on data).

The pair: a textured table at 0.8 m, a log taken away, and a camera bump that shows in the colour frames as a
5 px shift and in the depth only as parallax: a strip of the table 10.5 mm closer, just beyond the change
threshold (k sqrt(2) sigma + quantum, about 9 mm here). The depth's own statistics (change away from the mask,
area that came closer) then sit on their thresholds: with the pair's own noise added they fall below them.
"""

import dataclasses
from pathlib import Path

import cv2
import numpy as np
import pandas as pd

from autograsp.config import load_params
from autograsp.label.noise import NOISE_STRIDE, estimate_pair_noise
from autograsp.label.pair import grasp_pair, label_pair
from autograsp.qa import qa_reasons

ROOT = Path(__file__).resolve().parents[1]

H, W, FX, SIGMA, Q = 240, 320, 300.0, 0.0015, 0.001


def _bumped_pair():
    rng = np.random.default_rng(0)
    tex = cv2.GaussianBlur(rng.integers(0, 255, (H + 40, W + 40)).astype(np.float32), (0, 0), 2.0)
    tex = cv2.normalize(tex, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
    rgb = [np.dstack([tex[20 : 20 + H, 20 + dx : 20 + dx + W]] * 3) for dx in (0, 5)]
    before = np.full((H, W), 0.80, np.float32)
    before[100:130, 60:240] = 0.75  # a log 5 cm high, 18 cm long
    after = np.full((H, W), 0.80, np.float32)
    after[:, 264:] -= 0.0105  # parallax of the bump: this strip came 10.5 mm closer
    r = np.random.default_rng(1)

    def sensed(d):
        return (np.round((d + r.standard_normal(d.shape) * SIGMA) / Q) * Q).astype(np.float32)

    return sensed(before), sensed(after), rgb


def _perturbed(d, noise, rng):
    """The pair's own noise added: N(0, sigma(z)) in whole quanta (bench/qa_stability.perturb, no flicker)."""
    n = Q * np.round(rng.standard_normal(d.shape) * noise.sigma(d) / Q)
    return np.where(d > 0, d + n, 0).astype(np.float32)


def _verdicts(p, k=3):
    before, after, rgb = _bumped_pair()
    noise = estimate_pair_noise(before, after, p.diff.k, stride=NOISE_STRIDE)
    pairs, spines = [], []
    for t in range(k + 1):
        rng = np.random.default_rng([7, t])
        b, a = (before, after) if t == 0 else (_perturbed(before, noise, rng), _perturbed(after, noise, rng))
        rm, st, ms = label_pair(b, a, rgb[0], rgb[1], p.diff, p.refine, FX, FX)
        _, sp = grasp_pair((rm.mask * 255).astype(np.uint8), rm.bbox, b, FX, p.grasps)
        pid = f"train/s{t}/0000"  # one sequence each: no sequence median is shared
        pairs.append(dict(pair_id=pid, split="train", sequence=f"s{t}", error="", **st, **ms))
        spines.append(dict(pair_id=pid, **sp))
    return pd.DataFrame(pairs), pd.DataFrame(spines)


def test_a_bumped_pair_near_the_depth_thresholds_keeps_its_verdict_under_its_own_noise():
    p = load_params(ROOT / "params.yaml")
    pairs, spines = _verdicts(p)
    # the pair is near the depth's thresholds: its own statistics cross them under its own noise
    out = pairs["outside_change_share"].to_numpy()
    assert out[0] > p.qa.max_outside_change and (out[1:] < p.qa.max_outside_change).all(), out
    assert (pairs["motion_px"] == 0).all()  # the depth does not verify the bump: only the fit sees it
    old = qa_reasons(pairs, spines, dataclasses.replace(p.qa, max_motion_fit_px=float("inf")))
    assert old["keep"].nunique() == 2, old  # the rules without the fit: the verdict flips
    qa = qa_reasons(pairs, spines, p.qa)
    assert not qa["keep"].any(), qa  # rejected every time, the camera moved every time
    assert all("camera_moved" in r.split(";") for r in qa["reasons"]), qa
