"""`autograsp export rerun`: recordings, masks, labels, QA verdicts and 3-D grasps as one Rerun file (.rrd).

Open it with ``rerun labels.rrd`` (the viewer of the ``viz`` extra, ``pip install 'autograsp[viz]'``). Each
recording ``<split>/<seq>`` is an entity tree of its own, with one tab of the viewer's layout (a 2-D view of
the camera, a 3-D view of the camera frame, the QA log); the timeline ``frame`` runs over its frames. At
frame k, under ``<split>/<seq>``:

- ``camera``: the recording's ``Pinhole`` (intrinsics of the FRAMES table, from its camera.json; static);
  ``camera/rgb`` the frame's PNG as stored; ``camera/depth`` a ``DepthImage`` (the PNG's units, ``meter`` =
  1 / depth_scale_m, or metres where camera.json has a depth offset), which the viewer back-projects to points
  in metres;
- ``camera/mask`` and ``camera/change``: the removal's mask (pair k: the object taken between frames k and
  k + 1) and its depth change of either sign, ``SegmentationImage`` classes 1 and 2;
- ``camera/auto``: the auto labels of frame k (the pair's own and those propagated to it) as closed line
  strips of their corners (:func:`autograsp.core.rect.to_corners`), coloured by the QA verdict of their source pair,
  the reasons as each strip's label; ``camera/manual`` the manual labels; ``camera/detector`` the detector's
  grasps (``--model``);
- ``grasps/auto``, ``grasps/detector``: the same grasps in 3-D, oriented boxes in the camera frame (metres:
  x right, y down, z forward): centre and closing axis from :func:`autograsp.scene.grasp3d.grasp_3d`, half sizes
  opening / 2 along the closing axis, jaw extent / 2 along the jaws, :data:`JAW_THICKNESS_M` / 2 along z;
- ``qa``: a ``TextLog`` of pair k's verdict.

A layer that frame k lacks (no pair after the last frame, no manual label) is cleared at k, so the viewer
never shows an earlier frame's mask or labels on it. rerun-sdk is imported only here, when a file is
written or read (:func:`import_rerun`): the rest of autograsp runs without the extra.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from autograsp.core import rect as R
from autograsp.scene.grasp3d import grasp_3d
from autograsp.io.camera import Camera
from autograsp.io.errors import BadInput

#: what a user without the extra is told (the CLI exits 2 with it)
INSTALL_HINT = "the Rerun export needs rerun-sdk: pip install 'autograsp[viz]' (or pip install rerun-sdk)"
TIMELINE = "frame"
APPLICATION_ID = "autograsp"
#: RGB colours of the layers: auto labels by QA verdict, manual labels, detector grasps
COLOURS = {
    "kept": (40, 200, 60),
    "rejected": (235, 50, 40),
    "no verdict": (170, 170, 170),
    "manual": (60, 140, 255),
    "detector": (255, 190, 0),
}
#: segmentation classes of camera/mask and camera/change
CLASSES = {1: ("removed object (mask)", (255, 0, 200)), 2: ("depth change", (0, 200, 255))}
JAW_THICKNESS_M = 0.01  # the boxes' extent along the camera's z: a nominal finger thickness, for display only
#: the tables read from the data folder: name (its schema in io/schemas.py, upper-cased) -> file; frames is required
TABLES = {
    "frames": "frames.parquet",
    "pairs": "pairs.parquet",
    "grasps": "grasps.parquet",
    "qa": "qa.parquet",
    "manual": "manual.parquet",
}


class MissingExtra(ImportError):
    """rerun-sdk is not installed (the ``viz`` extra); the message says what to install."""


def import_rerun():
    """The ``rerun`` module, or :class:`MissingExtra` saying which package to install."""
    try:
        import rerun
    except ImportError as e:
        raise MissingExtra(INSTALL_HINT) from e
    return rerun


@dataclass(frozen=True)
class Tables:
    """The pipeline's tables (:mod:`autograsp.io.schemas`) an export reads; all but ``frames`` may be empty."""

    frames: pd.DataFrame
    pairs: pd.DataFrame
    grasps: pd.DataFrame
    qa: pd.DataFrame
    manual: pd.DataFrame


