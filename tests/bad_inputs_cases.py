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
SMALL = dict(
    size=96,
    crop_px=96,
    head_width=64,
    roi_batch=32,
    rpn_pre_nms_train=100,
    rpn_post_nms_train=50,
    rpn_pre_nms_test=100,
    rpn_post_nms_test=50,
    backbone="resnet18",
)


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
        depth[10:20, 10 + 5 * k : 30 + 5 * k] = 870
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


# ---------------------------------------------------------------- issue 44: whole-CLI cases

# The CLI workspace: the predict workspace plus ``rec/train/seq01`` (a recording, 3 frames), ``g.parquet`` and
# ``q.parquet`` (its grasps and QA tables, both pairs kept) and ``old/`` (an earlier `label` output). A ``cli``
# case runs ``autograsp <args>`` in it; a refused one must leave every file and folder of it as it was.
REC = "rec/train/seq01"
OLD_OUT = {"old/pairs.parquet": "an earlier labelling\n", "old/masks/p.png": "an earlier mask\n"}
BOX = dict(xtl=20.5, ytl=15.5, xbr=40.5, ybr=25.5)


def make_cli_workspace(ws: Path, models_from: Path | None = None) -> None:
    import pandas as pd

    make_predict_workspace(ws, models_from)
    write_sequence(ws / REC)
    rows = [
        dict(
            pair_id=f"train/seq01/{k:04d}",
            split="train",
            sequence="seq01",
            frame=k,
            rgb_path=f"{REC}/rgb/{k:04d}.png",
            x=30.0,
            y=20.0,
            theta=10.0,
            w=8.0,
            h=16.0,
        )
        for k in (0, 1)
    ]
    pd.DataFrame(rows).to_parquet(ws / "g.parquet", index=False)
    pd.DataFrame({"pair_id": [r["pair_id"] for r in rows], "keep": [True, True]}).to_parquet(
        ws / "q.parquet", index=False
    )
    for rel, text in OLD_OUT.items():
        (ws / rel).parent.mkdir(parents=True, exist_ok=True)
        (ws / rel).write_text(text)


def _write(rel: str, text: str) -> Callable[[Path], None]:
    def damage(ws: Path) -> None:
        (ws / rel).parent.mkdir(parents=True, exist_ok=True)
        (ws / rel).write_text(text)

    return damage


def _cvat(second_box: dict) -> Callable[[Path], None]:
    """A CVAT file: frame 0 with a good box, frame 1 with ``second_box``."""

    def box(b):
        return " ".join(f'{k}="{v}"' for k, v in {"label": "grasp", **b}.items())

    return _write(
        "in/annotations.xml",
        f"""<annotations><version>1.1</version>
<image id="0" name="train/seq01/rgb/0000.png" width="{W}" height="{H}"><box {box(BOX)}/></image>
<image id="1" name="train/seq01/rgb/0001.png" width="{W}" height="{H}"><box {box(second_box)}/></image>
</annotations>""",
    )


def _ls_task(frame, value: dict | None = None, annotations=None, data: dict | None = None) -> dict:
    v = {
        "x": 30.0,
        "y": 30.0,
        "width": 20.0,
        "height": 10.0,
        "rotation": 0,
        "rectanglelabels": ["grasp"],
        **(value or {}),
    }
    result = [{"type": "rectanglelabels", "original_width": W, "original_height": H, "value": v}]
    return {
        "id": frame,
        "data": data or {"split": "train", "sequence": "seq01", "frame": frame},
        "annotations": [{"result": result}] if annotations is None else annotations,
    }


def _labelstudio(*tasks: dict, text: str | None = None) -> Callable[[Path], None]:
    return _write("in/tasks.json", text if text is not None else json.dumps(list(tasks)))


def _ls_raw(second: str) -> Callable[[Path], None]:
    """Label Studio tasks with frame 0 good and the second task's value.x replaced by raw JSON ``second``."""
    good = json.dumps(_ls_task(0))
    bad = json.dumps(_ls_task(1, {"x": "@X@"})).replace('"@X@"', second)
    return _labelstudio(text=f"[{good}, {bad}]")


