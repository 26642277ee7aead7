"""The labelling chain: masks -> grasps -> ablate -> propagate -> QA, in one place.

The three stages run one step each on the tables of the step before (masks and grasps:
:mod:`autograsp.label.steps`; qa: :func:`label_qa`); :func:`label_recording` runs the same steps in
memory, for ``autograsp label`` and the benches, so their tables are the pipeline's rows.
"""

from __future__ import annotations

from dataclasses import dataclass

import pandas as pd

from autograsp.config import Params, QAParams
from autograsp.io import schemas
from autograsp.label.ablate import truth_keep
from autograsp.label.steps import label_grasps, label_masks
from autograsp.qa import qa_reasons


@dataclass(frozen=True)
class Labels:
    """The tables of one labelling run (:mod:`autograsp.io.schemas`): PAIRS, GRASPS, SPINES and QA."""

    pairs: pd.DataFrame
    grasps: pd.DataFrame
    spines: pd.DataFrame
    qa: pd.DataFrame


def label_qa(
    pairs: pd.DataFrame, spines: pd.DataFrame, qa: QAParams, rejects: dict[str, str] | None, ablate: str
) -> pd.DataFrame:
    """Step 3, the qa stage's verdicts: :func:`autograsp.qa.qa_reasons` with the manual ``rejects``
    (pair_id -> reason), and with ``grasps.ablate`` ``qa`` the kept set replaced by the true one
    (:func:`autograsp.label.ablate.truth_keep`, at ``qa.bad_iou``).

    Returns
    -------
    pandas.DataFrame
        The QA table (:data:`autograsp.io.schemas.QA`), one row per pair.
    """
    out = qa_reasons(pairs, spines, qa, rejects)
    if ablate == "qa":
        out = truth_keep(out, pairs, qa.bad_iou)
    return out


def label_recording(
    frames: pd.DataFrame, root, p: Params, mask_dir, rejects: dict[str, str] | None = None, workers: int = 1
) -> Labels:
    """The whole chain on the frames of one or more recordings, as ``dvc repro qa`` runs it.

    Parameters
    ----------
    frames : pandas.DataFrame
        The FRAMES table (:data:`autograsp.io.schemas.FRAMES`), paths relative to ``root``.
    root : str or Path
        The folder the table's paths are relative to.
    p : autograsp.config.Params
        The params (blocks ``diff``, ``refine``, ``grasps``, ``qa`` are read).
    mask_dir : str or Path
        Where the mask PNGs go.
    rejects : dict, optional
        Manual rejects, pair_id -> reason (``qa/rejects.csv``).
    workers : int
        Worker processes; the output does not depend on it.

    Returns
    -------
    Labels
        The PAIRS, GRASPS, SPINES and QA tables; with no pair at all (one frame per sequence) the last
        three are empty.
    """
    pairs = label_masks(frames, root, p.diff, p.refine, mask_dir, workers)
    if pairs.empty:
        return Labels(pairs, schemas.empty(schemas.GRASPS), schemas.empty(schemas.SPINES), schemas.empty(schemas.QA))
    grasps, spines = label_grasps(pairs, frames, root, p.diff, p.grasps, workers)
    qa = label_qa(pairs, spines, p.qa, rejects, p.grasps.ablate)
    return Labels(pairs, grasps, spines, qa)