def read_tables(data_dir) -> Tables:
    """FRAMES, PAIRS, GRASPS, QA and MANUAL from ``data_dir`` (the pipeline's ``data/``). frames.parquet is
    required (BadInput naming it); a missing other table is an empty one (after ``dvc repro ingest`` only the
    frames are shown)."""
    from autograsp.io import schemas
    from autograsp.io.tables import read_table

    data_dir = Path(data_dir)
    got = {}
    for name, file in TABLES.items():
        path, schema = data_dir / file, getattr(schemas, name.upper())
        if not path.is_file():
            if name == "frames":
                raise BadInput(f"{path}: missing frames table (run `dvc repro ingest`, or give --data)")
            got[name] = schemas.empty(schema)
            continue
        try:
            got[name] = read_table(path, schema)
        except schemas.SchemaError as e:
            raise BadInput(str(e)) from e
        except Exception as e:  # pyarrow raises several types for a file that is not Parquet
            raise BadInput(f"{path}: not a Parquet table ({e})") from e
    return Tables(**got)


def select_sequences(frames: pd.DataFrame, sequences=()) -> list[tuple[str, str]]:
    """The ``(split, sequence)`` recordings to export, in the table's order: all of them, or those named
    ``<split>/<seq>`` or ``<seq>`` (every split's); a name that matches none raises BadInput listing them."""
    known = list(dict.fromkeys(zip(frames["split"], frames["sequence"])))
    if not sequences:
        return known
    out = []
    for name in sequences:
        hit = [k for k in known if name in (f"{k[0]}/{k[1]}", k[1])]
        if not hit:
            raise BadInput(
                f"sequence {name!r}: not in the frames table (known: "
                f"{', '.join(f'{s}/{q}' for s, q in known) or 'none'})"
            )
        out += [k for k in hit if k not in out]
    return out


def closed_strips(rects) -> np.ndarray:
    """(N, 5) rectangles -> (N, 5, 2) closed line strips: the four corners of :func:`autograsp.core.rect.to_corners`
    and the first again."""
    c = R.to_corners(R.as_rects(rects))
    return np.concatenate([c, c[:, :1]], axis=1)


def grasp_boxes(rects, depth_m: np.ndarray, cam: Camera) -> tuple[np.ndarray, dict]:
    """Oriented 3-D boxes of grasps (x, y, theta, w, h in pixels) in the camera frame, metres.

    Returns the indices of the rectangles that have one (:func:`autograsp.scene.grasp3d.grasp_3d` finds a depth
    reading at the centre and a non-zero opening) and ``centers`` (K, 3), ``half_sizes`` (K, 3: opening / 2
    along the closing axis, jaw extent / 2 along the jaws, :data:`JAW_THICKNESS_M` / 2 along z) and
    ``quaternions`` (K, 4, xyzw: the rotation about the camera's z that takes +x to the closing axis; both
    ends of the opening are back-projected at the centre's depth, so the axis lies in the z = const plane).
    """
    keep, centers, half, quats = [], [], [], []
    for i, g in enumerate(R.as_rects(rects)):
        g3 = grasp_3d(g, depth_m, cam)
        if g3 is None:
            continue
        x, y, theta, w, _ = g
        c = np.asarray(g3["center_m"])
        t = np.deg2rad(theta)
        j = np.array([-np.sin(t), np.cos(t)]) * w / 2  # along the jaws, pixels
        jaw_m = float(
            np.linalg.norm(cam.backproject(x + j[0], y + j[1], c[2]) - cam.backproject(x - j[0], y - j[1], c[2]))
        )
        phi = np.arctan2(g3["axis"][1], g3["axis"][0])
        keep.append(i)
        centers.append(c)
        half.append([g3["opening_m"] / 2, jaw_m / 2, JAW_THICKNESS_M / 2])
        quats.append([0.0, 0.0, np.sin(phi / 2), np.cos(phi / 2)])
    shape = lambda a, n: np.asarray(a, float).reshape(-1, n)  # noqa: E731
    return np.asarray(keep, int), {
        "centers": shape(centers, 3),
        "half_sizes": shape(half, 3),
        "quaternions": shape(quats, 4),
    }


