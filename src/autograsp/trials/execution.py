"""Running the trials: one trial per policy on each selected test frame's rebuilt pile, and clearing
runs (pick -> re-render -> predict -> pick) on whole test piles; the outcome table
(:data:`autograsp.io.schemas.TRIAL_OUTCOMES`)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from autograsp.core import rect as R
from autograsp.config import GripperParams, TrialsParams
from autograsp.io.camera import read_camera
from autograsp.io.depthcodec import decode_depth
from autograsp.io.images import read_depth_raw, read_rgb
from autograsp.io.schemas import TRIAL_OUTCOMES, empty
from autograsp.core.keys import frame_key, keys_of
from autograsp.scene.grasp3d import grasp_3d
from autograsp.sim.gripper import TrialOutcome, camera_grasp_to_world, execute_grasp
from autograsp.sim.rebuild import PileDynamics, RebuiltPile, instance_iou, load_frame, pile_textures, render_ids
from autograsp.trials.policies import POLICIES, Policy, View, make_policies
from autograsp.trials.summary import summarise


def failure_kind(o: TrialOutcome) -> str:
    """'' on success, else ``collision`` (descent blocked), ``slipped``, ``timeout`` or ``missed``."""
    if o.success:
        return ""
    if o.reason == "timeout":
        return "timeout"
    if o.collision_on_approach:
        return "collision"
    return "slipped" if o.slipped else "missed"


def _row(rect, score, target_id: int, o: TrialOutcome | None, failure: str, reason: str) -> dict:
    r = np.full(5, np.nan) if rect is None else np.asarray(rect, float)
    row = dict(zip(R.COLUMNS, map(float, r)), score=float(score), target_id=int(target_id))
    if o is None:
        return {
            **row,
            "success": False,
            "intended": False,
            "lifted_id": -1,
            "collision_on_approach": False,
            "collided_with": -1,
            "slipped": False,
            "n_disturbed": 0,
            "disturbed": "",
            "n_steps": 0,
            "failure": failure,
            "reason": reason,
            "opening_m": float("nan"),
            "opening_clipped": False,
        }
    return {
        **row,
        "success": bool(o.success),
        "intended": bool(o.success and o.lifted_id == target_id),
        "lifted_id": int(o.lifted_id),
        "collision_on_approach": bool(o.collision_on_approach),
        "collided_with": int(o.collided_with),
        "slipped": bool(o.slipped),
        "n_disturbed": len(o.disturbed),
        "disturbed": ",".join(map(str, o.disturbed)),
        "n_steps": int(o.n_steps),
        "failure": failure_kind(o),
        "reason": o.reason,
        "opening_m": float(o.opening_m),
        "opening_clipped": bool(o.opening_clipped),
    }


def target_of(rect, ids: np.ndarray) -> int:
    """The instance id (H, W mask) under a rectangle's centre, 0 outside the image or without a rect."""
    if rect is None:
        return 0
    x, y = int(round(rect[0])), int(round(rect[1]))
    H, W = ids.shape
    return int(ids[y, x]) if 0 <= x < W and 0 <= y < H else 0


def attempt(
    pile: RebuiltPile, rect, score: float, view: View, spec: GripperParams, target_id: int
) -> tuple[dict, TrialOutcome | None]:
    """Execute ``rect`` in ``pile`` (px -> camera 3-D -> world -> gripper); the outcome row (``TRIAL_OUTCOMES``
    columns from x to opening_clipped) and the gripper's outcome (None when no trial could run)."""
    if rect is None:
        return _row(None, score, 0, None, "no_grasp", "the policy gave no grasp"), None
    g3 = grasp_3d(rect, view.depth_m, view.camera)
    if g3 is None or not g3["opening_m"] > 0:
        return _row(rect, score, target_id, None, "no_depth", "no depth reading at the grasp centre"), None
    center, axis, opening, ray = camera_grasp_to_world(g3, view.T_world_camera)
    o = execute_grasp(pile.client, spec, center, axis, opening, ray, pile.body_of)
    return _row(rect, score, target_id, o, "", ""), o


