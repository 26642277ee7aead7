"""`autograsp ...`: the command line for people (the pipeline itself runs through `dvc repro`)."""

from __future__ import annotations

import json
from contextlib import contextmanager
from pathlib import Path
from typing import Optional

import typer


@contextmanager
def exit_2_on(*errors):
    """A command's failure on bad input: ``error: <message>`` on stderr and exit status 2."""
    try:
        yield
    except errors as e:
        typer.echo(f"error: {e}", err=True)
        raise typer.Exit(2) from None


@contextmanager
def echo_warnings():
    """The library's warnings (``warnings.warn``: a depth scale that loses most readings, NaN rectangles
    skipped) as ``warning: <message>`` lines on stderr."""
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            yield
        finally:
            for w in caught:
                typer.echo(f"warning: {w.message}", err=True)


app = typer.Typer(add_completion=False, no_args_is_help=True, help=__doc__)
import_app = typer.Typer(no_args_is_help=True, help="Convert recordings of other layouts into autograsp's.")
app.add_typer(import_app, name="import")
export_app = typer.Typer(no_args_is_help=True, help="Write autograsp's labels or detector in other tools' formats.")
app.add_typer(export_app, name="export")


@import_app.command("frames")
def import_frames_cmd(
    src: Path = typer.Argument(..., help="folder holding the frames"),
    out: Path = typer.Option(..., "--out", help="the sequence folder to write, e.g. data/my/train/seq01"),
    rgb: list[str] = typer.Option(..., "--rgb", help="glob(s) of RGB frames, relative to SRC; repeat to give order"),
    depth: list[str] = typer.Option(..., "--depth", help="glob(s) of depth frames (uint16 PNG), same order"),
    depth_scale: float = typer.Option(0.001, help="metres per depth unit"),
    intrinsics: Optional[Path] = typer.Option(None, help="3x3 K matrix as text (else --fx --fy --cx --cy)"),
    fx: Optional[float] = None,
    fy: Optional[float] = None,
    cx: Optional[float] = None,
    cy: Optional[float] = None,
    sort: str = typer.Option("name", help="order within one glob: name (natural: 2 before 10) | mtime"),
    force: bool = typer.Option(False, "--force", help="replace OUT if it is not empty"),
):
    """Frames with other names -> OUT/rgb/NNNN.png, OUT/depth/NNNN.png, OUT/camera.json (all or nothing)."""
    from autograsp.io.camera import Camera
    from autograsp.io.images import BadInput
    from autograsp.io.importer import check_intrinsics, expand_globs, import_frames, read_intrinsics_txt

    with exit_2_on(BadInput):
        if intrinsics is not None:
            k = read_intrinsics_txt(intrinsics)
        elif None not in (fx, fy, cx, cy):
            k = check_intrinsics(fx, fy, cx, cy, "--fx/--fy/--cx/--cy")
        else:
            raise BadInput("give --intrinsics FILE or all of --fx --fy --cx --cy")
        n = import_frames(
            expand_globs(src, rgb, sort),
            expand_globs(src, depth, sort),
            out,
            Camera(0, 0, *k, depth_scale_m=depth_scale),
            depth_scale,
            force=force,
        )
    typer.echo(f"wrote {n} frames to {out}")


@import_app.command("bag")
def import_bag_cmd(
    bag: Path = typer.Argument(..., help="ROS 1 .bag (RealSense .bag included), ROS 2 bag folder or bare .mcap file"),
    out: Path = typer.Option(..., "--out", help="the sequence folder to write, e.g. data/my/train/seq01"),
    settle: Optional[float] = typer.Option(
        None,
        "--settle",
        help="keyframes only: seconds the depth must stay unchanged for a state to count (else every frame is written)",
    ),
    rgb_topic: Optional[str] = typer.Option(None, "--rgb-topic", help="colour image topic (default: found by type)"),
    depth_topic: Optional[str] = typer.Option(
        None,
        "--depth-topic",
        help="depth topic registered to colour, or a RealSense Depth_N/image/data (registered here)",
    ),
    info_topic: Optional[str] = typer.Option(None, "--info-topic", help="CameraInfo of the colour stream"),
    depth_scale: float = typer.Option(0.001, help="metres per unit of the written depth PNGs"),
    force: bool = typer.Option(False, "--force", help="replace OUT if it is not empty"),
):
    """A bag -> OUT/rgb/NNNN.png, OUT/depth/NNNN.png, OUT/camera.json (all or nothing)."""
    from autograsp.io.bag import import_bag
    from autograsp.io.images import BadInput

    with exit_2_on(BadInput), echo_warnings():
        n = import_bag(bag, out, settle, rgb_topic, depth_topic, info_topic, depth_scale, force)
    typer.echo(f"wrote {n} frames to {out}")


