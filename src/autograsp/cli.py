"""`autograsp ...`: the command line for people (the pipeline itself runs through `dvc repro`)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer

app = typer.Typer(add_completion=False, no_args_is_help=True, help=__doc__)
import_app = typer.Typer(no_args_is_help=True, help="Convert recordings of other layouts into autograsp's.")
app.add_typer(import_app, name="import")


@import_app.command("frames")
def import_frames_cmd(
    src: Path = typer.Argument(..., help="folder holding the frames"),
    out: Path = typer.Option(..., "--out", help="the sequence folder to write, e.g. data/my/train/seq01"),
    rgb: list[str] = typer.Option(..., "--rgb", help="glob(s) of RGB frames, relative to SRC; repeat to give order"),
    depth: list[str] = typer.Option(..., "--depth", help="glob(s) of depth frames (uint16 PNG), same order"),
    depth_scale: float = typer.Option(0.001, help="metres per depth unit"),
    intrinsics: Optional[Path] = typer.Option(None, help="3x3 K matrix as text (else --fx --fy --cx --cy)"),
    fx: Optional[float] = None, fy: Optional[float] = None, cx: Optional[float] = None, cy: Optional[float] = None,
    sort: str = typer.Option("name", help="order within one glob: name | mtime"),
):
    """Frames with other names -> OUT/rgb/NNNN.png, OUT/depth/NNNN.png, OUT/camera.json."""
    from autograsp.io.camera import Camera
    from autograsp.io.images import BadInput
    from autograsp.io.importer import expand_globs, import_frames, read_intrinsics_txt

    try:
        if intrinsics is not None:
            k = read_intrinsics_txt(intrinsics)
        elif None not in (fx, fy, cx, cy):
            k = (fx, fy, cx, cy)
        else:
            raise BadInput("give --intrinsics FILE or all of --fx --fy --cx --cy")
        n = import_frames(expand_globs(src, rgb, sort), expand_globs(src, depth, sort), out,
                          Camera(0, 0, *k, depth_scale_m=depth_scale), depth_scale)
    except BadInput as e:
        typer.echo(f"error: {e}", err=True)
        raise typer.Exit(2)
    typer.echo(f"wrote {n} frames to {out}")


@app.command()
def label(
    recording: Path = typer.Argument(..., help="a folder <split>/<seq>/ or a raw_dir holding them"),
    out: Path = typer.Option(Path("autograsp-labels"), help="output folder"),
    params_file: Path = typer.Option(Path("params.yaml"), "--params", help="params.yaml for diff/refine/grasps/qa"),
):
    """Masks, grasps and QA on one recording, without DVC: writes pairs/grasps/qa tables and masks to OUT."""
    import yaml

    from autograsp.io.recording import scan_recordings
    from autograsp.io.tables import write_table
    from autograsp.label.batch import compute_grasps, compute_masks
    from autograsp.qa import qa_reasons

    p = yaml.safe_load(params_file.read_text()) if params_file.is_file() else {}
    from autograsp.defaults import DEFAULTS

    for k in ("diff", "refine", "grasps", "qa"):
        p[k] = {**DEFAULTS[k], **p.get(k, {})}
    rec = recording.resolve()
    raw = rec if not (rec / "camera.json").is_file() else rec.parent.parent
    res = scan_recordings(raw, root=None)
    for s in res.skipped:
        typer.echo(f"skipped {s['sequence']}: {s['reason']}", err=True)
    frames = res.frames
    if (rec / "camera.json").is_file():
        frames = frames[(frames["split"] == rec.parent.name) & (frames["sequence"] == rec.name)]
    if frames.empty:
        typer.echo(f"error: no usable sequence in {recording}", err=True)
        raise typer.Exit(2)
    out.mkdir(parents=True, exist_ok=True)
    pairs = compute_masks(frames, Path.cwd(), p["diff"], p["refine"], out.resolve() / "masks", workers=1)
    rects, spines = compute_grasps(pairs, frames, Path.cwd(), p["grasps"], workers=1)
    qa = qa_reasons(pairs, spines, p["qa"])
    write_table(out / "pairs.parquet", pairs)
    write_table(out / "grasps.parquet", rects)
    write_table(out / "qa.parquet", qa)
    for r in qa.itertuples():
        n = int((rects["pair_id"] == r.pair_id).sum()) if len(rects) else 0
        typer.echo(f"{r.pair_id}: {'kept' if r.keep else 'REJECTED ' + r.reasons}, {n} rectangles")


@app.command()
def predict(
    image: Path = typer.Argument(..., help="RGB image (PNG/JPEG)"),
    model: Path = typer.Option(Path("models/detector.pt"), help="trained detector checkpoint"),
    depth: Optional[Path] = typer.Option(None, help="registered uint16 depth PNG"),
    camera: Optional[Path] = typer.Option(None, help="camera.json (intrinsics and depth scale)"),
    out: Path = typer.Option(Path("grasps.json"), help="where to write the grasps"),
    overlay: Optional[Path] = typer.Option(None, help="write the image with the grasps drawn"),
    score_threshold: float = 0.3,
    top_k: int = 10,
):
    """Grasps on one image; with --depth and --camera also 3-D centre, closing axis and opening (metres)."""
    from autograsp.io.camera import read_camera
    from autograsp.io.images import read_depth, read_rgb, write_rgb
    from autograsp.model.predict import Detector
    from autograsp.viz import draw_rects

    det = Detector.load(model)
    rgb = read_rgb(image)
    cam = read_camera(camera) if camera else None
    d = read_depth(depth, cam.depth_scale_m) if (depth and cam) else None
    grasps = det.predict(rgb, depth=d, camera=cam, score_threshold=score_threshold, top_k=top_k)
    out.write_text(json.dumps({"grasps": grasps}, indent=2) + "\n")
    if overlay:
        import numpy as np

        r = np.array([[g["x"], g["y"], g["theta"], g["w"], g["h"]] for g in grasps]).reshape(-1, 5)
        write_rgb(overlay, draw_rects(rgb, r, thickness=2))
    typer.echo(f"{len(grasps)} grasps -> {out}")


if __name__ == "__main__":
    app()