def read_depth_m(path, camera_json) -> np.ndarray:
    """A recording's depth PNG in metres (float32, 0 = no reading), decoded as its camera.json says
    (:func:`autograsp.io.camera.read_camera`'s checks, then ``io/depthcodec.decode_depth``). BadInput names
    the file."""
    enc = read_camera(camera_json).to_dict()  # first: a bad camera.json is named before the PNG is read
    return decode_depth(read_depth_raw(path), enc, where=str(path))


def why_no_trials(frames: pd.DataFrame, manual: pd.DataFrame, tp: TrialsParams) -> tuple[str, str]:
    """Why there are no frame trials and why no clearing runs (``""`` where there are some): the trials
    rebuild scenes from simulation truth, so a real recording (truth/ absent) has none."""
    test = frames[frames["split"] == "test"]
    truth = test[(test["objects_path"] != "") & (test["seg_path"] != "")]
    if not len(test):
        both = "no test split in the recordings"
        return both, both
    if not len(truth):
        both = "no simulation truth (truth/ absent): the trials rebuild the test scenes from it"
        return both, both
    labelled = set(keys_of(manual)) if len(manual) else set()
    frame_why = (
        "trials.max_frames is 0"
        if tp.max_frames == 0
        else ""
        if set(keys_of(truth)) & labelled
        else "no test frame with truth has a manual label (the oracle's)"
    )
    pile_why = (
        "trials.clearing_piles is 0"
        if tp.clearing_piles == 0
        else ""
        if (truth["frame"] == 0).any()
        else "no test frame 0 with truth (a pile is cleared from it)"
    )
    return frame_why, pile_why


def select_frames(frames: pd.DataFrame, manual: pd.DataFrame, max_frames: int) -> pd.DataFrame:
    """The test frames tried: split ``test``, with truth and at least one manual rectangle, in key order;
    at most ``max_frames`` of them, evenly spread (``linspace`` over the sorted keys)."""
    f = frames[(frames["split"] == "test") & (frames["objects_path"] != "") & (frames["seg_path"] != "")]
    labelled = set(keys_of(manual)) if len(manual) else set()
    f = f.assign(frame_key=keys_of(f))
    f = f[f["frame_key"].isin(labelled)].sort_values("frame_key").reset_index(drop=True)
    if len(f) > max_frames:
        idx = np.unique(np.round(np.linspace(0, len(f) - 1, max_frames)).astype(int)) if max_frames else []
        f = f.iloc[idx].reset_index(drop=True)
    return f


class _Textures:
    """Per-sequence textures (``pile_textures``), drawn once."""

    def __init__(self, seed: int):
        self.seed, self._cache = seed, {}

    def __call__(self, split: str, seq: str, seq_dir: Path):
        if (split, seq) not in self._cache:
            obj = pd.read_parquet(seq_dir / "truth" / "objects.parquet")
            kinds = dict(zip(obj["log_id"].astype(int), obj["kind"])) if "kind" in obj else None
            self._cache[(split, seq)] = pile_textures(self.seed, split, seq, int(obj["log_id"].max()), kinds)
        return self._cache[(split, seq)]