@import_app.command("labels")
def import_labels_cmd(
    src: list[Path] = typer.Argument(
        ...,
        help="cornell/jacquard: label file(s) or one folder of *.txt, frame = "
        "first number in the name; cvat/labelstudio: the tool's one export file",
    ),
    fmt: str = typer.Option(..., "--format", help="e.g. cvat, labelstudio, cornell, jacquard (a wrong one lists all)"),
    into: Path = typer.Option(..., "--into", help="the recording <raw_dir>/<split>/<seq> to label"),
    force: bool = typer.Option(False, "--force", help="overwrite existing labels_manual files of those frames"),
):
    """Labels of another tool -> INTO/labels_manual/NNNN.txt (Cornell, autograsp's manual labels); from a
    CVAT or Label Studio export, the images of INTO that have a box (Label Studio: a submitted annotation)."""
    from autograsp.io.images import BadInput
    from autograsp.io.labelformats import import_labels

    with exit_2_on(BadInput):
        written = import_labels(src[0] if len(src) == 1 else src, into, fmt, force=force)
    typer.echo(f"wrote {len(written)} label file(s) to {into / 'labels_manual'}")


@export_app.command("labels")
def export_labels_cmd(
    fmt: str = typer.Option(..., "--format", help="e.g. cvat, labelstudio, coco, cornell (a wrong one lists all)"),
    out: Path = typer.Option(..., "--out", help="output folder"),
    grasps: Path = typer.Option(Path("data/grasps.parquet"), help="the grasps table"),
    qa: Path = typer.Option(Path("data/qa.parquet"), help="the QA table (only kept pairs are exported)"),
    root: Path = typer.Option(Path("."), help="folder the tables' rgb_path values are relative to"),
    force: bool = typer.Option(False, "--force", help="replace a non-empty OUT (one-file formats: overwrite it)"),
):
    """The kept auto labels -> Cornell/Jacquard text per frame (OUT/<split>/<seq>/NNNN[...].txt), or one file:
    COCO annotations.json, CVAT annotations.xml, Label Studio tasks.json (pre-annotations to correct)."""
    from autograsp.io.images import BadInput
    from autograsp.io.labelformats import GRASP_COLUMNS, QA_COLUMNS, check_columns, export_labels
    from autograsp.io.tables import read_table

    with exit_2_on(BadInput):
        tables = {}
        for name, path, cols in (("grasps", grasps, GRASP_COLUMNS), ("qa", qa, QA_COLUMNS)):
            if not path.is_file():
                raise BadInput(f"{path}: missing {name} table")
            try:
                tables[name] = read_table(path)
            except Exception as e:  # pyarrow raises several types for a file that is not Parquet
                raise BadInput(f"{path}: not a Parquet table ({e})") from e
            check_columns(tables[name], cols, str(path))
        res = export_labels(tables["grasps"], tables["qa"], out, fmt, root, force=force)
    typer.echo(f"wrote {res['rectangles']} rectangles of {res['frames']} frames to {res['path']}")