def _symlinked_labels(ws: Path) -> None:
    (ws / "elsewhere").mkdir()
    os.symlink(ws / "elsewhere", ws / REC / "labels_manual")
    _write("in/0001.txt", "30 20\n40 20\n40 25\n30 25\n")(ws)


def _single_frame_recording(ws: Path) -> None:
    write_sequence(ws / "one/train/s1", n=1)


def _camera_json(text: str) -> Callable[[Path], None]:
    return _write("camera.json", text)


def _depth_8bit(ws: Path) -> None:
    cv2.imwrite(str(ws / "d.png"), np.full((H, W), 86, np.uint8))  # 0.343 m in linear8 of 0.2-0.9 m


def _huge_png(ws: Path) -> None:
    """f.png claiming 20000 x 20000 px in its header (the pixel data is not needed to refuse it)."""
    import struct
    import zlib

    ihdr = struct.pack(">IIBBBBB", 20000, 20000, 8, 2, 0, 0, 0)
    chunk = b"IHDR" + ihdr
    (ws / "f.png").write_bytes(
        b"\x89PNG\r\n\x1a\n" + struct.pack(">I", 13) + chunk + struct.pack(">I", zlib.crc32(chunk))
    )


def _onnx(meta: str) -> Callable[[Path], None]:
    """m.onnx: a valid one-node ONNX model whose autograsp metadata is ``meta``."""

    def damage(ws: Path) -> None:
        import onnx
        from onnx import TensorProto, helper

        from autograsp.model.onnx import META_KEY

        x = helper.make_tensor_value_info("x", TensorProto.FLOAT, [1, 3, 8, 8])
        y = helper.make_tensor_value_info("y", TensorProto.FLOAT, [1, 3, 8, 8])
        g = helper.make_graph([helper.make_node("Identity", ["x"], ["y"])], "g", [x], [y])
        m = helper.make_model(g, opset_imports=[helper.make_opsetid("", 17)])
        m.ir_version = 8
        m.metadata_props.add(key=META_KEY, value=meta)
        onnx.save(m, str(ws / "m.onnx"))

    return damage


def _bag(depth_m: float) -> Callable[[Path], None]:
    """in.bag: a ROS 1 bag of 3 colour/depth frames (32FC1, a plane at ``depth_m``) and the camera info."""

    def damage(ws: Path) -> None:
        import test_bag as TB

        K = np.array([[60.0, 0, 31.5], [0, 60.0, 23.5], [0, 0, 1]])
        rng = np.random.default_rng(0)
        with TB.BagWriter(ws / "in.bag", 1) as bw:
            bw.write("/camera/color/camera_info", TB.T0_NS, TB._info(bw.ts, 1, TB.T0_NS, K, (W, H)))
            for i in range(3):
                t = TB.T0_NS + i * 100_000_000
                rgb = rng.integers(0, 256, (H, W, 3), dtype=np.uint8)
                bw.write("/camera/color/image_raw", t, TB._image(bw.ts, 1, t, rgb, "rgb8"))
                d = np.full((H, W), depth_m, np.float32)
                bw.write(
                    "/camera/aligned_depth_to_color/image_raw",
                    t + 3_000_000,
                    TB._image(bw.ts, 1, t + 3_000_000, d, "32FC1"),
                )

    return damage


def _then(*fns: Callable[[Path], None]) -> Callable[[Path], None]:
    def damage(ws: Path) -> None:
        for f in fns:
            f(ws)

    return damage


IMPORT = ("import", "labels", "--into", REC)
P = ("predict", "f.png", "--model", "model.pt", "--depth", "d.png", "--camera", "camera.json", "--out", "grasps.json")


# ---------------------------------------------------------------- cases