def _verdicts(qa: pd.DataFrame) -> dict[str, tuple[str, str]]:
    """pair_id -> (verdict, reasons): ``kept`` or ``rejected``."""
    return {p: ("kept" if k else "rejected", str(r)) for p, k, r in zip(qa["pair_id"], qa["keep"], qa["reasons"])}


def _camera(row) -> Camera:
    return Camera(
        int(row.width),
        int(row.height),
        float(row.fx),
        float(row.fy),
        float(row.cx),
        float(row.cy),
        float(row.depth_scale_m),
        depth_offset_m=float(row.depth_offset_m),
    )


def blueprint(recordings: list[tuple[str, str]]):
    """The viewer's layout: one tab per recording, its camera in 2-D (the RGB under the mask and labels; the
    depth only in 3-D, where it is the point cloud) beside its camera frame in 3-D, the QA log below; the time
    panel's controls only, the other panels collapsed."""
    import rerun.blueprint as rrb

    tabs = [
        rrb.Vertical(
            rrb.Horizontal(
                rrb.Spatial2DView(
                    origin=f"/{s}/{q}/camera", name="camera", contents=["+ $origin/**", "- $origin/depth"]
                ),
                rrb.Spatial3DView(origin=f"/{s}/{q}", name="3-D (camera frame, m)"),
            ),
            rrb.TextLogView(origin=f"/{s}/{q}/qa", name="QA"),
            row_shares=[4, 1],
            name=f"{s}/{q}",
        )
        for s, q in recordings
    ]
    return rrb.Blueprint(
        rrb.Tabs(*tabs),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed"),
    )


def export_rerun(tables: Tables, root, out, *, sequences=(), detector=None) -> dict:
    """Write the .rrd of the recordings (module docstring: the entities).

    Parameters
    ----------
    tables : Tables
        The pipeline's tables (:func:`read_tables`); paths in them are relative to ``root``.
    root : str or Path
        The folder the tables' paths are relative to (the repository root for the default pipeline).
    out : str or Path
        The .rrd to write (its folder is created).
    sequences : sequence of str
        ``<split>/<seq>`` or ``<seq>`` names (:func:`select_sequences`); empty: every recording.
    detector : optional
        Anything with ``predict(rgb, depth_m, camera) -> list of dict`` (x, y, theta, w, h, score), e.g.
        :class:`autograsp.model.predict.Detector`, run with its own settings on every frame.

    Returns
    -------
    dict
        ``recordings``, ``frames``, ``auto`` / ``manual`` / ``detector`` rectangles, ``path``, ``bytes``.
    """
    rr = import_rerun()
    from autograsp.io.atomic import atomic_path

    root, out = Path(root), Path(out)
    recs = select_sequences(tables.frames, sequences)
    n = dict(recordings=len(recs), frames=0, auto=0, manual=0, detector=0)
    with atomic_path(out, ".tmp.rrd") as tmp:  # a failure leaves OUT as it was
        # a fixed recording id and no wall-clock timeline or properties: the content of the file depends only on
        # the inputs (the chunks' row ids are still rerun's own, so the bytes differ from run to run)
        rec = rr.RecordingStream(APPLICATION_ID, recording_id="autograsp-labels", send_properties=False)
        rec.set_log_time_enabled(False)
        rec.save(tmp, default_blueprint=blueprint(recs))
        try:
            _log_recordings(rr, rec, tables, root, recs, detector, n)
            rec.flush()
        finally:
            rec.disconnect()  # closes the file
    return {**n, "path": str(out), "bytes": out.stat().st_size}


