"""The registry of bad inputs (issue 9): each case builds a small clean workspace, damages one thing, runs
ingest (``scan_recordings``) or ``autograsp predict`` on it and reports what happened.

``tests/test_bad_inputs.py`` asserts each case's outcome; ``tools/bad_inputs_table.py`` prints the same
outcomes as the README's markdown table. The workspace is synthetic (numpy only, no simulation), so every
case runs in well under a second once the tiny model files exist.

Ingest workspace: ``raw/train/a`` (the sequence each ingest case damages), ``raw/train/b`` and
``raw/test/c``, 3 frames each of 64 x 48 px. Predict workspace: ``f.png`` (64 x 48 RGB), ``d.png`` (its
depth, 0.9 m, scale 0.001), ``camera.json``, ``model.pt`` (tiny rgb detector), ``rgd.pt`` (tiny rgd detector
with ``depth_scale_m``), ``rgd_noscale.pt`` (without it) and ``grasps.json`` holding an earlier result.
"""

from __future__ import annotations

import json
import os
import pickle
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import cv2
import numpy as np

W, H = 64, 48
CAMERA = dict(width=W, height=H, fx=60.0, fy=60.0, cx=31.5, cy=23.5, depth_scale_m=0.001)
VICTIM = "train/a"
SEQUENCES = ("train/a", "train/b", "test/c")
EARLIER = '{"grasps": "an earlier result"}\n'
MARKER = "payload_ran"  # the code payload would create this folder in the workspace
# a tiny detector: what these tests refuse is the input, not the network (ResNet-18 builds in 0.3 s, ResNet-50 in 1.1)
SMALL = dict(size=96, crop_px=96, head_width=64, roi_batch=32, rpn_pre_nms_train=100, rpn_post_nms_train=50,
             rpn_pre_nms_test=100, rpn_post_nms_test=50, backbone="resnet18")


# ---------------------------------------------------------------- clean workspaces

def write_sequence(seq: Path, n: int = 3, seed: int = 0) -> None:
    """A clean sequence: camera.json, n RGB frames (noise) and depth frames (a plane at 0.9 m, a bump)."""
    rng = np.random.default_rng(seed)
    (seq / "rgb").mkdir(parents=True)
    (seq / "depth").mkdir()
    (seq / "camera.json").write_text(json.dumps(CAMERA))
    for k in range(n):
        rgb = rng.integers(0, 256, (H, W, 3), dtype=np.uint8)
        depth = np.full((H, W), 900, np.uint16)
        depth[10:20, 10 + 5 * k:30 + 5 * k] = 870
        cv2.imwrite(str(seq / "rgb" / f"{k:04d}.png"), rgb)
        cv2.imwrite(str(seq / "depth" / f"{k:04d}.png"), depth)


def make_recordings(ws: Path) -> Path:
    raw = ws / "raw"
    for i, sid in enumerate(SEQUENCES):
        write_sequence(raw / sid, seed=i)
    return raw


def save_model(path: Path, input_: str = "rgb", depth_scale_m: float | None = None) -> None:
    """A tiny untrained detector saved with model.train.save_checkpoint; ``depth_scale_m`` None: without it."""
    import torch

    from autograsp.model.detector import DetectorConfig, build_detector
    from autograsp.model.train import save_checkpoint

    torch.manual_seed(0)
    cfg = DetectorConfig(**SMALL, input=input_)
    model = build_detector(cfg, pretrained=False, log=lambda *_: None)
    save_checkpoint(path, model, None, 0, cfg, {}, [])
    ck = torch.load(path, weights_only=True)
    if depth_scale_m is None:  # a checkpoint from before the scale was recorded
        ck["config"].pop("depth_scale_m", None)
    else:  # the training stage records the scale of the depth the network saw
        ck["config"]["depth_scale_m"] = depth_scale_m
    torch.save(ck, path)


def make_predict_workspace(ws: Path, models_from: Path | None = None) -> None:
    """The predict workspace; model files are copied from ``models_from`` when given (built once)."""
    import shutil

    from autograsp.io.images import write_depth, write_rgb

    ws.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(0)
    write_rgb(ws / "f.png", rng.integers(0, 256, (H, W, 3), dtype=np.uint8))
    write_depth(ws / "d.png", np.full((H, W), 0.9, np.float32), 0.001)
    (ws / "camera.json").write_text(json.dumps(CAMERA))
    (ws / "grasps.json").write_text(EARLIER)
    for name, args in (("model.pt", ("rgb",)), ("rgd.pt", ("rgd", 0.001)), ("rgd_noscale.pt", ("rgd",))):
        if models_from is not None:
            shutil.copy(models_from / name, ws / name)
        else:
            save_model(ws / name, *args)


