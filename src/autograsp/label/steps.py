"""The labelling chain's steps before QA: masks, then grasps (ablated, propagated).

The masks and grasps stages each run one step on the tables of the step before; ``label/chain.py``
runs them in memory, then QA, for ``autograsp label`` and the benches. One function per step, so the
stages and the in-memory chain cannot drift apart (``autograsp label`` once skipped propagation).

This module imports nothing of QA: a stage's code deps (dvc.yaml) are what its step imports.
"""

from __future__ import annotations

import pandas as pd

from autograsp.config import DiffParams, GraspParams, RefineParams
from autograsp.label.ablate import ablate_grasps
from autograsp.label.batch import compute_grasps, compute_masks
from autograsp.label.propagate import propagate_labels


def label_masks(
    frames: pd.DataFrame, root, diff: DiffParams, refine: RefineParams, mask_dir, workers: int
) -> pd.DataFrame:
    """Step 1, the masks stage: every consecutive pair's removed-object mask -> the PAIRS table.

    Parameters
    ----------
    frames : pandas.DataFrame
        The FRAMES table (:data:`autograsp.io.schemas.FRAMES`), paths relative to ``root``.
    root : str or Path
        The folder the table's paths are relative to.
    diff, refine : autograsp.config.DiffParams, RefineParams
        The ``diff`` and ``refine`` params.
    mask_dir : str or Path
        Where the mask PNGs go (``<pair_id>.png``, 0/255 uint8).
    workers : int
        Worker processes; the output does not depend on it.

    Returns
    -------
    pandas.DataFrame
        The PAIRS table (:func:`autograsp.label.batch.compute_masks`).
    """
    return compute_masks(frames, root, diff, refine, mask_dir, workers=workers)


def label_grasps(
    pairs: pd.DataFrame, frames: pd.DataFrame, root, diff: DiffParams, grasps: GraspParams, workers: int
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Step 2, the grasps stage: rectangles and spine per mask, the ``grasps.ablate`` swap (not ``qa``:
    that one is QA's), and with ``grasps.propagate`` each label also on the earlier frames where its log
    was provably free (judged with the ``diff`` threshold).

    Parameters
    ----------
    pairs, frames : pandas.DataFrame
        The PAIRS table of :func:`label_masks` and the FRAMES table, paths relative to ``root``.
    root : str or Path
        The folder the tables' paths are relative to.
    diff : autograsp.config.DiffParams
        The ``diff`` params (propagation's change threshold).
    grasps : autograsp.config.GraspParams
        The ``grasps`` params.
    workers : int
        Worker processes; the output does not depend on it.

    Returns
    -------
    rects : pandas.DataFrame
        The GRASPS table (:data:`autograsp.io.schemas.GRASPS`), ``removal_rank`` 0 on the pairs' own
        frames, k - j on a frame j a label of pair k was propagated to.
    spines : pandas.DataFrame
        The SPINES table (:data:`autograsp.io.schemas.SPINES`).
    """
    rects, spines = compute_grasps(pairs, frames, root, grasps, workers=workers)
    if grasps.ablate != "none":
        rects = ablate_grasps(rects, pairs, frames, root, grasps.ablate, grasps.open_margin, grasps.per_object)
    if grasps.propagate:
        rects = propagate(rects, pairs, frames, root, diff, grasps, workers)
    else:
        rects = rects.assign(removal_rank=0)
    return rects, spines


def propagate(
    rects: pd.DataFrame,
    pairs: pd.DataFrame,
    frames: pd.DataFrame,
    root,
    diff: DiffParams,
    grasps: GraspParams,
    workers: int,
) -> pd.DataFrame:
    """Propagation as the grasps stage runs it: :func:`autograsp.label.propagate.propagate_labels` with
    ``grasps.propagate_margin_m``, ``propagate_noise_px``, ``propagate_bumps``, ``propagate_guard`` and
    ``propagate_above_m`` (``rects``: rows of removal rank 0)."""
    return propagate_labels(
        rects,
        pairs,
        frames,
        root,
        diff,
        grasps.propagate_margin_m,
        grasps.propagate_noise_px,
        workers=workers,
        bumps=grasps.propagate_bumps,
        above_m=grasps.propagate_above_m if grasps.propagate_guard != "any" else None,
    )