def _log_recordings(rr, rec, tables: Tables, root: Path, recs, detector, n: dict) -> None:
    from autograsp.io.depthcodec import decode_linear
    from autograsp.io.images import read_depth_raw, read_rgb

    verdict = _verdicts(tables.qa)
    pairs = tables.pairs.set_index(["split", "sequence", "frame_before"], drop=False).sort_index()
    grasps = {k: g for k, g in tables.grasps.groupby(["split", "sequence", "frame"], sort=False)}
    manual = {k: g for k, g in tables.manual.groupby(["split", "sequence", "frame"], sort=False)}
    context = rr.AnnotationContext(
        [(0, "", (0, 0, 0, 0))]  # class 0 transparent: the RGB shows through
        + [(i, name, col) for i, (name, col) in CLASSES.items()]
    )
    for split, seq in recs:
        base = f"{split}/{seq}"
        fr = tables.frames[(tables.frames["split"] == split) & (tables.frames["sequence"] == seq)]
        fr = fr.sort_values("frame")
        cam = _camera(fr.iloc[0])
        rec.log(base, rr.ViewCoordinates.RDF, static=True)
        rec.log(base, context, static=True)
        rec.log(
            f"{base}/camera",
            rr.Pinhole(
                image_from_camera=cam.K(), resolution=[cam.width, cam.height], camera_xyz=rr.ViewCoordinates.RDF
            ),
            static=True,
        )
        for f in fr.itertuples():
            k = int(f.frame)
            rec.set_time(TIMELINE, sequence=k)
            n["frames"] += 1
            rgb_file = root / f.rgb_path
            try:
                blob = rgb_file.read_bytes()
            except OSError as e:
                raise BadInput(f"{rgb_file}: cannot read the RGB frame ({e.strerror or e})") from e
            rec.log(f"{base}/camera/rgb", rr.EncodedImage(contents=blob, media_type=_media_type(rgb_file)))
            raw = read_depth_raw(root / f.depth_path)
            depth_m = decode_linear(raw, f.depth_scale_m, f.depth_offset_m, f.depth_path)
            if f.depth_offset_m == 0:
                rec.log(f"{base}/camera/depth", rr.DepthImage(raw, meter=1.0 / f.depth_scale_m))
            else:  # linear8: units with an offset, which DepthImage cannot say; metres instead
                rec.log(f"{base}/camera/depth", rr.DepthImage(depth_m.astype(np.float32), meter=1.0))
            _log_pair(rr, rec, base, pairs, (split, seq, k), root, verdict)
            g = grasps.get((split, seq, k))
            if g is not None and len(g):
                rects = R.from_frame(g)
                v = [verdict.get(p, ("no verdict", "")) for p in g["pair_id"]]
                cols = [COLOURS[a] for a, _ in v]
                text = [f"{a}: {r}" if r else a for a, r in v]
                _log_rects(rr, rec, f"{base}/camera/auto", f"{base}/grasps/auto", rects, cols, text, depth_m, cam)
                n["auto"] += len(rects)
            else:
                _clear(rr, rec, f"{base}/camera/auto", f"{base}/grasps/auto")
            m = manual.get((split, seq, k))
            if m is not None and len(m):
                rec.log(
                    f"{base}/camera/manual", rr.LineStrips2D(closed_strips(R.from_frame(m)), colors=COLOURS["manual"])
                )
                n["manual"] += len(m)
            else:
                rec.log(f"{base}/camera/manual", rr.Clear(recursive=False))
            if detector is not None:
                found = detector.predict(read_rgb(rgb_file), depth_m, cam)
                rects = np.array([[d[c] for c in R.COLUMNS] for d in found], float).reshape(-1, 5)
                text = [f"{d.get('score', float('nan')):.2f}" for d in found]
                _log_rects(
                    rr,
                    rec,
                    f"{base}/camera/detector",
                    f"{base}/grasps/detector",
                    rects,
                    [COLOURS["detector"]] * len(rects),
                    text,
                    depth_m,
                    cam,
                )
                n["detector"] += len(rects)


