"""The inference settings travel with the model: finetune's release writes them into the checkpoint, the ONNX
export into its metadata, and ``Detector.predict`` / ``autograsp predict`` run a model with its own settings."""

from __future__ import annotations

import json
import logging

import numpy as np
import pytest
from typer.testing import CliRunner

from autograsp.cli import app
from autograsp.config import load_params
from autograsp.config.inference import LEGACY, InferenceParams
from autograsp.io.camera import Camera
from conftest import REPO as ROOT
from lazy import lazy

torch = lazy("torch")
pytestmark = pytest.mark.torch
mdet = lazy("autograsp.model.detector")
mpred = lazy("autograsp.model.predict")
mtrain = lazy("autograsp.model.train")
mft = lazy("autograsp.model.finetune")

TINY = dict(family="grconv", size=96, crop_px=96, grconv_width=8, grconv_blocks=1, input="rgb", input_m_per_px=0.004)


def recipe_settings() -> InferenceParams:
    """The mixed-real recipe's inference block (recipes/mixed-real.txt over params.yaml)."""
    lines = [
        s
        for s in (ln.strip() for ln in (ROOT / "recipes" / "mixed-real.txt").read_text().splitlines())
        if s and not s.startswith("#")
    ]
    return load_params(ROOT / "params.yaml", lines).inference


def scene(w: int = 200, h: int = 150):
    """A table at 0.6 m with three raised boxes, a textured RGB and its camera."""
    rng = np.random.default_rng(3)
    rgb = (rng.random((h, w, 3)) * 255).astype(np.uint8)
    depth = np.full((h, w), 0.6)
    for x0, y0 in ((30, 30), (110, 60), (60, 100)):
        depth[y0 : y0 + 25, x0 : x0 + 40] = 0.55
        rgb[y0 : y0 + 25, x0 : x0 + 40] = rng.integers(0, 255, 3)
    return rgb, depth, Camera(w, h, 300.0, 300.0, (w - 1) / 2, (h - 1) / 2, 0.001)


@pytest.fixture()
def released(tmp_path):
    """A tiny random-init detector: its training checkpoint and its release with the recipe's settings."""
    torch.manual_seed(0)
    cfg = mdet.DetectorConfig(**TINY)
    net = mdet.build_detector(cfg, pretrained=False, log=lambda *_: None)
    mtrain.save_checkpoint(tmp_path / "detector.pt", net, None, 0, cfg, {}, [])
    mft.release_checkpoint(tmp_path / "detector.pt", tmp_path / "final.pt", recipe_settings())
    return tmp_path


def test_the_settings_round_trip_through_pt_and_onnx(released):
    from autograsp.model.onnx import export_onnx

    want = recipe_settings()
    assert want.workspace == "support" and want.view_scales == (1.4, 1.0, 0.7, 0.5)
    pt = mpred.Detector.load(released / "final.pt")
    assert pt.settings == want and pt.settings_from_file
    export_onnx(pt, released / "final.onnx")
    onnx_det = mpred.Detector.load(released / "final.onnx")
    assert onnx_det.settings == want and onnx_det.settings_from_file
    first = (released / "final.pt").read_bytes()  # deterministic: the same source and settings, the same bytes
    mft.release_checkpoint(released / "detector.pt", released / "final.pt", want)
    assert (released / "final.pt").read_bytes() == first


def test_predict_with_no_argument_runs_the_model_as_its_settings_say(released):
    det = mpred.Detector.load(released / "final.pt")
    rgb, depth, cam = scene()
    s = det.settings
    mine, info = det.predict_with_info(rgb, depth, cam)
    spelled, info2 = det.predict_with_info(
        rgb,
        depth,
        cam,
        s.score_threshold,
        s.top_k,
        s.nms_iou,
        s.view,
        s.covered_rise_m,
        s.covered_scan_m,
        s.covered_end,
        s.workspace,
        s.view_scales,
    )
    assert mine == spelled and info == info2
    assert info["view"] == "frame" and info["view_scales"] == [1.4, 1.0, 0.7, 0.5] and "workspace" in info
    legacy, info3 = det.predict_with_info(rgb, depth, cam, **{k: v for k, v in LEGACY.to_dict().items()})
    assert info3["view"] == "centre" and "workspace" not in info3  # the old defaults are another run
    over, info4 = det.predict_with_info(rgb, depth, cam, view_scales=[1.0])
    assert "view_scales" not in info4 and info4["view"] == "frame"  # one argument overrides one setting


def test_a_file_without_settings_runs_with_the_old_defaults_and_says_so_once(released, caplog):
    with caplog.at_level(logging.WARNING, logger="autograsp.predict"):
        a = mpred.Detector.load(released / "detector.pt")
        mpred.Detector.load(released / "detector.pt")
    said = [r for r in caplog.records if "carries no inference settings" in r.getMessage()]
    assert len(said) == 1 and str(released / "detector.pt") in said[0].getMessage()
    assert a.settings == LEGACY and not a.settings_from_file


def test_a_file_whose_settings_are_not_valid_is_refused_naming_it(released):
    ck = torch.load(released / "final.pt", weights_only=True)
    ck["inference"]["score_threshold"] = float("nan")
    torch.save(ck, released / "bad.pt")
    with pytest.raises(mpred.BadInput, match=r"bad\.pt: inference\.score_threshold"):
        mpred.Detector.load(released / "bad.pt")


def test_cli_predict_defaults_to_the_model_and_shows_its_settings(released, tmp_path):
    from autograsp.io.images import write_depth, write_rgb

    rgb, depth, cam = scene()
    write_rgb(tmp_path / "f.png", rgb)
    write_depth(tmp_path / "d.png", depth, cam.depth_scale_m)
    (tmp_path / "camera.json").write_text(
        json.dumps(
            dict(
                width=cam.width,
                height=cam.height,
                fx=cam.fx,
                fy=cam.fy,
                cx=cam.cx,
                cy=cam.cy,
                depth_scale_m=cam.depth_scale_m,
            )
        )
    )
    model = str(released / "final.pt")
    shown = CliRunner().invoke(app, ["predict", "--model", model, "--show-settings"])
    assert shown.exit_code == 0, shown.output
    assert "the model file's" in shown.output and "workspace: support" in shown.output
    assert "view_scales: [1.4, 1.0, 0.7, 0.5]" in shown.output
    flagged = CliRunner().invoke(app, ["predict", "--model", model, "--show-settings", "--view", "centre"])
    assert "view: centre" in flagged.output and "workspace: support" in flagged.output
    res = CliRunner().invoke(
        app,
        [
            "predict",
            str(tmp_path / "f.png"),
            "--model",
            model,
            "--depth",
            str(tmp_path / "d.png"),
            "--camera",
            str(tmp_path / "camera.json"),
            "--out",
            str(tmp_path / "g.json"),
        ],
    )
    assert res.exit_code == 0, res.output
    out = json.loads((tmp_path / "g.json").read_text())
    from autograsp.io.images import read_depth

    det = mpred.Detector.load(released / "final.pt")
    api, info = det.predict_with_info(rgb, read_depth(tmp_path / "d.png", cam.depth_scale_m), cam)
    assert out["grasps"] == json.loads(json.dumps(api)) and out["info"]["view_scales"] == [1.4, 1.0, 0.7, 0.5]
    bad = CliRunner().invoke(app, ["predict", "--model", model, "--show-settings", "--top-k", "0"])
    assert bad.exit_code == 2 and "--top-k: at least 1" in bad.output