@dataclass(frozen=True)
class Case:
    """One bad input.

    ``stage`` is ``ingest`` (``damage`` gets the victim sequence folder), ``predict`` (``damage`` gets the
    workspace, ``args`` the CLI arguments after ``predict``) or ``cli`` (``damage`` gets the CLI workspace,
    ``args`` the whole command line after ``autograsp``). ``refused``: the input must be refused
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
    frames: object = None  # ingest: the frames table
    exit_code: int | None = None  # predict
    out_text: str = ""  # predict: grasps.json afterwards
    payload_ran: bool = False
    changed: list[str] = field(default_factory=list)  # cli: workspace paths added, removed or rewritten


CASES: list[Case] = [
    # ingest: camera.json
    Case(
        "camera_list",
        "camera.json is a JSON array",
        "ingest",
        _camera([1, 2, 3]),
        True,
        ("camera.json", "not a JSON object", "array"),
    ),
    Case(
        "camera_number",
        "camera.json is a JSON number",
        "ingest",
        _camera("42"),
        True,
        ("camera.json", "not a JSON object", "number"),
    ),
    Case("camera_utf16", "camera.json not UTF-8 (UTF-16)", "ingest", _not_utf8, True, ("camera.json", "not UTF-8")),
    Case(
        "camera_nan",
        "camera.json `fx: NaN`",
        "ingest",
        _camera_field("fx", "NaN"),
        True,
        ("camera.json", "field fx", "finite"),
    ),
    Case(
        "camera_inf",
        "camera.json `cx: Infinity`",
        "ingest",
        _camera_field("cx", "Infinity"),
        True,
        ("camera.json", "field cx", "finite"),
    ),
    Case(
        "camera_bool",
        "camera.json `fy: true`",
        "ingest",
        _camera_field("fy", "true"),
        True,
        ("camera.json", "field fy", "boolean"),
    ),
    Case(
        "camera_string",
        'camera.json `depth_scale_m: "0.001"`',
        "ingest",
        _camera_field("depth_scale_m", '"0.001"'),
        True,
        ("camera.json", "field depth_scale_m", "string"),
    ),
    Case(
        "camera_fraction",
        "camera.json `width: 64.5`",
        "ingest",
        _camera_field("width", "64.5"),
        True,
        ("camera.json", "field width", "whole number"),
    ),
    # ingest: frame files
    Case(
        "dangling_symlink",
        "rgb/0001.png a dangling symlink",
        "ingest",
        _dangling,
        True,
        ("rgb/0001.png", "dangling symlink", "gone/0001.png"),
    ),
    Case("symlink_loop", "rgb/0001.png a symlink loop", "ingest", _loop, True, ("rgb/0001.png", "symlink loop")),
    Case("rgb_16bit", "16-bit RGB PNG", "ingest", _rgb16, True, ("rgb/0001.png", "8-bit", "found 16-bit RGB")),
    Case("rgb_rgba", "RGBA PNG (4 channels)", "ingest", _rgba, True, ("rgb/0001.png", "found 8-bit RGBA")),
    Case("rgb_grey", "greyscale PNG as RGB", "ingest", _grey, True, ("rgb/0001.png", "found 8-bit greyscale")),
    Case(
        "unpadded",
        "unpadded names `0.png`, `1.png`",
        "ingest",
        _rename(lambda k, ext: f"{k}{ext}"),
        False,
        ("rgb/0.png",),
    ),
    Case(
        "upper_ext",
        "upper-case extension `0000.PNG`",
        "ingest",
        _rename(lambda k, ext: f"{k:04d}{ext.upper()}"),
        False,
        ("rgb/0000.PNG",),
    ),
    Case(
        "duplicate",
        "`0001.png` and `1.png` both present",
        "ingest",
        _duplicate,
        True,
        ("rgb", "frame 1 appears twice", "0001.png", "1.png"),
    ),
    Case(
        "stray_files",
        "other files in rgb/ (`notes.txt`, `0001.jpg`)",
        "ingest",
        _stray,
        False,
        ("rgb/notes.txt", "ignored", "rgb/0001.jpg"),
    ),
    Case(
        "zero_depth",
        "depth frame all 0 (no reading)",
        "ingest",
        _zero_depth,
        True,
        ("depth/0001.png", "no valid depth reading"),
    ),
    # predict
    Case(
        "depth_size",
        "`--depth` of another size than the image",
        "predict",
        _depth_other_size,
        True,
        ("d.png", "32x24", "f.png", "64x48"),
    ),
    Case(
        "camera_size",
        "`--camera` width/height not the image's",
        "predict",
        _camera_other_size,
        True,
        ("camera.json", "128x96", "f.png", "64x48"),
    ),
    Case(
        "depth_alone",
        "`--depth` without `--camera`",
        "predict",
        None,
        True,
        ("--depth needs --camera",),
        args=("f.png", "--model", "model.pt", "--depth", "d.png"),
    ),
    Case(
        "camera_alone",
        "`--camera` without `--depth`",
        "predict",
        None,
        True,
        ("--camera needs --depth",),
        args=("f.png", "--model", "model.pt", "--camera", "camera.json"),
    ),
    Case(
        "model_missing",
        "`--model` file missing",
        "predict",
        None,
        True,
        ("nothing.pt", "missing model file"),
        args=("f.png", "--model", "nothing.pt"),
    ),
    Case("model_text", "model file is text", "predict", _model_text, True, ("model.pt", "not a torch checkpoint")),
    Case("model_empty", "model file is empty", "predict", _model_empty, True, ("model.pt", "not a torch checkpoint")),
    Case(
        "model_no_config",
        "torch file without `config`",
        "predict",
        _model_no_config,
        True,
        ("model.pt", "missing key(s) config"),
    ),
    Case(
        "model_list",
        "torch file holding a list",
        "predict",
        _model_list,
        True,
        ("model.pt", "not an autograsp checkpoint", "list"),
    ),
    Case(
        "model_wrong_weights",
        "weights that do not fit the config",
        "predict",
        _model_wrong_weights,
        True,
        ("model.pt", "weights do not fit"),
    ),
    Case(
        "model_torch_payload",
        "torch file with a code payload",
        "predict",
        _model_torch_payload,
        True,
        ("model.pt", "refused", "posix.mkdir"),
    ),
    Case(
        "model_pickle_payload",
        "plain pickle with a code payload",
        "predict",
        _model_pickle_payload,
        True,
        ("model.pt", "refused"),
    ),
    Case(
        "rgd_noscale",
        "rgd model without `depth_scale_m`",
        "predict",
        None,
        True,
        ("rgd_noscale.pt", "no depth_scale_m"),
        args=("f.png", "--model", "rgd_noscale.pt", "--depth", "d.png", "--camera", "camera.json"),
    ),
    Case(
        "rgd_ok",
        "rgd model with `depth_scale_m` (was: Double/Float error)",
        "predict",
        None,
        False,
        (),
        args=("f.png", "--model", "rgd.pt", "--depth", "d.png", "--camera", "camera.json", "--score-threshold", "0"),
    ),
    # issue 44, case 1: --force never deletes a recording; a failure keeps the old OUT
    Case(
        "label_out_contains_recording",
        "`label rec/train/seq01 --out rec/train --force`",
        "cli",
        None,
        True,
        ("rec/train", "contains the input recording"),
        args=("label", REC, "--out", "rec/train", "--force"),
    ),
    Case(
        "label_out_is_recording",
        "`label REC --out REC --force`",
        "cli",
        None,
        True,
        ("is the input recording",),
        args=("label", REC, "--out", REC, "--force"),
    ),
    Case(
        "label_fails_after_force",
        "`label --out old --force` that fails (one frame: no pair)",
        "cli",
        _single_frame_recording,
        True,
        ("no consecutive frame pair",),
        args=("label", "one/train/s1", "--out", "old", "--force"),
    ),
    Case(
        "export_over_recording",
        "`export labels --format cornell --out rec --force`",
        "cli",
        None,
        True,
        ("rec", "contains the input recording"),
        args=(
            "export",
            "labels",
            "--format",
            "cornell",
            "--out",
            "rec",
            "--force",
            "--grasps",
            "g.parquet",
            "--qa",
            "q.parquet",
        ),
    ),
    Case(
        "export_out_dot",
        "`export labels --format cornell --out . --force`",
        "cli",
        None,
        True,
        ("would replace the current folder",),
        args=(
            "export",
            "labels",
            "--format",
            "cornell",
            "--out",
            ".",
            "--force",
            "--grasps",
            "g.parquet",
            "--qa",
            "q.parquet",
        ),
    ),
    Case(
        "export_out_file",
        "`export labels --format cvat --out <a file>`",
        "cli",
        None,
        True,
        ("g.parquet", "not a folder"),
        args=(
            "export",
            "labels",
            "--format",
            "cvat",
            "--out",
            "g.parquet",
            "--grasps",
            "g.parquet",
            "--qa",
            "q.parquet",
        ),
    ),
    Case(
        "export_cvat_into_recording",
        "`export labels --format cvat --out rec/train/seq01 --force`",
        "cli",
        None,
        True,
        ("is the recording",),
        args=(
            "export",
            "labels",
            "--format",
            "cvat",
            "--out",
            REC,
            "--force",
            "--grasps",
            "g.parquet",
            "--qa",
            "q.parquet",
        ),
    ),
    Case(
        "import_frames_out_holds_input",
        "`import frames src --out src --force`",
        "cli",
        None,
        True,
        ("contains the input",),
        args=(
            "import",
            "frames",
            REC,
            "--out",
            REC,
            "--rgb",
            "rgb/*.png",
            "--depth",
            "depth/*.png",
            "--fx",
            "60",
            "--fy",
            "60",
            "--cx",
            "31.5",
            "--cy",
            "23.5",
            "--force",
        ),
    ),
    # case 2: imports all or nothing, every value checked first
    Case(
        "cvat_second_box_1e308",
        "CVAT, 2nd image's box at ±1e308",
        "cli",
        _cvat(dict(xtl=-1e308, ytl=15.5, xbr=1e308, ybr=25.5)),
        True,
        ("annotations.xml", "0001.png", "NaN or infinite"),
        args=(*IMPORT, "--format", "cvat", "in/annotations.xml"),
    ),
    Case(
        "labelstudio_second_box_1e308",
        "Label Studio, 2nd task's box at ±1e308",
        "cli",
        _labelstudio(_ls_task(0), _ls_task(1, {"x": -1e308, "width": 1e308})),
        True,
        ("tasks.json", "task 1", "NaN or infinite"),
        args=(*IMPORT, "--format", "labelstudio", "in/tasks.json"),
    ),
    Case(
        "jacquard_1e308",
        "Jacquard `320;210;30;1e308;1e308`",
        "cli",
        _write("in/0001_grasps.txt", "30;20;30;1e308;1e308\n"),
        True,
        ("0001_grasps.txt", "sides", "diagonal"),
        args=(*IMPORT, "--format", "jacquard", "in/0001_grasps.txt"),
    ),
    Case(
        "labelstudio_frame_negative",
        'Label Studio `"frame": -1`',
        "cli",
        _labelstudio(_ls_task(-1)),
        True,
        ("data.frame", "-1"),
        args=(*IMPORT, "--format", "labelstudio", "in/tasks.json"),
    ),
    Case(
        "labelstudio_frame_true",
        'Label Studio `"frame": true`',
        "cli",
        _labelstudio(_ls_task(True)),
        True,
        ("data.frame", "true"),
        args=(*IMPORT, "--format", "labelstudio", "in/tasks.json"),
    ),
    Case(
        "labelstudio_x_string",
        'Label Studio `"x": "45"`',
        "cli",
        _ls_raw('"45"'),
        True,
        ("value.x", "not a number", "string"),
        args=(*IMPORT, "--format", "labelstudio", "in/tasks.json"),
    ),
    Case(
        "labelstudio_x_true",
        'Label Studio `"x": true`',
        "cli",
        _ls_raw("true"),
        True,
        ("value.x", "not a number", "boolean"),
        args=(*IMPORT, "--format", "labelstudio", "in/tasks.json"),
    ),
    Case(
        "labelstudio_annotations_string",
        'Label Studio `"annotations": "abc"`',
        "cli",
        _labelstudio(_ls_task(0), _ls_task(1, annotations="abc")),
        True,
        ("'annotations' must be a list",),
        args=(*IMPORT, "--format", "labelstudio", "in/tasks.json"),
    ),
    Case(
        "labels_manual_symlink",
        "`labels_manual` a symlink out of the recording",
        "cli",
        _symlinked_labels,
        True,
        ("labels_manual", "is a symlink"),
        args=(*IMPORT, "--format", "cornell", "in/0001.txt"),
    ),
    # case 4: one error path, no traceback
    Case(
        "labelstudio_nested",
        "Label Studio file nested 100,000 levels",
        "cli",
        _labelstudio(text="[" * 100_000 + "]" * 100_000),
        True,
        ("tasks.json", "nested deeper than"),
        args=(*IMPORT, "--format", "labelstudio", "in/tasks.json"),
    ),
    Case(
        "labelstudio_long_number",
        "Label Studio number of 5,000 digits",
        "cli",
        _ls_raw("9" * 5000),
        True,
        ("tasks.json", "too long"),
        args=(*IMPORT, "--format", "labelstudio", "in/tasks.json"),
    ),
    Case(
        "camera_nested",
        "camera.json nested 100,000 levels (predict)",
        "cli",
        _camera_json('{"a": ' + "[" * 100_000 + "]" * 100_000 + "}"),
        True,
        ("camera.json", "nested deeper than"),
        args=P,
    ),
    Case(
        "camera_long_number",
        "camera.json number of 5,000 digits (predict)",
        "cli",
        _camera_json(json.dumps(CAMERA)[:-1] + ', "serial": ' + "7" * 5000 + "}"),
        True,
        ("camera.json", "too long"),
        args=P,
    ),
    Case(
        "predict_out_folder",
        "`predict --out <a folder>`",
        "cli",
        _write("adir/x", ""),
        True,
        ("adir", "--out is a folder"),
        args=(*P[:-2], "--out", "adir"),
    ),
    Case(
        "onnx_meta_list",
        "ONNX file whose autograsp metadata is a list",
        "cli",
        _onnx("[1, 2]"),
        True,
        ("m.onnx", "not a JSON object"),
        args=("predict", "f.png", "--model", "m.onnx"),
    ),
    Case(
        "onnx_meta_no_size",
        "ONNX metadata without a whole `size`",
        "cli",
        _onnx('{"size": "96"}'),
        True,
        ("m.onnx", "size must be a positive whole number"),
        args=("predict", "f.png", "--model", "m.onnx"),
    ),
    Case(
        "bag_depth_scale_fine",
        "`import bag --depth-scale 1e-9` (every reading saturated)",
        "cli",
        _bag(0.4),
        False,
        ("warning:", "100 % of the depth readings clipped to 65535"),
        args=("import", "bag", "in.bag", "--out", "bag/train/s1", "--depth-scale", "1e-9"),
    ),
    Case(
        "bag_depth_scale_coarse",
        "`import bag --depth-scale 1` (readings at 0.4 m written as 0)",
        "cli",
        _bag(0.4),
        False,
        ("warning:", "100 % of the depth readings written as 0"),
        args=("import", "bag", "in.bag", "--out", "bag/train/s1", "--depth-scale", "1"),
    ),
    # case 3: predict checks its frame
    Case(
        "depth_8bit_no_encoding",
        "8-bit depth, camera.json without `depth_encoding`",
        "predict",
        _depth_8bit,
        True,
        ("d.png", "8-bit depth", "depth_encoding linear8"),
    ),
    Case(
        "fx_normalised",
        "camera.json `fx: 0.9` (normalised intrinsics), `--view frame`",
        "predict",
        _camera_json(json.dumps({**CAMERA, "fx": 0.9, "fy": 0.9})),
        True,
        ("camera.json", "fx = 0.9 px"),
        args=(*P[1:-2], "--view", "frame"),
    ),
    Case(
        "fx_tiny",
        "camera.json `fx: 1e-300`",
        "predict",
        _camera_json(json.dumps({**CAMERA, "fx": 1e-300})),
        True,
        ("camera.json", "fx = 1e-300 px"),
    ),
    Case(
        "too_many_views",
        "`--view frame --view-scales 0.01` (views of 1 px)",
        "predict",
        None,
        True,
        ("views", "more than the 400"),
        args=(*P[1:-2], "--view", "frame", "--view-scales", "0.01"),
    ),
    Case("huge_png", "a 20000x20000 PNG", "predict", _huge_png, True, ("f.png", "400 MP", "more than the 40 MP")),
    Case(
        "threshold_nan",
        "`--score-threshold nan`",
        "predict",
        None,
        True,
        ("--score-threshold",),
        args=(*P[1:-2], "--score-threshold", "nan"),
    ),
    Case(
        "overlay_txt",
        "`--overlay o.txt`",
        "predict",
        None,
        True,
        ("o.txt", "--overlay must end in"),
        args=(*P[1:-2], "--overlay", "o.txt"),
    ),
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
    return Outcome(
        _strip(msg, ws),
        r.exit_code != 0,
        exit_code=r.exit_code,
        out_text=(ws / "grasps.json").read_text(),
        payload_ran=(ws / MARKER).exists(),
    )


def snapshot(ws: Path) -> dict[str, object]:
    """Every path below ``ws`` -> its bytes (a file), ``"<dir>"`` or ``"-> target"`` (a symlink, not followed)."""
    out = {}
    for d, dirs, files in os.walk(ws):
        for name in dirs + files:
            p = Path(d) / name
            rel = str(p.relative_to(ws))
            out[rel] = f"-> {os.readlink(p)}" if p.is_symlink() else "<dir>" if p.is_dir() else p.read_bytes()
    return out


def _invoke(ws: Path, args) -> tuple[object, list[str]]:
    """``autograsp <args>`` run in ``ws``: (click result, workspace paths it added, removed or rewrote)."""
    from typer.testing import CliRunner

    from autograsp.cli import app

    before = snapshot(ws)
    cwd = os.getcwd()
    os.chdir(ws)
    try:
        r = CliRunner().invoke(app, list(args))
    finally:
        os.chdir(cwd)
    after = snapshot(ws)
    changed = sorted(k for k in before.keys() | after.keys() if before.get(k) != after.get(k))
    return r, changed


def run_cli(case: Case, ws: Path, models_from: Path | None = None) -> Outcome:
    make_cli_workspace(ws, models_from)
    if case.damage is not None:
        case.damage(ws)
    r, changed = _invoke(ws, case.args)
    if r.exception is not None and not isinstance(r.exception, SystemExit):
        raise r.exception
    text = (
        (r.stderr or "").strip()
        if r.exit_code
        else " ".join(t for t in ((r.stderr or "").strip(), r.stdout.strip()) if t)
    )
    msg = _strip(f"exit {r.exit_code}: {text}", ws)
    if not r.exit_code:
        msg = msg.replace(str(Path(ws).resolve()), ".")
    return Outcome(msg, r.exit_code != 0, exit_code=r.exit_code, changed=changed)


def run_case(case: Case, ws: Path, models_from: Path | None = None) -> Outcome:
    """Run one case in the empty folder ``ws``."""
    if case.stage == "ingest":
        return run_ingest(case, ws)
    if case.stage == "cli":
        return run_cli(case, ws, models_from)
    return run_predict(case, ws, models_from)