# ---------------------------------------------------------------- damage

def _camera(value) -> Callable[[Path], None]:
    def damage(seq: Path) -> None:
        (seq / "camera.json").write_text(value if isinstance(value, str) else json.dumps(value))
    return damage


def _camera_field(key: str, literal: str) -> Callable[[Path], None]:
    """camera.json with ``key`` set to a JSON literal (NaN, Infinity, true, "text")."""
    def damage(seq: Path) -> None:
        d = {k: json.dumps(v) for k, v in CAMERA.items()}
        d[key] = literal
        (seq / "camera.json").write_text("{" + ", ".join(f'"{k}": {v}' for k, v in d.items()) + "}")
    return damage


def _not_utf8(seq: Path) -> None:
    (seq / "camera.json").write_bytes(json.dumps(CAMERA).encode("utf-16"))


def _dangling(seq: Path) -> None:
    (seq / "rgb/0001.png").unlink()
    os.symlink("gone/0001.png", seq / "rgb/0001.png")


def _loop(seq: Path) -> None:
    (seq / "rgb/0001.png").unlink()
    os.symlink("0001.png", seq / "rgb/0001.png")


def _rgb16(seq: Path) -> None:
    img = cv2.imread(str(seq / "rgb/0001.png"))
    cv2.imwrite(str(seq / "rgb/0001.png"), img.astype(np.uint16) * 257)


def _rgba(seq: Path) -> None:
    img = cv2.imread(str(seq / "rgb/0001.png"))
    cv2.imwrite(str(seq / "rgb/0001.png"), cv2.cvtColor(img, cv2.COLOR_BGR2BGRA))


def _grey(seq: Path) -> None:
    img = cv2.imread(str(seq / "rgb/0001.png"))
    cv2.imwrite(str(seq / "rgb/0001.png"), cv2.cvtColor(img, cv2.COLOR_BGR2GRAY))


def _rename(fn: Callable[[int, str], str]) -> Callable[[Path], None]:
    def damage(seq: Path) -> None:
        for sub in ("rgb", "depth"):
            for p in sorted((seq / sub).iterdir()):
                p.rename(p.with_name(fn(int(p.stem), p.suffix)))
    return damage


def _duplicate(seq: Path) -> None:
    import shutil

    shutil.copy(seq / "rgb/0001.png", seq / "rgb/1.png")


def _zero_depth(seq: Path) -> None:
    cv2.imwrite(str(seq / "depth/0001.png"), np.zeros((H, W), np.uint16))


def _stray(seq: Path) -> None:
    (seq / "rgb/notes.txt").write_text("taken on Tuesday\n")
    cv2.imwrite(str(seq / "rgb/0001.jpg"), cv2.imread(str(seq / "rgb/0001.png")))


# predict damage: functions of the workspace

