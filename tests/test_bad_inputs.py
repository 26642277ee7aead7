"""Issue 9 item 5: no bad input gets through ingest or predict (cases in tests/bad_inputs_cases.py)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bad_inputs_cases as C  # noqa: E402

REPO_ROOT = Path(__file__).resolve().parents[1]

from autograsp.io.camera import Camera  # noqa: E402
from autograsp.io.images import BadInput, read_depth_raw, read_rgb, write_png  # noqa: E402

from lazy import lazy

torch = lazy("torch")
pytestmark = pytest.mark.torch  # its tests share the one xdist worker that imports torch (conftest.py)
mdata = lazy("autograsp.model.data")
mdet = lazy("autograsp.model.detector")
mpred = lazy("autograsp.model.predict")
mtrain = lazy("autograsp.model.train")

INGEST = [c for c in C.CASES if c.stage == "ingest"]
PREDICT = [c for c in C.CASES if c.stage == "predict"]
CLI = [c for c in C.CASES if c.stage == "cli"]


@pytest.fixture(scope="module")
def models(tmp_path_factory) -> Path:
    """The predict workspace's model files, built once."""
    d = tmp_path_factory.mktemp("models")
    C.make_predict_workspace(d)
    return d


@pytest.mark.parametrize("case", INGEST, ids=[c.id for c in INGEST])
def test_ingest_bad_input(case, tmp_path):
    out = C.run_ingest(case, tmp_path)
    for s in case.expect:
        assert s in out.message, (s, out.message)
    others = [s for s in C.SEQUENCES if s != C.VICTIM]
    assert set(others) <= set(out.processed), out.message  # the rest is still processed
    if case.refused:
        assert out.refused and C.VICTIM not in out.processed
        assert f"raw/{C.VICTIM}/" in out.message  # names the file
    else:
        assert not out.refused and C.VICTIM in out.processed
        # the tables hold the real files: every path exists and decodes
        for r in out.frames.itertuples():
            assert read_rgb(tmp_path / r.rgb_path).shape == (C.H, C.W, 3)
            assert read_depth_raw(tmp_path / r.depth_path).shape == (C.H, C.W)
        assert len(out.frames) == 3 * len(C.SEQUENCES)


def test_unpadded_names_keep_frame_order(tmp_path):
    out = C.run_ingest(C.BY_ID["unpadded"], tmp_path)
    v = out.frames[(out.frames.split == "train") & (out.frames.sequence == "a")]
    assert list(v.frame) == [0, 1, 2]
    assert list(v.rgb_path) == [f"raw/train/a/rgb/{k}.png" for k in range(3)]
    assert list(v.depth_path) == [f"raw/train/a/depth/{k}.png" for k in range(3)]


def test_zero_depth_in_an_other_sequence_leaves_it_alone(tmp_path):
    out = C.run_ingest(C.BY_ID["zero_depth"], tmp_path)
    kept = out.frames[out.frames.split + "/" + out.frames.sequence != C.VICTIM]
    assert len(kept) == 6 and all(read_depth_raw(tmp_path / p).any() for p in kept.depth_path)


@pytest.mark.parametrize("case", PREDICT, ids=[c.id for c in PREDICT])
def test_predict_bad_input(case, tmp_path, models):
    out = C.run_predict(case, tmp_path, models_from=models)
    assert not out.payload_ran  # a pickled payload is never executed
    for s in case.expect:
        assert s in out.message, (s, out.message)
    assert "Aborted" not in out.message and "Traceback" not in out.message
    if case.refused:
        assert out.exit_code == 2 and out.message.startswith("exit 2: error: "), out.message
        assert out.out_text == C.EARLIER  # the earlier result is not overwritten
    else:
        assert out.exit_code == 0, out.message
        assert '"grasps": [' in out.out_text


@pytest.mark.parametrize("case", CLI, ids=[c.id for c in CLI])
def test_cli_bad_input(case, tmp_path, models):
    """Issue 44: a refused command says ``error: <file>: <reason>``, exits 2 and leaves every file as it was;
    an accepted one with a warning says ``warning: ...``."""
    out = C.run_cli(case, tmp_path, models_from=models)
    for s in case.expect:
        assert s in out.message, (s, out.message)
    assert "Traceback" not in out.message and "Aborted" not in out.message
    if case.refused:
        assert out.exit_code == 2 and out.message.startswith("exit 2: error: "), out.message
        assert out.changed == [], f"{out.message}; changed: {out.changed[:5]}"  # nothing written, nothing lost
    else:
        assert out.exit_code == 0, out.message


def test_payload_is_not_executed_by_detector_load(tmp_path, models):
    C.make_predict_workspace(tmp_path, models_from=models)
    for damage in (C._model_torch_payload, C._model_pickle_payload):
        damage(tmp_path)
        with pytest.raises(BadInput, match="model.pt: refused"):
            mpred.Detector.load(tmp_path / "model.pt")
        assert not (tmp_path / C.MARKER).exists()


@pytest.mark.slow  # a training step of a detector, then a resume checkpoint loaded into a second one
def test_save_checkpoint_loads_with_weights_only(tmp_path):
    torch.manual_seed(0)
    cfg = mdet.DetectorConfig(**C.SMALL, depth_scale_m=0.0001)
    model = mdet.build_detector(cfg, pretrained=False, log=lambda *_: None)
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    model.train()
    x = [torch.rand(3, 96, 96)]
    t = [{"boxes": torch.tensor([[20.0, 30.0, 60.0, 50.0]]), "labels": torch.tensor([3])}]
    sum(model(x, t).values()).backward()
    opt.step()  # optimizer state with tensors, as in the resume checkpoint
    mtrain.save_checkpoint(tmp_path / "resume.pt", model, opt, 1, cfg, {"labels": "auto", "seed": 0}, [1.5])
    ck = torch.load(tmp_path / "resume.pt", weights_only=True)
    assert ck["step"] == 1 and ck["optimizer"]["state"]
    det = mpred.Detector.load(tmp_path / "resume.pt")
    for k, v in model.state_dict().items():
        assert torch.equal(det.model.state_dict()[k], v), k
    assert det.depth_scale_m == 0.0001  # the checkpoint's config carries the training depth scale


