"""What the trials measured: reports/trials.json (success rates, failure shares, clearance; ``None``
with a ``<key>_reason`` where nothing was tried) and the before / after figure."""

from __future__ import annotations

import json
import math

import pandas as pd
from scipy.stats import binomtest

from autograsp.io.atomic import atomic_path


#: why a trial failed (column ``failure``; "" on success)
FAILURES = ("no_grasp", "no_depth", "collision", "missed", "slipped", "timeout")


def _rate(s: pd.Series):
    return float(s.astype(float).mean()) if len(s) else None


def wilson_ci(k: int, n: int, level: float = 0.95) -> list[float] | None:
    """Wilson score interval of a proportion k / n: ``[low, high]`` in [0, 1], None when n = 0.

    Unlike the normal approximation it stays inside [0, 1] and is not empty at 0 or n successes, which is
    where the trials' rates often sit (19 / 20, 0 / 20).

    >>> [round(v, 3) for v in wilson_ci(19, 20)]
    [0.764, 0.991]
    >>> [round(v, 3) for v in wilson_ci(0, 20)]
    [0.0, 0.161]
    """
    if n <= 0:
        return None
    ci = binomtest(int(k), int(n)).proportion_ci(confidence_level=level, method="wilson")
    return [float(ci.low), float(ci.high)]


def _with_ci(out: dict, key: str, hits, n: int) -> None:
    """``out[key]`` = hits / n (None when n = 0) and ``out[key + '_ci']`` its 95 % Wilson interval."""
    out[key] = float(hits) / n if n else None
    out[f"{key}_ci"] = wilson_ci(int(hits), n)


def summarise(
    table: pd.DataFrame,
    policies,
    clearing_policies,
    why_no_frames: str = "no frame trials",
    why_no_piles: str = "no clearing runs",
) -> dict:
    """reports/trials.json: success rates, failure shares, clearance. None where there were no trials,
    with a sibling ``<key>_reason``: ``why_no_frames`` / ``why_no_piles`` (:func:`why_no_trials`) when
    there were no frame trials / clearing runs at all, else what was missing for that key.

    Keys: ``n_trials`` (frame trials), ``n_frames``, ``grasp_success_rate`` (the detector's top-1),
    ``oracle_success_rate``, ``naive_success_rate``, ``<policy>_intended_rate`` (lifted the log under the
    grasp centre), ``<policy>_fail_<kind>`` for each kind of ``FAILURES`` (share of that policy's frame
    trials), ``<policy>_disturbed_per_trial``; clearing: ``clearance_rate`` and ``picks_per_log`` (the
    detector), ``<policy>_clearance_rate``, ``<policy>_picks_per_log``, ``n_piles``, ``n_clearing_picks``.
    Beside every rate (a share of trials, or of the piles' logs for clearance) ``<key>_ci``: its 95 % Wilson
    interval ``[low, high]`` (:func:`wilson_ci`; the logs of one pile are not independent trials, so the
    clearance interval is optimistic), None where the rate is.
    """
    ft = table[table["mode"] == "frame"]
    out = {"n_trials": int(len(ft)), "n_frames": int(ft["frame_key"].nunique())}
    for p in policies:
        t = ft[ft["policy"] == p]
        n = len(t)
        _with_ci(out, "grasp_success_rate" if p == "detector" else f"{p}_success_rate", t["success"].sum(), n)
        _with_ci(out, f"{p}_intended_rate", t["intended"].sum(), n)
        out[f"{p}_disturbed_per_trial"] = _rate(t["n_disturbed"])
        for k in FAILURES:
            _with_ci(out, f"{p}_fail_{k}", (t["failure"] == k).sum(), n)
    ct = table[table["mode"] == "clearing"]
    out["n_piles"] = int(ct["frame_key"].nunique())
    out["n_clearing_picks"] = int(len(ct))
    for p in clearing_policies:
        c = ct[ct["policy"] == p]
        logs = int(c.groupby("frame_key")["n_logs"].first().sum()) if len(c) else 0
        removed = int(c["success"].sum())
        ppl = len(c) / removed if removed else None
        _with_ci(out, "clearance_rate" if p == "detector" else f"{p}_clearance_rate", removed, logs)
        out["picks_per_log" if p == "detector" else f"{p}_picks_per_log"] = ppl
    return _with_reasons(out, ft, ct, why_no_frames, why_no_piles)


def _with_reasons(out: dict, ft: pd.DataFrame, ct: pd.DataFrame, why_no_frames: str, why_no_piles: str) -> dict:
    """``<key>_reason`` beside each None of the summary (see :func:`summarise`)."""
    clearing = {k for k in out if k.endswith(("clearance_rate", "picks_per_log"))}
    for k, v in list(out.items()):
        if v is not None or k.endswith("_ci"):
            continue
        if k in clearing:
            p = "detector" if k in ("clearance_rate", "picks_per_log") else k.split("_")[0]
            why = (
                why_no_piles
                if not len(ct)
                else f"no clearing run of {p}"
                if not (ct["policy"] == p).any()
                else "no log removed"
            )
        else:
            why = why_no_frames if not len(ft) else "no frame trials of this policy"
        out[f"{k}_reason"] = why
    return out


def trials_figure(out_png, figure: list[dict]) -> None:
    """Before / after of a few trials: the grasp on the frame the policy saw, then the scene at the end of
    the hold; the grasp and the title in green on success, red on failure. Deterministic PNG."""
    from autograsp.report.viz import _plt, draw_rects

    plt = _plt()
    n = max(len(figure), 1)
    fig, ax = plt.subplots(n, 2, figsize=(8, 3.2 * n), squeeze=False)
    for a in ax.ravel():
        a.axis("off")
    for (a0, a1), item in zip(ax, figure):
        color = (40, 220, 40) if item["success"] else (255, 40, 40)
        before = item["before"] if item["rect"] is None else draw_rects(item["before"], item["rect"][None], color, 2)
        a0.imshow(before)
        a1.imshow(item["after"])
        tc = "green" if item["success"] else "red"
        a0.set_title(f"{item['key']}: before", fontsize=9, color=tc)
        a1.set_title("after: " + ("lifted" if item["success"] else "failed"), fontsize=9, color=tc)
    if not figure:
        ax[0, 0].set_title("no trials")
    fig.tight_layout()
    with atomic_path(out_png, suffix=".tmp.png") as tmp:
        fig.savefig(tmp, dpi=80, metadata={"Software": None})
    plt.close(fig)


def write_summary_json(path, summary: dict) -> None:
    """Write the summary as strict JSON (NaN never appears: missing rates are null), atomically."""
    from autograsp.io.tables import write_json

    clean = {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in summary.items()}
    json.dumps(clean, allow_nan=False)  # raises on anything non-finite left (in a list, say)
    write_json(path, clean)


__all__ = ["FAILURES", "summarise", "trials_figure", "write_summary_json"]
