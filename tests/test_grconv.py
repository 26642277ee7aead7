"""The pixel-wise family (model.family: grconv): targets drawn from rectangles, maps decoded back, the network's
shapes and losses, checkpoints, ONNX Runtime, and a few training steps that find the bars of the tiny table."""

from __future__ import annotations

import numpy as np
import pytest

from lazy import lazy

torch = lazy("torch")
G = lazy("autograsp.model.grconv")
mdet = lazy("autograsp.model.detector")
mpred = lazy("autograsp.model.predict")
mtrain = lazy("autograsp.model.train")
pytestmark = pytest.mark.torch  # its tests share the one xdist worker that imports torch (conftest.py)

TINY = dict(family="grconv", size=96, crop_px=96, grconv_width=8, grconv_blocks=1)


def test_targets_fill_the_centre_third_with_the_rectangle_values():
    # a rectangle at 30 degrees: quality 1, cos 60 = 0.5, sin 60 = 0.866, h and w over SCALE_PX, inside the
    # centre third of its opening only; nothing outside it
    m = G.target_maps([[48.0, 40.0, 30.0, 8.0, 36.0]], 96)
    assert m.shape == (5, 96, 96) and m.dtype == np.float32
    assert np.allclose(m[:, 40, 48], [1.0, 0.5, np.sqrt(3) / 2, 36 / G.SCALE_PX, 8 / G.SCALE_PX], atol=1e-6)
    t = np.deg2rad(30.0)
    along = lambda d: (int(round(40 + d * np.sin(t))), int(round(48 + d * np.cos(t))))  # noqa: E731
    assert m[0][along(4)] == 1.0  # within 36 / 6 = 6 px of the centre along the closing axis
    assert m[0][along(10)] == 0.0  # beyond it: the outer thirds stay empty
    ys, xs = np.nonzero(m[0])
    assert abs(len(ys) - 12 * 8) <= 30  # about (36 / 3) x 8 px
    assert (m[1:, m[0] == 0] == 0).all()
    # where two overlap, the later one's values stand
    m2 = G.target_maps([[48.0, 40.0, 30.0, 8.0, 36.0], [48.0, 40.0, -60.0, 8.0, 24.0]], 96)
    assert np.allclose(m2[1:4, 40, 48], [np.cos(np.deg2rad(-120)), np.sin(np.deg2rad(-120)), 0.24], atol=1e-6)
    assert not G.target_maps(np.zeros((0, 5)), 32).any()


@pytest.mark.parametrize("theta", [-90.0, -45.0, 0.0, 20.0, 75.0])
def test_decoding_the_targets_gives_the_rectangles_back(theta):
    rects = np.array([[30.0, 30.0, theta, 10.0, 30.0], [70.0, 64.0, theta / 2, 6.0, 18.0]])
    maps = G.target_maps(rects, 96)
    got, scores, cls = G.decode_maps(maps, 19)
    assert len(got) == 2 and (scores > 0.2).all()
    order = np.argsort(got[:, 0])
    got = got[order]
    assert np.abs(got[:, :2] - rects[:, :2]).max() <= 1.0
    from autograsp.core import rect as R

    assert R.angle_diff(got[:, 2], rects[:, 2]).max() < 1e-3
    assert np.allclose(got[:, 3:], rects[:, 3:], atol=1e-4)
    assert (cls[order] == R.angle_class(rects[:, 2], 19)).all()
    assert len(G.decode_maps(np.zeros((5, 40, 40), np.float32), 19)[0]) == 0


@pytest.mark.parametrize("size", [96, 227])
def test_network_maps_have_the_input_size_and_losses_are_finite(size):
    torch.manual_seed(0)
    net = G.build_grconv(8, 1, *mdet.input_norm("rgd"))
    net.eval()
    with torch.no_grad():
        out = net([torch.rand(3, size, size)])
    assert tuple(out.shape) == (1, 5, size, size)
    assert float(out[:, 0].min()) >= 0.0 and float(out[:, 0].max()) <= 1.0  # quality is a probability
    net.train()
    tg = [{"maps": torch.from_numpy(G.target_maps([[size / 2, size / 2, 0.0, 6.0, 24.0]], size))}]
    losses = net([torch.rand(3, size, size)], tg)
    assert set(losses) == {"loss_quality", "loss_cos2t", "loss_sin2t", "loss_opening", "loss_jaw"}
    assert all(torch.isfinite(v) for v in losses.values())
    with pytest.raises(ValueError, match="targets"):
        net([torch.rand(3, size, size)])