def _depth_other_size(ws: Path) -> None:
    from autograsp.io.images import write_depth

    write_depth(ws / "d.png", np.full((H // 2, W // 2), 0.9, np.float32), 0.001)


def _camera_other_size(ws: Path) -> None:
    (ws / "camera.json").write_text(json.dumps({**CAMERA, "width": 2 * W, "height": 2 * H}))


def _model_text(ws: Path) -> None:
    (ws / "model.pt").write_text("not a model\n")


def _model_empty(ws: Path) -> None:
    (ws / "model.pt").write_bytes(b"")


def _model_no_config(ws: Path) -> None:
    import torch

    ck = torch.load(ws / "model.pt", weights_only=True)
    del ck["config"]
    torch.save(ck, ws / "model.pt")


def _model_list(ws: Path) -> None:
    import torch

    torch.save([1, 2, 3], ws / "model.pt")


class _Payload:
    """Unpickling this calls os.mkdir(<workspace>/payload_ran): code execution if the loader allows it."""

    def __init__(self, target: str):
        self.target = target

    def __reduce__(self):
        return (os.mkdir, (self.target,))


def _model_torch_payload(ws: Path) -> None:
    import torch

    ck = torch.load(ws / "model.pt", weights_only=True)
    ck["state_dict"] = _Payload(str(ws / MARKER))
    torch.save(ck, ws / "model.pt")


def _model_pickle_payload(ws: Path) -> None:
    with open(ws / "model.pt", "wb") as f:
        pickle.dump({"config": {}, "state_dict": _Payload(str(ws / MARKER))}, f)


def _model_wrong_weights(ws: Path) -> None:
    import torch

    ck = torch.load(ws / "model.pt", weights_only=True)
    ck["config"]["head_width"] = 32
    torch.save(ck, ws / "model.pt")


# ---------------------------------------------------------------- cases

@dataclass(frozen=True)
class Case:
    """One bad input.

    ``stage`` is ``ingest`` (``damage`` gets the victim sequence folder) or ``predict`` (``damage`` gets the
    workspace, ``args`` the CLI arguments after ``predict``). ``refused``: the input must be refused
    (ingest: the victim skipped; predict: exit 2), else accepted. ``expect``: substrings of the message.
    """

    id: str
    input: str
    stage: str
    damage: Callable[[Path], None] | None
    refused: bool
    expect: tuple[str, ...]
    args: tuple[str, ...] = ("f.png", "--model", "model.pt", "--depth", "d.png", "--camera", "camera.json")


@dataclass
class Outcome:
    """What happened: ``message`` as the user sees it (workspace prefix removed)."""

    message: str
    refused: bool
    processed: list[str] = field(default_factory=list)  # ingest: sequences in the frames table
    frames: object = None                               # ingest: the frames table
    exit_code: int | None = None                        # predict
    out_text: str = ""                                  # predict: grasps.json afterwards
    payload_ran: bool = False


CASES: list[Case] = [
    # ingest: camera.json
    Case("camera_list", "camera.json is a JSON array", "ingest", _camera([1, 2, 3]), True,
         ("camera.json", "not a JSON object", "array")),
    Case("camera_number", "camera.json is a JSON number", "ingest", _camera("42"), True,
         ("camera.json", "not a JSON object", "number")),
    Case("camera_utf16", "camera.json not UTF-8 (UTF-16)", "ingest", _not_utf8, True,
         ("camera.json", "not UTF-8")),
    Case("camera_nan", "camera.json `fx: NaN`", "ingest", _camera_field("fx", "NaN"), True,
         ("camera.json", "field fx", "finite")),
    Case("camera_inf", "camera.json `cx: Infinity`", "ingest", _camera_field("cx", "Infinity"), True,
         ("camera.json", "field cx", "finite")),
    Case("camera_bool", "camera.json `fy: true`", "ingest", _camera_field("fy", "true"), True,
         ("camera.json", "field fy", "boolean")),
    Case("camera_string", 'camera.json `depth_scale_m: "0.001"`', "ingest",
         _camera_field("depth_scale_m", '"0.001"'), True, ("camera.json", "field depth_scale_m", "string")),
    Case("camera_fraction", "camera.json `width: 64.5`", "ingest", _camera_field("width", "64.5"), True,
         ("camera.json", "field width", "whole number")),
    # ingest: frame files
    Case("dangling_symlink", "rgb/0001.png a dangling symlink", "ingest", _dangling, True,
         ("rgb/0001.png", "dangling symlink", "gone/0001.png")),
    Case("symlink_loop", "rgb/0001.png a symlink loop", "ingest", _loop, True,
         ("rgb/0001.png", "symlink loop")),
    Case("rgb_16bit", "16-bit RGB PNG", "ingest", _rgb16, True, ("rgb/0001.png", "8-bit", "found 16-bit RGB")),
    Case("rgb_rgba", "RGBA PNG (4 channels)", "ingest", _rgba, True, ("rgb/0001.png", "found 8-bit RGBA")),
    Case("rgb_grey", "greyscale PNG as RGB", "ingest", _grey, True, ("rgb/0001.png", "found 8-bit greyscale")),
    Case("unpadded", "unpadded names `0.png`, `1.png`", "ingest", _rename(lambda k, ext: f"{k}{ext}"), False,
         ("rgb/0.png",)),
    Case("upper_ext", "upper-case extension `0000.PNG`", "ingest",
         _rename(lambda k, ext: f"{k:04d}{ext.upper()}"), False, ("rgb/0000.PNG",)),
    Case("duplicate", "`0001.png` and `1.png` both present", "ingest", _duplicate, True,
         ("rgb", "frame 1 appears twice", "0001.png", "1.png")),
    Case("stray_files", "other files in rgb/ (`notes.txt`, `0001.jpg`)", "ingest", _stray, False,
         ("rgb/notes.txt", "ignored", "rgb/0001.jpg")),
    Case("zero_depth", "depth frame all 0 (no reading)", "ingest", _zero_depth, True,
         ("depth/0001.png", "no valid depth reading")),
    # predict
    Case("depth_size", "`--depth` of another size than the image", "predict", _depth_other_size, True,
         ("d.png", "32x24", "f.png", "64x48")),
    Case("camera_size", "`--camera` width/height not the image's", "predict", _camera_other_size, True,
         ("camera.json", "128x96", "f.png", "64x48")),
    Case("depth_alone", "`--depth` without `--camera`", "predict", None, True, ("--depth needs --camera",),
         args=("f.png", "--model", "model.pt", "--depth", "d.png")),
    Case("camera_alone", "`--camera` without `--depth`", "predict", None, True, ("--camera needs --depth",),
         args=("f.png", "--model", "model.pt", "--camera", "camera.json")),
    Case("model_missing", "`--model` file missing", "predict", None, True, ("nothing.pt", "missing model file"),
         args=("f.png", "--model", "nothing.pt")),
    Case("model_text", "model file is text", "predict", _model_text, True, ("model.pt", "not a torch checkpoint")),
    Case("model_empty", "model file is empty", "predict", _model_empty, True,
         ("model.pt", "not a torch checkpoint")),
    Case("model_no_config", "torch file without `config`", "predict", _model_no_config, True,
         ("model.pt", "missing key(s) config")),
    Case("model_list", "torch file holding a list", "predict", _model_list, True,
         ("model.pt", "not an autograsp checkpoint", "list")),
    Case("model_wrong_weights", "weights that do not fit the config", "predict", _model_wrong_weights, True,
         ("model.pt", "weights do not fit")),
    Case("model_torch_payload", "torch file with a code payload", "predict", _model_torch_payload, True,
         ("model.pt", "refused", "posix.mkdir")),
    Case("model_pickle_payload", "plain pickle with a code payload", "predict", _model_pickle_payload, True,
         ("model.pt", "refused")),
    Case("rgd_noscale", "rgd model without `depth_scale_m`", "predict", None, True,
         ("rgd_noscale.pt", "no depth_scale_m"), args=("f.png", "--model", "rgd_noscale.pt", "--depth", "d.png",
                                   "--camera", "camera.json")),
    Case("rgd_ok", "rgd model with `depth_scale_m` (was: Double/Float error)", "predict", None, False, (),
         args=("f.png", "--model", "rgd.pt", "--depth", "d.png", "--camera", "camera.json",
               "--score-threshold", "0")),
]

BY_ID = {c.id: c for c in CASES}


# ---------------------------------------------------------------- running

def _strip(text: str, ws: Path) -> str:
    return text.replace(str(ws.resolve()) + os.sep, "").replace(str(ws) + os.sep, "")


def run_ingest(case: Case, ws: Path) -> Outcome:
    from autograsp.io.recording import scan_recordings

    raw = make_recordings(ws)
    case.damage(raw / VICTIM)
    res = scan_recordings(raw, root=ws)
    processed = sorted({f"{s}/{q}" for s, q in zip(res.frames["split"], res.frames["sequence"])})
    victim_skips = [s["reason"] for s in res.skipped if s["sequence"] == VICTIM]
    if victim_skips:
        msg = f"sequence skipped: {victim_skips[0]}"
    else:
        v = res.frames[(res.frames["split"] + "/" + res.frames["sequence"]) == VICTIM]
        notes = [w for w in res.warnings if f"/{VICTIM}/" in w or w.startswith(f"raw/{VICTIM}/")]
        msg = f"accepted, {len(v)} frames; frames.parquet rgb_path {', '.join(v['rgb_path'])}"
        if notes:
            msg += "; warnings: " + "; ".join(notes)
    return Outcome(_strip(msg, ws), bool(victim_skips), processed, res.frames)


def run_predict(case: Case, ws: Path, models_from: Path | None = None) -> Outcome:
    from typer.testing import CliRunner

    from autograsp.cli import app

    make_predict_workspace(ws, models_from)
    if case.damage is not None:
        case.damage(ws)
    cwd = os.getcwd()
    os.chdir(ws)
    try:
        r = CliRunner().invoke(app, ["predict", *case.args, "--out", "grasps.json"])
    finally:
        os.chdir(cwd)
    if r.exception is not None and not isinstance(r.exception, SystemExit):
        raise r.exception
    text = (r.stderr or r.output).strip()
    msg = f"exit {r.exit_code}: {text}" if r.exit_code else f"exit 0: {r.stdout.strip()}"
    return Outcome(_strip(msg, ws), r.exit_code != 0, exit_code=r.exit_code,
                   out_text=(ws / "grasps.json").read_text(), payload_ran=(ws / MARKER).exists())


def run_case(case: Case, ws: Path, models_from: Path | None = None) -> Outcome:
    """Run one case in the empty folder ``ws``."""
    if case.stage == "ingest":
        return run_ingest(case, ws)
    return run_predict(case, ws, models_from)
