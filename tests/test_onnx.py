"""ONNX export (`autograsp export model --format onnx`) and ONNX Runtime inference through Detector.load."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

from autograsp.cli import app
from autograsp.io.images import BadInput

from lazy import lazy

torch = lazy("torch")
pytestmark = pytest.mark.torch  # its tests share the one xdist worker that imports torch (conftest.py)
mdet = lazy("autograsp.model.detector")
mpred = lazy("autograsp.model.predict")


def frame(seed: int, w: int = 640, h: int = 480) -> tuple[np.ndarray, np.ndarray]:
    """A textured RGB frame and a depth (m) with a few raised discs on a 0.95 m plane."""
    rng = np.random.default_rng(seed)
    rgb = (rng.random((h, w, 3)) * 255).astype(np.uint8)
    d = np.full((h, w), 0.95)
    yy, xx = np.mgrid[:h, :w]
    for _ in range(5):
        cx, cy, r = rng.uniform(0, w), rng.uniform(0, h), rng.uniform(15, 50)
        d[(xx - cx) ** 2 + (yy - cy) ** 2 < r * r] -= 0.05
        rgb[(xx - cx) ** 2 + (yy - cy) ** 2 < r * r] = rng.integers(0, 255, 3)
    return rgb, d


def write_checkpoint(path, bias_background: float | None = None) -> None:
    """A random-init (seed 0) default detector in checkpoint form; ``bias_background`` pushes every RoI to
    the background class (no detection above torchvision's 0.01)."""
    torch.manual_seed(0)
    cfg = mdet.DetectorConfig()
    m = mdet.build_detector(cfg, pretrained=False, log=lambda *_: None)
    if bias_background is not None:
        with torch.no_grad():
            m.roi_heads.box_predictor.cls_score.bias[0] = bias_background
    torch.save({"config": cfg.to_dict(), "state_dict": m.state_dict()}, path)


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    d = tmp_path_factory.mktemp("onnx")
    write_checkpoint(d / "det.pt")
    r = CliRunner().invoke(
        app, ["export", "model", "--format", "onnx", "--model", str(d / "det.pt"), "--out", str(d / "det.onnx")]
    )
    assert r.exit_code == 0, r.output
    assert "det.onnx" in r.output
    return mpred.Detector.load(d / "det.pt"), mpred.Detector.load(d / "det.onnx")


def matched(a: np.ndarray, b: np.ndarray, tol: float) -> bool:
    """Same number of rows and row i of a equals row i of b within tol."""
    return a.shape == b.shape and bool(np.all(np.abs(a - b) <= tol))


@pytest.mark.slow  # exports a ResNet-18 Faster R-CNN: about 20 s on 2 cores
def test_onnxruntime_gives_the_torch_detections(exported):
    ref, ort = exported
    assert type(ort.model).__name__ == "OrtNet"
    n = 0
    for seed in range(3):
        rgb, d = frame(seed)
        a = ref.predict(rgb, d, score_threshold=0.0, top_k=50)
        b = ort.predict(rgb, d, score_threshold=0.0, top_k=50)
        ra = np.array([[g["x"], g["y"], g["w"], g["h"]] for g in a])
        rb = np.array([[g["x"], g["y"], g["w"], g["h"]] for g in b])
        assert [g["angle_class"] for g in a] == [g["angle_class"] for g in b]
        assert matched(ra, rb, 1.0), np.abs(ra - rb).max()
        assert matched(np.array([g["score"] for g in a]), np.array([g["score"] for g in b]), 1e-4)
        n += len(a)
    assert n > 0  # the comparison compared something


@pytest.mark.slow
def test_no_detection_at_all_is_an_empty_answer_not_an_onnxruntime_error(tmp_path):
    # pytorch/vision#2380: an exported Faster R-CNN failed in ONNX Runtime when no box passed the threshold
    write_checkpoint(tmp_path / "bg.pt", bias_background=30.0)
    r = CliRunner().invoke(app, ["export", "model", "--model", str(tmp_path / "bg.pt")])
    assert r.exit_code == 0, r.output
    rgb, d = frame(0)
    ref, ort = mpred.Detector.load(tmp_path / "bg.pt"), mpred.Detector.load(tmp_path / "bg.onnx")
    small, small_d = rgb[:227, :227], (d[:227, :227] / 0.001).astype(np.uint16)
    assert len(ref.predict_resized(small, small_d)[0]) == 0
    rects, scores, cls = ort.predict_resized(small, small_d)
    assert rects.shape == (0, 5) and scores.shape == (0,) and cls.shape == (0,)


def test_a_file_that_is_not_onnx_is_refused_naming_it(tmp_path):
    bad = tmp_path / "x.onnx"
    bad.write_bytes(b"not a protobuf at all")
    with pytest.raises(BadInput, match=r"x\.onnx: not an ONNX model"):
        mpred.Detector.load(bad)
    with pytest.raises(BadInput, match="missing model file"):
        mpred.Detector.load(tmp_path / "none.onnx")


def test_export_refuses_an_unknown_format(tmp_path):
    r = CliRunner().invoke(app, ["export", "model", "--format", "tflite", "--model", str(tmp_path / "d.pt")])
    assert r.exit_code == 2 and "--format tflite: unknown" in r.output


@pytest.mark.slow  # exports and calibrates a ResNet-18 Faster R-CNN: about 40 s on 2 cores
def test_int8_export_keeps_the_float_detections(exported, tmp_path):
    import onnx

    from autograsp.model.data import image_tensor
    from autograsp.model.onnx import INT8_KEY, export_onnx, head_convs

    ref, fp32 = exported
    cal = []
    for seed in range(8):
        rgb, d = frame(10 + seed, 227, 227)
        cal.append(image_tensor(rgb, (d / 0.001).astype(np.uint16), "rgd").numpy())
    export_onnx(ref, tmp_path / "q.onnx", calibration=cal)
    m = onnx.load(str(tmp_path / "q.onnx"))
    ops = {n.op_type for n in m.graph.node}
    assert {"QuantizeLinear", "DequantizeLinear"} <= ops  # the convolutions run in 8 bits
    assert {p.key: p.value for p in m.metadata_props}[INT8_KEY] == "8"
    # the RPN's two 1x1 heads stay float, every other convolution reads 8-bit weights and activations
    dq = {o for n in m.graph.node if n.op_type == "DequantizeLinear" for o in n.output}
    convs = {n.name: bool(set(n.input) & dq) for n in m.graph.node if n.op_type == "Conv"}
    assert sorted(k for k, q8 in convs.items() if not q8) == sorted(head_convs(m))
    assert len(head_convs(m)) == 2 and sum(convs.values()) == len(convs) - 2
    q = mpred.Detector.load(tmp_path / "q.onnx")

    def hits(other: int) -> tuple[int, int]:
        # each float grasp of frame `seed` among the 8-bit ones of frame `seed + other`: same class, within 3 px
        n = total = 0
        for seed in range(3):
            a = fp32.predict(*frame(seed), score_threshold=0.0, top_k=10, covered_rise_m=0)
            b = q.predict(*frame(seed + other), score_threshold=0.0, top_k=30, covered_rise_m=0)
            rb = np.array([[g["x"], g["y"], g["w"], g["h"], g["angle_class"]] for g in b])
            for g in a:
                near = np.abs(rb[:, :4] - [g["x"], g["y"], g["w"], g["h"]]).max(axis=1) <= 3.0
                n += bool(np.any(near & (rb[:, 4] == g["angle_class"])))
                total += 1
        return n, total

    # A random-init network scores every candidate about 0.11, so 8-bit rounding reorders its top 10 and the
    # share kept depends on the CPU's int8 kernels: 24+ of 30 on an Intel without VNNI, 23 on an AMD EPYC with
    # it. Against another frame's 8-bit detections (chance) 3 of 30. A broken quantisation falls to chance.
    same, total = hits(0)
    chance, _ = hits(5)
    assert total == 30 and same >= 0.6 * total and chance <= 0.3 * total, (same, chance, total)