@export_app.command("model")
def export_model_cmd(
    fmt: str = typer.Option("onnx", "--format", help="onnx (the only one so far)"),
    model: Path = typer.Option(
        Path("models/final.pt"), help="trained detector checkpoint (its inference settings go into the ONNX file)"
    ),
    out: Optional[Path] = typer.Option(None, "--out", help="output file (default: MODEL with suffix .onnx)"),
    int8: bool = typer.Option(False, "--int8", help="8-bit convolutions, calibrated on training images"),
    calibration: Path = typer.Option(Path("data/augmented/train"), help="--int8: the shards to calibrate on"),
    calibration_images: int = typer.Option(32, help="--int8: how many of their images"),
):
    """The trained detector -> an ONNX file for ONNX Runtime (fixed size x size input; `autograsp predict
    --model x.onnx` and `Detector.load("x.onnx")` run it with the same pre- and post-processing). With
    --int8 the convolutions run in 8 bits (ONNX Runtime's static quantisation)."""
    from autograsp.io.images import BadInput
    from autograsp.model.onnx import calibration_images as draw, export_onnx
    from autograsp.model.predict import Detector

    with exit_2_on(BadInput):
        if fmt != "onnx":
            raise BadInput(f"--format {fmt}: unknown (onnx)")
        det = Detector.load(model)
        cal = draw(calibration, calibration_images, det.cfg.input) if int8 else None
        path = export_onnx(det, out or model.with_suffix(".onnx"), calibration=cal)
    typer.echo(
        f"wrote {path}" + (f" (8-bit convolutions, calibrated on {len(cal)} images of {calibration})" if int8 else "")
    )


@export_app.command("rerun")
def export_rerun_cmd(
    sequences: Optional[list[str]] = typer.Argument(None, help="recordings <split>/<seq> or <seq> (default: all)"),
    out: Path = typer.Option(..., "--out", help="the .rrd to write (open it with `rerun OUT`)"),
    model: Optional[Path] = typer.Option(None, help="also the detector's grasps on every frame (.pt or .onnx)"),
    data: Path = typer.Option(Path("data"), help="folder of the tables frames/pairs/grasps/qa/manual.parquet"),
    root: Path = typer.Option(Path("."), help="folder the tables' paths are relative to"),
):
    """Recordings on a timeline of their frames, for the Rerun viewer: RGB, depth under the camera's pinhole (a
    point cloud in metres), each removal's mask and depth change, the auto labels coloured by QA verdict, the
    manual labels and the grasps in 3-D (src/autograsp/report/rerun_export.py). Needs the viz extra (rerun-sdk)."""
    from autograsp.io.images import BadInput
    from autograsp.report.rerun_export import MissingExtra, export_rerun, import_rerun, read_tables

    with exit_2_on(BadInput, MissingExtra):
        import_rerun()  # before any work: without the extra, say what to install
        if out.suffix != ".rrd" or out.is_dir():
            raise BadInput(f"--out {out}: give a file name ending in .rrd")
        tables = read_tables(data)
        det = None
        if model is not None:
            from autograsp.model.predict import Detector

            det = Detector.load(model)
        res = export_rerun(tables, root, out, sequences=sequences or (), detector=det)
    typer.echo(
        f"wrote {res['recordings']} recordings, {res['frames']} frames, {res['auto']} auto and "
        f"{res['manual']} manual labels"
        + (f", {res['detector']} detector grasps" if det else "")
        + f" to {out} ({res['bytes'] / 1e6:.1f} MB; open it with `rerun {out}`)"
    )


def _moved(table, old: Path, new: Path):
    """``table`` with its ``*_path`` values under folder ``old`` (as the labelling chain writes them: relative
    to the current folder where they lie in it) re-pointed to ``new``, where the folder is renamed to."""

    def rel(p: Path) -> str:
        try:
            return str(p.resolve().relative_to(Path.cwd().resolve()))
        except ValueError:
            return str(p.resolve())

    a, b = rel(old), rel(new)
    table = table.copy()
    for c in [c for c in table.columns if c.endswith("_path")]:
        table[c] = [b + v[len(a) :] if isinstance(v, str) and v.startswith(a + "/") else v for v in table[c]]
    return table