def _frame_jobs(selected, manual, root: Path, policies, tp: TrialsParams, seed: int, dyn) -> tuple[list, list]:
    """:func:`frame_trials`' physics jobs (one per policy and frame, the grasp chosen here) and what each row
    of the table needs beside the job's outcome."""
    man = dict(list(manual.groupby(np.array(keys_of(manual), dtype=object)))) if len(manual) else {}
    jobs, meta = [], []
    n_figure = 0
    for fr in selected.itertuples(index=False):
        key = frame_key(fr.split, fr.sequence, fr.frame)
        seq_dir = (root / fr.rgb_path).parent.parent
        objs, cam, seg = load_frame(seq_dir, int(fr.frame))
        free = dict(zip(objs["log_id"].astype(int), objs["free"].astype(bool))) if "free" in objs else {}
        view = View(
            read_rgb(root / fr.rgb_path),
            read_depth_m(root / fr.depth_path, seq_dir / "camera.json"),
            cam.intr,
            np.asarray(cam.T_world_camera, float),
            R.from_frame(man.get(key, manual.iloc[:0])),
        )
        for i, (name, policy) in enumerate(policies.items()):
            rect, score = policy(view)
            target = target_of(rect, seg)
            figure = name == "detector" and n_figure < tp.figure_trials
            n_figure += figure
            jobs.append(
                dict(
                    seq_dir=str(seq_dir),
                    split=fr.split,
                    sequence=fr.sequence,
                    frame=int(fr.frame),
                    rect=rect,
                    score=score,
                    depth_m=view.depth_m,
                    camera=view.camera,
                    T=view.T_world_camera,
                    gripper=tp.gripper,
                    target=target,
                    seed=seed,
                    dyn=dyn,
                    iou=i == 0,
                    figure=figure,
                )
            )
            meta.append(
                dict(
                    key=key,
                    name=name,
                    n=len(objs),
                    target=target,
                    free=bool(free.get(target, False)),
                    rgb=view.rgb if figure else None,
                    rect=rect,
                )
            )
    return jobs, meta


def frame_trials(
    selected: pd.DataFrame,
    manual: pd.DataFrame,
    root,
    policies: dict[str, Policy],
    tp: TrialsParams,
    seed: int,
    dyn: PileDynamics,
    log=lambda *_: None,
    workers: int = 1,
) -> tuple[pd.DataFrame, list[dict]]:
    """One trial per policy and selected frame, each on a fresh rebuild of the frame.

    The policies choose their grasps in this process, frame by frame (the detector's predictions do not
    depend on ``workers``); the physics of the trials (rebuild, descent, close, lift, hold: about 3 s a
    trial here) runs in ``workers`` processes, each trial on its own rebuild, so the table is the same
    for any number of workers (``tests/test_trials.py``).

    Parameters
    ----------
    selected : DataFrame
        Rows of data/frames.parquet (``select_frames``), paths relative to ``root``.
    manual : DataFrame
        data/manual.parquet (the oracle's rectangles).
    root : path
        Where the frames' paths start.
    policies : dict
        ``make_policies``.
    tp : TrialsParams
    seed : int
        The simulation seed (textures of the re-rendered figure frames).
    dyn : PileDynamics
    workers : int
        Processes for the physics (``trials.workers``); 1 runs them here.

    Returns
    -------
    table : DataFrame
        ``TRIAL_OUTCOMES`` rows with ``mode = "frame"``.
    figure : list of dict
        For the first ``tp.figure_trials`` detector trials: ``key``, ``before`` (recorded RGB), ``after``
        (the rebuilt scene rendered at the end of the hold), ``rect``, ``success``.
    """
    jobs, meta = _frame_jobs(selected, manual, Path(root), policies, tp, seed, dyn)
    if workers > 1 and len(jobs) > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(min(workers, len(jobs))) as ex:
            results = list(ex.map(_trial_job, jobs, chunksize=1))
    else:
        results = [_trial_job(j) for j in jobs]
    rows, figure = [], []
    iou = float("nan")
    for m, (row, iou_k, after) in zip(meta, results):
        if not math.isnan(iou_k):
            iou = iou_k  # the frame's first trial measures the rebuild
        if after is not None:
            figure.append(dict(key=m["key"], before=m["rgb"], after=after, rect=m["rect"], success=row["success"]))
        rows.append(
            dict(
                mode="frame",
                policy=m["name"],
                frame_key=m["key"],
                pick=-1,
                n_logs=m["n"],
                **row,
                target_free=m["free"],
                rebuild_iou=iou,
            )
        )
        if m["name"] == list(policies)[-1]:
            log(
                f"{m['key']}: "
                + ", ".join(f"{r['policy']} {'ok' if r['success'] else r['failure']}" for r in rows[-len(policies) :])
            )
    return _table(rows), figure


_TEXTURES: dict = {}  # per process: a sequence's textures, drawn once