def test_faster_rcnn_checkpoints_keep_their_config_and_grconv_round_trips(tmp_path):
    # the family's keys are not written for a Faster R-CNN: its checkpoints stay byte for byte as before
    assert not set(mdet.GRCONV_KEYS) & set(mdet.DetectorConfig().to_dict())
    cfg = mdet.DetectorConfig(**TINY)
    assert mdet.DetectorConfig.from_dict(cfg.to_dict()) == cfg and cfg.to_dict()["family"] == "grconv"
    with pytest.raises(ValueError, match="family"):
        mdet.build_detector(mdet.DetectorConfig(family="yolo"), pretrained=False, log=lambda *_: None)
    torch.manual_seed(0)
    net = mdet.build_detector(cfg, pretrained=False, log=lambda *_: None)
    mtrain.save_checkpoint(tmp_path / "g.pt", net, None, 0, cfg, {}, [])
    a, b = mpred.Detector(net, cfg), mpred.Detector.load(tmp_path / "g.pt")
    rng = np.random.default_rng(0)
    img = rng.integers(0, 256, (96, 96, 3), dtype=np.uint8)
    dep = (900 + rng.random((96, 96)) * 100).astype(np.uint16)
    ra, sa, ca = a.predict_resized(img, dep)
    rb, sb, cb = b.predict_resized(img, dep)
    assert len(ra) > 0 and np.array_equal(ra, rb) and np.array_equal(sa, sb) and np.array_equal(ca, cb)


def test_onnx_runtime_gives_the_torch_candidates(tmp_path):
    from autograsp.model.onnx import export_onnx

    torch.manual_seed(1)
    cfg = mdet.DetectorConfig(**TINY)
    net = mdet.build_detector(cfg, pretrained=False, log=lambda *_: None)
    mtrain.save_checkpoint(tmp_path / "g.pt", net, None, 0, cfg, {}, [])
    ref = mpred.Detector.load(tmp_path / "g.pt")
    export_onnx(ref, tmp_path / "g.onnx")
    ort = mpred.Detector.load(tmp_path / "g.onnx")
    assert ort.cfg == ref.cfg
    rng = np.random.default_rng(2)
    for _ in range(3):
        img = rng.integers(0, 256, (96, 96, 3), dtype=np.uint8)
        dep = (900 + rng.random((96, 96)) * 100).astype(np.uint16)
        r1, s1, c1 = ref.predict_resized(img, dep)
        r2, s2, c2 = ort.predict_resized(img, dep)
        assert len(r1) == len(r2) > 0
        assert np.abs(r1[:, :2] - r2[:, :2]).max() <= 1.0 and np.abs(s1 - s2).max() < 1e-3
        assert (c1 == c2).mean() > 0.9  # an angle on a class boundary may fall either side


@pytest.mark.slow  # trains the pixel-wise network for 80 steps (seconds)
def test_a_few_training_steps_find_the_bars(tmp_path):
    from test_model import _tiny_table

    torch.set_num_threads(2)
    cfg = mdet.DetectorConfig(**{**TINY, "grconv_width": 16, "grconv_blocks": 2})
    table = _tiny_table(n=8)
    from autograsp.config import TrainParams

    run = TrainParams(labels="auto", iterations=80, batch_size=4, lr=3e-3, schedule="constant", warmup_steps=0)
    s = mtrain.train(table, cfg, run, 0, out_path=tmp_path / "g.pt", progress=False, log=lambda *_: None)
    ck = torch.load(tmp_path / "g.pt", weights_only=True)
    assert np.mean(ck["losses"][-10:]) < 0.5 * np.mean(ck["losses"][:10]) and s["images"] == 8
    det = mpred.Detector.load(tmp_path / "g.pt")
    import cv2

    from autograsp.io.images import decode_png

    row = table.iloc[0]
    rgb = cv2.cvtColor(decode_png(row["rgb_png"]), cv2.COLOR_BGR2RGB)
    rects, scores, _ = det.predict_resized(rgb, decode_png(row["depth_png"]))
    best = rects[np.argmax(scores)]
    want = np.array(row["auto_rects"][0])
    # the best candidate lies on the bar (16 px tall, x 15..80) and closes across it (theta -90 = 90)
    assert 15 <= best[0] <= 80 and abs(best[1] - want[1]) <= 8
    from autograsp.core import rect as R

    assert float(R.angle_diff(best[2], want[2])) < 20