@app.command()
def label(
    recording: Path = typer.Argument(..., help="a folder <split>/<seq>/ or a raw_dir holding them"),
    out: Path = typer.Option(Path("autograsp-labels"), help="output folder (must be empty or new, unless --force)"),
    params_file: Path = typer.Option(
        Path("params.yaml"), "--params", help="params.yaml for diff/refine/grasps/qa (absent: the library defaults)"
    ),
    rejects: Optional[Path] = typer.Option(None, help="a qa/rejects.csv of pair_id,reason to apply too"),
    force: bool = typer.Option(False, help="replace a non-empty --out"),
):
    """Masks, grasps (ablated, propagated) and QA on one recording, without DVC: the labelling chain the
    masks, grasps and qa stages run (label/chain.py), so its tables hold the pipeline's rows for the
    recording; writes pairs/grasps/spines/qa tables and masks to OUT and prints each pair's verdict."""
    from autograsp.config import Params, ParamsError, load_params
    from autograsp.io import schemas
    from autograsp.io.atomic import check_out_dir, staged_dir
    from autograsp.io.images import BadInput
    from autograsp.io.outguard import check_out
    from autograsp.io.recording import scan_recordings
    from autograsp.io.tables import write_table
    from autograsp.label.chain import label_recording
    from autograsp.io.rejects import check_rejects, read_rejects

    with exit_2_on(ParamsError, BadInput, ValueError):
        p = load_params(params_file) if params_file.is_file() else Params()
        rej = read_rejects(rejects) if rejects else {}
    if out.exists() and out.is_dir() and any(out.iterdir()) and not force:
        typer.echo(f"error: {out} is not empty: give another --out or --force to replace it", err=True)
        raise typer.Exit(2)
    with exit_2_on(BadInput):
        check_out_dir(out, force)  # a file
        check_out(out, recordings=[recording])  # --force replaces only what this tool wrote
    rec = recording.resolve()
    single = (rec / "camera.json").is_file()
    raw = rec.parent.parent if single else rec
    res = scan_recordings(raw, root=None)
    for s in res.skipped:
        typer.echo(f"skipped {s['sequence']}: {s['reason']}", err=True)
    frames = res.frames
    if single and len(frames):
        frames = frames[(frames["split"] == rec.parent.name) & (frames["sequence"] == rec.name)]
    if frames.empty:
        typer.echo(f"error: no usable sequence in {recording}", err=True)
        raise typer.Exit(2)
    with staged_dir(out, force) as tmp, exit_2_on(BadInput, ValueError):  # the old OUT stays until complete
        labels = label_recording(frames, Path.cwd(), p, tmp.resolve() / "masks", rej, workers=1)
        if labels.pairs.empty:
            raise BadInput(f"{recording}: no consecutive frame pair to label (one frame per sequence?)")
        pairs, rects, spines, qa = (
            _moved(t, tmp / "masks", out / "masks") for t in (labels.pairs, labels.grasps, labels.spines, labels.qa)
        )
        for pid in check_rejects(rej, pairs["pair_id"]):
            typer.echo(f"warning: {rejects}: {pid!r} is not a pair of this recording (ignored)", err=True)
        write_table(tmp / "pairs.parquet", pairs, schemas.PAIRS)
        write_table(tmp / "grasps.parquet", rects, schemas.GRASPS)
        write_table(tmp / "spines.parquet", spines, schemas.SPINES)
        write_table(tmp / "qa.parquet", qa, schemas.QA)
    n_by_pair = rects["pair_id"].value_counts().to_dict() if len(rects) else {}
    for r in qa.itertuples():
        typer.echo(
            f"{r.pair_id}: {'kept' if r.keep else 'REJECTED ' + r.reasons}, {n_by_pair.get(r.pair_id, 0)} rectangles"
        )


@app.command()
def calibrate(
    recording: Path = typer.Argument(..., help="a sequence folder <split>/<seq>/ or a raw_dir holding them"),
    out: Optional[Path] = typer.Option(None, "--out", help="write the suggested diff.*/qa.* params here (YAML)"),
    k: float = typer.Option(
        4.0, help="diff.k: standard deviations of the pair difference's noise that count as a change"
    ),
    min_change_m: float = typer.Option(0.02, help="smallest depth change a removal causes (lowest object), m"),
    max_frames: Optional[int] = typer.Option(None, help="use only the first frames of each sequence"),
):
    """Measure the depth sensor from the recording itself (noise curve, quantum, holes, flicker, camera
    motion), print a verdict per check and suggest diff.*/qa.* params. Use it on a new camera or data set
    before labelling, and when QA rejects most clean pairs."""
    import yaml

    from autograsp.calibrate import calibrate_recording, pooled_snippet, write_snippet
    from autograsp.io.images import BadInput

    with exit_2_on(BadInput, ValueError):
        cals = calibrate_recording(recording, k, min_change_m, max_frames)
    worst = "ok"
    for name, cal in cals.items():
        typer.echo(f"{name}:")
        typer.echo(cal.report())
        for c in cal.checks:
            worst = max(worst, c.verdict, key=("ok", "warn", "bad").index)
    snippet = pooled_snippet(cals)
    text = yaml.safe_dump(snippet, sort_keys=False)
    if out is not None:
        write_snippet(out, snippet, f"autograsp calibrate {recording} (k={k:g}, min_change_m={min_change_m:g})")
        typer.echo(f"wrote {out}")
    else:
        typer.echo("suggested params:\n" + text.rstrip())
    typer.echo(f"verdict: {worst}")