def _trial_job(job: dict) -> tuple[dict, float, np.ndarray | None]:
    """One frame trial on a fresh rebuild (a worker's unit): the outcome row, the rebuild's IoU with the
    recorded instance mask when ``job["iou"]`` (else NaN), the rendered scene after the hold when
    ``job["figure"]`` (else None)."""
    seq_dir = Path(job["seq_dir"])
    objs, cam, seg = load_frame(seq_dir, job["frame"])
    tk = (job["seed"], job["split"], job["sequence"])
    if tk not in _TEXTURES:
        _TEXTURES[tk] = _Textures(job["seed"])(job["split"], job["sequence"], seq_dir)
    ground, tex = _TEXTURES[tk]
    view = View(None, job["depth_m"], job["camera"], job["T"], np.zeros((0, 5)))
    pile = RebuiltPile(objs, job["dyn"], ground, tex)
    try:
        iou = float("nan")
        if job["iou"]:
            vis = instance_iou(render_ids(pile.client, cam, pile.body_of), seg)
            iou = min(vis.values()) if vis else float("nan")
        row, _ = attempt(pile, job["rect"], job["score"], view, job["gripper"], job["target"])
        after = pile.render(cam)[0] if job["figure"] else None
    finally:
        pile.close()
    return row, iou, after


def clear_pile(
    seq_dir, split: str, seq: str, policy_name: str, policy: Policy, tp: TrialsParams, seed: int, dyn: PileDynamics
) -> pd.DataFrame:
    """Clear one recorded pile from its frame 0 with ``policy``: pick -> re-render -> predict -> pick.

    Stops when the scene is empty, after ``tp.max_failures`` failed picks in a row, or after
    ``ceil(tp.max_picks_per_log x logs)`` picks. A successful pick takes the lifted log out of the scene;
    after every pick the pile settles (``LogPile.settle``). Returns ``TRIAL_OUTCOMES`` rows (``mode = "clearing"``).
    """
    seq_dir = Path(seq_dir)
    objs, cam, _ = load_frame(seq_dir, 0)
    ground, tex = _Textures(seed)(split, seq, seq_dir)
    key = frame_key(split, seq, 0)
    max_picks = math.ceil(tp.max_picks_per_log * len(objs))
    T = np.asarray(cam.T_world_camera, float)
    rows = []
    pile = RebuiltPile(objs, dyn, ground, tex)
    try:
        fails = 0
        while pile.present and fails < tp.max_failures and len(rows) < max_picks:
            rgb, depth, ids = pile.render(cam)
            view = View(rgb, depth, cam.intr, T, np.zeros((0, 5)))
            rect, score = policy(view)
            n = len(pile.present)
            row, o = attempt(pile, rect, score, view, tp.gripper, target_of(rect, ids))
            rows.append(
                dict(
                    mode="clearing",
                    policy=policy_name,
                    frame_key=key,
                    pick=len(rows),
                    n_logs=n,
                    **row,
                    target_free=False,
                    rebuild_iou=float("nan"),
                )
            )
            if o is not None and o.success:
                pile.remove(o.lifted_id)
                fails = 0
            else:
                fails += 1
            pile.settle(seconds=0.5, max_seconds=2.0)
    finally:
        pile.close()
    return _table(rows)


def _table(rows: list[dict]) -> pd.DataFrame:
    if not rows:
        return empty(TRIAL_OUTCOMES)
    return pd.DataFrame(rows)[list(TRIAL_OUTCOMES)]


def clearing_policies(tp: TrialsParams) -> tuple[str, ...]:
    """The policies that clear piles: the detector, and the naive baseline with ``tp.clear_naive`` (the
    oracle's labels exist only for the recorded frames)."""
    return ("detector", "naive") if tp.clear_naive else ("detector",)


def _clear_job(job: dict) -> pd.DataFrame:
    """One clearing run in a worker process: the detector loaded from its file, on ``threads`` threads."""
    import torch

    from autograsp.model.predict import Detector

    torch.set_num_threads(job["threads"])
    det = Detector.load(job["detector_path"]) if job["name"] == "detector" else None
    policy = make_policies([job["name"]], job["tp"], det)[job["name"]]
    return clear_pile(
        job["seq_dir"], job["split"], job["sequence"], job["name"], policy, job["tp"], job["seed"], PileDynamics()
    )