@pytest.fixture(scope="module")
def rgd_net():
    """One untrained rgd network (building one is most of these tests' time); each test wraps it in its own
    :class:`Detector` with the depth scale it needs. Prediction does not change it."""
    torch.manual_seed(0)
    return mdet.build_detector(mdet.DetectorConfig(**C.SMALL, input="rgd"), pretrained=False, log=lambda *_: None)


@pytest.fixture(scope="module")
def rgb_net():
    torch.manual_seed(0)
    return mdet.build_detector(mdet.DetectorConfig(**C.SMALL), pretrained=False, log=lambda *_: None)


def _rgd_detector(net, scale):
    return mpred.Detector(net, mdet.DetectorConfig(**C.SMALL, input="rgd", depth_scale_m=scale))


def test_rgd_predict_converts_metres_with_the_training_scale(monkeypatch, rgd_net):
    det = _rgd_detector(rgd_net, 0.0001)
    seen = {}
    real = det.predict_resized

    def spy(rgb, depth_raw=None):
        seen["depth"] = depth_raw
        seen["tensor"] = mdata.image_tensor(rgb, depth_raw, "rgd")
        return real(rgb, depth_raw)

    monkeypatch.setattr(det, "predict_resized", spy)
    rgb = np.random.default_rng(0).integers(0, 256, (C.H, C.W, 3), dtype=np.uint8)
    depth = np.full((C.H, C.W), 0.9, np.float32)
    depth[:5] = np.nan  # no reading
    det.predict(rgb, depth, Camera(C.W, C.H, 60, 60, 31.5, 23.5, 0.001), score_threshold=0.0)
    d = seen["depth"]
    assert d.dtype == np.uint16 and d.shape == (96, 96)
    assert set(np.unique(d)) <= {0, 9000} and (d == 9000).sum() > 0  # 0.9 m / 0.0001 m per unit
    assert seen["tensor"].dtype == torch.float32


def test_image_tensor_rgd_is_float32():
    rgb = np.zeros((8, 8, 3), np.uint8)
    d = np.arange(64, dtype=np.uint16).reshape(8, 8) * 10
    x = mdata.image_tensor(rgb, d, "rgd")
    assert x.dtype == torch.float32 and x.shape == (3, 8, 8)
    assert float(x[2].max()) == 1.0 and float(x[2, 0, 0]) == 0.0


def test_rgd_without_scale_is_refused(rgd_net):
    with pytest.raises(BadInput, match="depth_scale_m"):
        _rgd_detector(rgd_net, None).predict(np.zeros((C.H, C.W, 3), np.uint8), np.full((C.H, C.W), 0.9))


def test_rgb_detector_needs_no_scale(models):
    det = mpred.Detector.load(models / "model.pt")  # C.save_model(path, "rgb"): a checkpoint without depth_scale_m
    assert det.depth_scale_m is None
    assert isinstance(det.predict(np.zeros((C.H, C.W, 3), np.uint8), score_threshold=0.0), list)


@pytest.mark.parametrize(
    "depth_shape,cam_size,match",
    [
        ((24, 32), (C.W, C.H), "depth is 32x24 but the RGB image is 64x48"),
        ((C.H, C.W), (2 * C.W, 2 * C.H), "camera is 128x96 but the RGB image is 64x48"),
    ],
)
def test_library_predict_refuses_other_sizes(depth_shape, cam_size, match, rgb_net):
    det = mpred.Detector(rgb_net, mdet.DetectorConfig(**C.SMALL))
    cam = Camera(*cam_size, 60, 60, 31.5, 23.5, 0.001)
    with pytest.raises(BadInput, match=match):
        det.predict(np.zeros((C.H, C.W, 3), np.uint8), np.full(depth_shape, 0.9), cam)


def test_depth_units():
    d = np.array([[0.9, 0.0, np.nan, np.inf]])
    assert mpred.depth_units(d, 0.001).tolist() == [[900, 0, 0, 0]]
    assert mpred.depth_units(d, 0.0001).tolist() == [[9000, 0, 0, 0]]
    with pytest.raises(BadInput, match="negative"):
        mpred.depth_units(np.array([[-0.1]]), 0.001)


def test_write_png_replaces_atomically(tmp_path):
    write_png(tmp_path / "a.png", np.zeros((4, 4), np.uint16))
    write_png(tmp_path / "a.png", np.full((4, 4), 7, np.uint16))
    assert [p.name for p in tmp_path.iterdir()] == ["a.png"]  # no temporary file left behind
    assert read_depth_raw(tmp_path / "a.png").max() == 7


@pytest.mark.slow  # re-runs every case above (3 detectors built, 10 predict CLI runs) to regenerate the table
def test_readme_bad_input_table_is_the_generated_one():
    """docs/bad-inputs.md's table of bad inputs is generated from these cases (tools/bad_inputs_table.py --write)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("bad_inputs_table", REPO_ROOT / "tools" / "bad_inputs_table.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    readme = (REPO_ROOT / "docs" / "bad-inputs.md").read_text()
    a, b = readme.index(tool.START) + len(tool.START), readme.index(tool.END)
    assert readme[a:b].strip() == tool.table().strip(), "run: python tools/bad_inputs_table.py --write"