def _settings_flags(settings, **flags):
    """The model's inference settings with the predict flags that were given laid over them; BadInput naming
    the flag for a value that is not valid (``--view-scales``: comma-separated positive numbers)."""
    from autograsp.config.core import ParamsError
    from autograsp.io.images import BadInput

    if flags.get("view_scales") is not None:
        text = flags["view_scales"]
        try:
            flags["view_scales"] = [float(v) for v in text.split(",")]
        except ValueError:
            flags["view_scales"] = []
        if not flags["view_scales"] or not all(0 < v < float("inf") for v in flags["view_scales"]):
            raise BadInput(f"--view-scales {text}: expected positive numbers separated by commas, e.g. 0.6,1")
    try:
        return settings.overridden(**flags)
    except ParamsError as e:  # "inference.view: ..." -> "--view: ..."
        msg = str(e)
        for key in flags:
            msg = msg.replace(f"inference.{key}", "--" + key.replace("_", "-"))
        raise BadInput(msg) from e


def _settings_text(det) -> str:
    """``autograsp predict --show-settings``: where the settings come from and each as params.yaml writes it."""
    import yaml

    where = "the model file's" if det.settings_from_file else "the defaults: the model file carries none"
    body = yaml.safe_dump({"inference": det.settings.to_dict()}, sort_keys=False, default_flow_style=None)
    return f"# {det.source}: inference settings ({where}; flags given are laid over them)\n{body.rstrip()}"