def _media_type(path: Path) -> str:
    return "image/jpeg" if path.suffix.lower() in (".jpg", ".jpeg") else "image/png"


def _clear(rr, rec, *entities: str) -> None:
    for e in entities:
        rec.log(e, rr.Clear(recursive=False))


def _log_rects(rr, rec, entity_2d: str, entity_3d: str, rects, colours, labels, depth_m, cam) -> None:
    if not len(rects):
        _clear(rr, rec, entity_2d, entity_3d)
        return
    rec.log(entity_2d, rr.LineStrips2D(closed_strips(rects), colors=colours, labels=labels))
    idx, boxes = grasp_boxes(rects, depth_m, cam)
    if len(idx):
        rec.log(entity_3d, rr.Boxes3D(**boxes, colors=[colours[i] for i in idx]))
    else:
        _clear(rr, rec, entity_3d)


def _log_pair(rr, rec, base: str, pairs: pd.DataFrame, key, root: Path, verdict: dict) -> None:
    """Pair (split, seq, frame_before = k): its mask, its depth change and its verdict at frame k."""
    import cv2

    p = pairs.loc[[key]].iloc[0] if key in pairs.index else None
    for entity, col, cls in (("mask", "mask_path", 1), ("change", "change_path", 2)):
        path = "" if p is None else p[col]
        if path:
            img = cv2.imread(str(root / path), cv2.IMREAD_GRAYSCALE)
            if img is None:
                raise BadInput(f"{root / path}: missing or unreadable {entity} PNG")
            rec.log(
                f"{base}/camera/{entity}", rr.SegmentationImage(np.where(img > 0, cls, 0).astype(np.uint8), opacity=0.5)
            )
        else:
            rec.log(f"{base}/camera/{entity}", rr.Clear(recursive=False))
    if p is None:
        return
    v, reasons = verdict.get(p["pair_id"], ("no verdict", ""))
    what = p["error"] or f"mask {p['area_px']} px, depth change {p['mean_depth_change_m'] * 100:.1f} cm"
    text = f"{p['pair_id']}: {v}" + (f" ({reasons})" if reasons else "") + f"; {what}"
    level = {"kept": "INFO", "rejected": "WARN"}.get(v, "DEBUG")
    rec.log(f"{base}/qa", rr.TextLog(text, level=level))


def read_rrd(path) -> dict[str, dict]:
    """An .rrd read back with rerun's own reader (``rerun.chunk.RrdReader``): entity path (without the
    leading ``/``) -> frame (None for static data) -> ``{component column: list of instances}`` (e.g.
    ``"LineStrips2D:strips"``; a cleared entity has ``"Clear:is_recursive"``), as pyarrow gives them (a
    Pinhole's ``image_from_camera`` is column-major). The blueprint is another store: left out."""
    import pyarrow as pa

    from rerun.chunk import RrdReader

    out: dict[str, dict] = {}
    for chunk in RrdReader(str(path)).stream():
        batch: pa.RecordBatch = chunk.to_record_batch()
        cols = [c for c in batch.schema.names if ":" in c]
        frames = batch.column(TIMELINE).to_pylist() if TIMELINE in batch.schema.names else [None] * batch.num_rows
        ent = out.setdefault(chunk.entity_path.lstrip("/"), {})
        for i, frame in enumerate(frames):
            row = ent.setdefault(frame, {})
            for c in cols:
                v = batch.column(c)[i].as_py()
                if v is not None:
                    row[c] = v
    return out