def run_trials(
    frames: pd.DataFrame,
    manual: pd.DataFrame,
    root,
    tp: TrialsParams,
    seed: int,
    detector=None,
    log=lambda *_: None,
    policies=POLICIES,
    detector_path=None,
    workers: int = 1,
) -> tuple[pd.DataFrame, dict, list[dict]]:
    """Frame trials of ``policies`` (each test frame tried) and clearing runs (``clearing_policies``).

    Parameters
    ----------
    frames, manual : DataFrame
        data/frames.parquet and data/manual.parquet (paths relative to ``root``).
    root : path
    tp : TrialsParams
    seed : int
        The simulation's top-level seed (the re-rendered scenes' textures, ``pile_textures``).
    detector : model.predict.Detector, optional
        Needed when a policy is ``"detector"``.
    policies : tuple of str
        Of ``POLICIES``; the stage runs all three (tests may leave the detector out).
    detector_path : path, optional
        The detector's file: with ``workers`` > 1 the clearing runs (which predict after every pick) go to
        worker processes that load it, each on ``tp.threads`` threads; without it they run here.
    workers : int
        Processes for the trials' physics and the clearing runs (``trials.workers``). The outcomes do not
        depend on it: the frame trials' grasps are chosen here, and each clearing run is one process's.

    Returns
    -------
    table : DataFrame (``TRIAL_OUTCOMES``), frame trials first, then the clearing picks.
    summary : dict (``summarise``).
    figure : list of dict (``frame_trials``).
    """
    dyn = PileDynamics()
    pols = make_policies(policies, tp, detector)
    selected = select_frames(frames, manual, tp.max_frames)
    ft, figure = frame_trials(selected, manual, root, pols, tp, seed, dyn, log, workers=workers)
    parts = [ft]
    names = [c for c in clearing_policies(tp) if c in policies]
    test0 = frames[(frames["split"] == "test") & (frames["frame"] == 0) & (frames["objects_path"] != "")]
    test0 = test0.sort_values("sequence").head(tp.clearing_piles)
    jobs = [
        dict(
            seq_dir=str((Path(root) / fr.rgb_path).parent.parent),
            split=fr.split,
            sequence=fr.sequence,
            name=name,
            tp=tp,
            seed=seed,
            threads=tp.threads,
            detector_path=str(detector_path),
        )
        for fr in test0.itertuples(index=False)
        for name in names
    ]
    if workers > 1 and detector_path is not None and len(jobs) > 1:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        # spawned, not forked: a fork of a process whose torch already ran its thread pool can hang
        with ProcessPoolExecutor(min(workers, len(jobs)), mp_context=mp.get_context("spawn")) as ex:
            cleared = list(ex.map(_clear_job, jobs, chunksize=1))
    else:
        cpols = make_policies(names, tp, detector)
        cleared = [
            clear_pile(j["seq_dir"], j["split"], j["sequence"], j["name"], cpols[j["name"]], tp, seed, dyn)
            for j in jobs
        ]
    for j, c in zip(jobs, cleared):
        log(
            f"clearing {j['split']}/{j['sequence']} with {j['name']}: {int(c['success'].sum())} of "
            f"{int(c['n_logs'].iloc[0]) if len(c) else 0} logs in {len(c)} picks"
        )
        parts.append(c)
    table = pd.concat([p for p in parts if len(p)], ignore_index=True) if any(len(p) for p in parts) else ft
    frame_why, pile_why = why_no_trials(frames, manual, tp)
    return (
        table,
        summarise(table, policies, tuple(names), frame_why or "no frame trials", pile_why or "no clearing runs"),
        figure,
    )


__all__ = [
    "failure_kind",
    "target_of",
    "attempt",
    "read_depth_m",
    "why_no_trials",
    "select_frames",
    "frame_trials",
    "clear_pile",
    "clearing_policies",
    "run_trials",
]