@app.command()
def predict(
    image: Optional[Path] = typer.Argument(None, help="RGB image (PNG/JPEG); not needed with --show-settings"),
    model: Path = typer.Option(
        Path("models/final.pt"),
        help="trained detector (.pt or .onnx); its own inference settings are the defaults below",
    ),
    depth: Optional[Path] = typer.Option(None, help="registered uint16 depth PNG"),
    camera: Optional[Path] = typer.Option(None, help="camera.json (intrinsics and depth scale)"),
    out: Path = typer.Option(Path("grasps.json"), help="where to write the grasps"),
    overlay: Optional[Path] = typer.Option(None, help="write the image with the grasps drawn"),
    show_settings: bool = typer.Option(
        False,
        "--show-settings",
        help="print the model's inference settings (with any flags below laid over them) and exit",
    ),
    score_threshold: Optional[float] = typer.Option(None, help="grasps at or above this score [model's]"),
    top_k: Optional[int] = typer.Option(None, help="at most this many grasps [model's]"),
    view: Optional[str] = typer.Option(
        None,
        help="centre: the trained crop_px square | frame: the whole frame in "
        "tiles at the trained metric scale (with --depth and --camera) [model's]",
    ),
    covered_rise_m: Optional[float] = typer.Option(
        None, help="with --depth: drop a grasp whose object has something on it this much nearer (m; 0: off) [model's]"
    ),
    covered_end: Optional[str] = typer.Option(
        None,
        help="fall: the scan's object ends where the depth falls back "
        "3 cm | support: also where its height above the fitted support "
        "drops below half the centre's (thin objects) [model's]",
    ),
    workspace: Optional[str] = typer.Option(
        None,
        help="frame: grasps anywhere in the frame | support: only over "
        "the support's footprint (a bin's floor, a table top; with --depth "
        "and --camera) [model's]",
    ),
    view_scales: Optional[str] = typer.Option(
        None,
        help="with view frame: comma-separated multiples of the "
        "trained metres per view pixel to look at, e.g. 0.6,1 [model's]",
    ),
):
    """Grasps on one image; with --depth and --camera also 3-D centre, closing axis and opening (metres).
    OUT also holds `info`: the views, the frame's and the training's metres per pixel, the best score, and
    with no grasp `why` (printed too).

    Bad input (a model file that is not a checkpoint, sizes that differ, --depth without --camera ...) exits
    with status 2 and `error: <file>: <reason>`; OUT is then left as it was.
    """
    from autograsp.io.atomic import write_text_atomic
    from autograsp.io.camera import read_camera
    from autograsp.io.images import BadInput, read_depth, read_rgb, write_rgb
    from autograsp.model.predict import Detector, check_frame
    from autograsp.model.predict_inputs import check_camera, check_output_paths, check_pixels, check_view_count
    from autograsp.report.viz import draw_rects

    with exit_2_on(BadInput):
        if (depth is None) != (camera is None):
            given, other = ("--depth", "--camera") if depth is not None else ("--camera", "--depth")
            raise BadInput(
                f"{given} needs {other}: depth is read with camera.json's depth scale, and the 3-D grasps need both"
            )
        check_output_paths(out, overlay)  # before any work: a folder, a wrong suffix
        det = Detector.load(model)
        det.settings = _settings_flags(
            det.settings,
            score_threshold=score_threshold,
            top_k=top_k,
            view=view,
            covered_rise_m=covered_rise_m,
            covered_end=covered_end,
            workspace=workspace,
            view_scales=view_scales,
        )
        if show_settings:
            typer.echo(_settings_text(det))
            return
        if image is None:
            raise BadInput("predict: an IMAGE to predict on (or --show-settings)")
        check_pixels(image, depth)  # from the headers, before decoding
        cam = read_camera(camera) if camera else None
        if cam is not None:
            check_camera(cam, camera, depth)  # plausible fx, fy; 8-bit depth only with linear8
        rgb = read_rgb(image)
        d = read_depth(depth, cam.depth_scale_m, cam.depth_offset_m) if (depth and cam) else None
        check_frame(rgb, d, cam, names=(str(image), str(depth), str(camera)))
        check_view_count(det, rgb.shape[1], rgb.shape[0], d, cam, det.settings.view, det.settings.view_scales)
        grasps, info = det.predict_with_info(rgb, depth=d, camera=cam)
    write_text_atomic(out, json.dumps({"grasps": grasps, "info": info}, indent=2) + "\n")
    if overlay:
        import numpy as np

        r = np.array([[g["x"], g["y"], g["theta"], g["w"], g["h"]] for g in grasps]).reshape(-1, 5)
        write_rgb(overlay, draw_rects(rgb, r, thickness=2))
    typer.echo(f"{len(grasps)} grasps -> {out}" + (f" ({info['why']})" if not grasps else ""))


@app.command()
def review(
    reports: Path = typer.Option(Path("reports/qa"), help="the QA page folder (index.html + thumbs/)"),
    rejects: Path = typer.Option(Path("qa/rejects.csv"), help="the hand reject list to update"),
    pairs: Path = typer.Option(Path("data/qa.parquet"), help="table whose pair_id column lists the pairs"),
    host: str = typer.Option("127.0.0.1", help="address to bind; anything but loopback is reachable from others"),
    port: int = typer.Option(8765, help="TCP port (0: any free one)"),
    no_browser: bool = typer.Option(False, "--no-browser", help="print the URL only, do not open a browser"),
):
    """Review the QA page in a browser: Keep / Reject per pair, saved to REJECTS; then `dvc repro` applies it."""
    from autograsp.io.images import BadInput
    from autograsp.io.rejects import check_rejects, read_rejects
    from autograsp.io.tables import read_table
    from autograsp.report.review import serve

    with exit_2_on(BadInput, OSError):  # FileNotFoundError: no page or table yet; OSError: port in use
        table = read_table(pairs)
        if "pair_id" not in table.columns:
            raise BadInput(f"{pairs}: no 'pair_id' column")
        known = table["pair_id"].tolist()
        for pid in check_rejects(read_rejects(rejects), known):
            typer.echo(f"warning: {rejects} lists {pid}, which is not in {pairs}", err=True)
        serve(reports, rejects, known, host=host, port=port, open_browser=not no_browser, echo=typer.echo)


if __name__ == "__main__":
    app()
