"""The dvc plots as PNG figures (``reports/figures/``): ``dvc plots show`` writes an HTML page that loads
Vega from a CDN and stays blank offline; these PNGs need nothing.

- :func:`loss_curves_figure`: the training losses dvclive writes (``<plots dir>/metrics/**/<name>.tsv``,
  columns ``step`` and the loss), each raw and as a moving mean.
- :func:`valid_curve_figure`: the detector's valid rate and rectangle precision against the score
  threshold (``reports/plots/valid_vs_threshold.csv``), with the number of candidates.

Figures are drawn with the deterministic Agg setup of :func:`autograsp.report.viz._plt` and saved without a
timestamp or software tag, so the same data gives the same bytes; each PNG is written to a temporary file
in the same folder and renamed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from autograsp.io.atomic import atomic_path
from autograsp.io.images import BadInput


def moving_mean(y, window: int) -> np.ndarray:
    """Trailing moving mean of ``y`` over ``window`` samples (the first ones over what there is).

    >>> moving_mean([1.0, 3.0, 5.0, 7.0], 2).tolist()
    [1.0, 2.0, 4.0, 6.0]
    """
    y = np.asarray(y, float)
    if window <= 1 or len(y) == 0:
        return y.copy()
    c = np.concatenate([[0.0], np.cumsum(y)])
    i = np.arange(1, len(y) + 1)
    lo = np.maximum(i - window, 0)
    return (c[i] - c[lo]) / (i - lo)


def read_dvclive_tsvs(plots_dir) -> dict[str, pd.DataFrame]:
    """The metric curves dvclive wrote under ``plots_dir`` (``metrics/**/*.tsv``).

    Returns metric name (the path below ``metrics/`` without ``.tsv``, e.g. ``train/loss``) -> DataFrame
    with columns ``step`` and ``value``, in name order. BadInput naming the file when one lacks a ``step``
    column or its value column.
    """
    root = Path(plots_dir) / "metrics"
    out = {}
    for f in sorted(root.rglob("*.tsv")):
        df = pd.read_csv(f, sep="\t")
        name = f.stem
        if "step" not in df.columns or name not in df.columns:
            raise BadInput(f"{f}: a dvclive TSV needs columns 'step' and {name!r}, has {list(df.columns)}")
        out[f.relative_to(root).with_suffix("").as_posix()] = pd.DataFrame(
            {"step": df["step"].to_numpy(), "value": df[name].to_numpy(float)}
        )
    return out


def _save(fig, out_png, dpi: int) -> None:
    with atomic_path(out_png) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi, metadata={"Software": None})


def loss_curves_figure(out_png, curves: dict[str, pd.DataFrame], smooth_share: float = 0.02) -> None:
    """One panel per loss curve: the raw values (thin) and a trailing moving mean over ``smooth_share`` of
    the steps (thick). ``curves``: :func:`read_dvclive_tsvs`. No curves: a panel saying so."""
    from autograsp.report.viz import _plt

    plt = _plt()
    names = list(curves)
    cols = min(max(len(names), 1), 3)
    rows = max((len(names) + cols - 1) // cols, 1)
    fig, ax = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.0 * rows), squeeze=False)
    for a in ax.ravel()[len(names) :]:
        a.axis("off")
    if not names:
        ax[0, 0].text(0.5, 0.5, "no training curves", ha="center", va="center")
    for a, name in zip(ax.ravel(), names):
        c = curves[name]
        win = max(int(round(len(c) * smooth_share)), 1)
        a.plot(c["step"], c["value"], color="0.7", lw=0.6)
        a.plot(c["step"], moving_mean(c["value"], win), color="C0", lw=1.6, label=f"mean of {win}")
        a.set_title(name, fontsize=10)
        a.set_xlabel("step")
        a.grid(alpha=0.3)
        a.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    _save(fig, out_png, dpi=90)
    plt.close(fig)


def valid_curve_figure(out_png, curve: pd.DataFrame, score_threshold: float) -> None:
    """Valid rate (and rectangle precision, when present) against the score threshold, candidates on a
    second axis, the params' threshold marked. ``curve``: the table of reports/plots/valid_vs_threshold.csv
    (threshold, valid_rate, rect_precision, n_candidates, ...)."""
    from autograsp.report.viz import _plt

    for col in ("threshold", "valid_rate", "n_candidates"):
        if col not in curve.columns:
            raise BadInput(f"valid-vs-threshold curve: missing column {col!r} (has {list(curve.columns)})")
    plt = _plt()
    fig, a = plt.subplots(figsize=(6.0, 4.0))
    a.plot(curve["threshold"], curve["valid_rate"], "o-", color="C2", label="valid rate")
    for col, colour in (("rect_precision", "C0"), ("rect_precision_free", "C1")):
        if col in curve.columns:
            a.plot(curve["threshold"], curve[col], "s-", color=colour, ms=3, label=col.replace("_", " "))
    a.axvline(score_threshold, color="0.5", ls=":", label=f"inference.score_threshold = {score_threshold:g}")
    a.set_ylim(0, 1)
    a.set_xlabel("score threshold")
    a.set_ylabel("share of candidates")
    a.grid(alpha=0.3)
    b = a.twinx()
    b.plot(curve["threshold"], curve["n_candidates"], "--", color="0.4", lw=1, label="candidates")
    b.set_ylabel("candidates")
    h1, l1 = a.get_legend_handles_labels()
    h2, l2 = b.get_legend_handles_labels()
    a.legend(h1 + h2, l1 + l2, fontsize=8, loc="best")
    a.set_title("detector on the test frames")
    fig.tight_layout()
    _save(fig, out_png, dpi=90)
    plt.close(fig)


def finetune_curve_figure(
    out_png, curve: pd.DataFrame, auto_rate: float | None = None, manual_rate: float | None = None
) -> None:
    """Valid rate (with its 95 % interval) against the manually labelled frames fine-tuned on.

    ``curve``: the table of reports/plots/finetune_curve.csv (``frames``: int, the N of ``finetune.frames``
    with -1 drawn at the number of frames it stands for, given in ``frames_used``; ``valid_rate``,
    ``ci_low``, ``ci_high``: shares). ``auto_rate`` / ``manual_rate``: the auto-only and manual-only
    detectors, drawn as horizontal lines.
    """
    from autograsp.report.viz import _plt

    for col in ("frames_used", "valid_rate", "ci_low", "ci_high"):
        if col not in curve.columns:
            raise BadInput(f"fine-tune curve: missing column {col!r} (has {list(curve.columns)})")
    c = curve.sort_values("frames_used")
    plt = _plt()
    fig, a = plt.subplots(figsize=(6.0, 4.0))
    a.fill_between(c["frames_used"], c["ci_low"], c["ci_high"], color="C0", alpha=0.2, label="95 % interval")
    a.plot(c["frames_used"], c["valid_rate"], "o-", color="C0", label="auto labels, then fine-tuned on N frames")
    for rate, colour, name in ((auto_rate, "C2", "auto labels only"), (manual_rate, "C3", "manual labels only")):
        if rate is not None:
            a.axhline(rate, color=colour, ls="--", lw=1, label=name)
    a.set_xscale("symlog", linthresh=5)
    a.set_xticks(list(c["frames_used"]), [str(int(v)) for v in c["frames_used"]])
    a.set_xlabel("manually labelled train frames N")
    a.set_ylabel("valid rate on the test frames")
    a.grid(alpha=0.3)
    a.legend(fontsize=8, loc="lower right")
    a.set_title("pre-train on auto labels, fine-tune on N manual frames")
    fig.tight_layout()
    _save(fig, out_png, dpi=90)
    plt.close(fig)
