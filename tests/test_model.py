import shutil

import numpy as np
import pandas as pd
import pytest

from autograsp.config import TrainParams
from autograsp.io.camera import Camera
from autograsp.io.images import encode_png
from autograsp.scene.grasp3d import grasp_3d

from lazy import lazy

torch = lazy("torch")
pytestmark = pytest.mark.torch  # its tests share the one xdist worker that imports torch (conftest.py)
mdet = lazy("autograsp.model.detector")
mpred = lazy("autograsp.model.predict")
mtrain = lazy("autograsp.model.train")

SMALL = dict(
    size=96,
    crop_px=96,
    head_width=64,
    roi_batch=32,
    rpn_pre_nms_train=100,
    rpn_post_nms_train=50,
    rpn_pre_nms_test=100,
    rpn_post_nms_test=50,
)


def _tiny_table(n=6, size=96, seed=0):
    """Bright horizontal bars on a dark ground (and nearer in depth); one grasp across each bar's middle."""
    import cv2

    rng = np.random.default_rng(seed)
    rows = []
    for i in range(n):
        img = np.full((size, size, 3), 30, np.uint8)
        y = int(rng.integers(25, 70))
        img[y - 8 : y + 8, 15:80] = (200, 150, 90)
        depth = np.full((size, size), 1000, np.uint16)  # mm: the ground at 1 m, the bar 4 cm nearer
        depth[y - 8 : y + 8, 15:80] = 960
        rect = [[47.5, y - 0.5, -90.0, 8.0, 20.0]]
        rows.append(
            dict(
                rgb_png=encode_png(cv2.cvtColor(img, cv2.COLOR_RGB2BGR)),
                depth_png=encode_png(depth),
                auto_rects=rect,
                manual_rects=[],
            )
        )
    return pd.DataFrame(rows)


@pytest.mark.slow
def test_a_few_training_steps_lower_the_loss(tmp_path):
    torch.set_num_threads(2)
    cfg = mdet.DetectorConfig(**SMALL)
    run = TrainParams(labels="auto", iterations=30, batch_size=2, lr=1e-4, schedule="constant", warmup_steps=0)
    s = mtrain.train(_tiny_table(), cfg, run, 0, out_path=tmp_path / "d.pt", progress=False, log=lambda *_: None)
    ck = torch.load(tmp_path / "d.pt", weights_only=True)
    losses = ck["losses"]
    assert len(losses) == 30
    assert np.mean(losses[-5:]) < 0.6 * np.mean(losses[:5])
    assert s["images"] == 6 and ck["config"] == cfg.to_dict() and "state_dict" in ck
    # images without rectangles of the chosen set are left out: none has manual rectangles
    with pytest.raises(ValueError, match="manual"):
        mtrain.train(
            _tiny_table(),
            cfg,
            run.replace(labels="manual", iterations=1, batch_size=1),
            0,
            out_path=tmp_path / "m.pt",
            progress=False,
            log=lambda *_: None,
        )


def test_checkpoint_reloads_and_predicts_the_same_boxes(tmp_path):
    torch.manual_seed(0)
    cfg = mdet.DetectorConfig(**SMALL)
    model = mdet.build_detector(cfg, pretrained=False)
    mtrain.save_checkpoint(tmp_path / "d.pt", model, None, 0, cfg, {}, [])
    a = mpred.Detector(model, cfg)
    b = mpred.Detector.load(tmp_path / "d.pt")
    for d in (a, b):
        d.model.roi_heads.score_thresh = 0.0
    img = (np.random.default_rng(1).random((96, 96, 3)) * 255).astype(np.uint8)
    dep = (900 + np.random.default_rng(2).random((96, 96)) * 100).astype(np.uint16)  # rgd: depth in mm
    ra, sa, ca = a.predict_resized(img, dep)
    rb, sb, cb = b.predict_resized(img, dep)
    assert len(ra) > 0
    assert np.array_equal(ra, rb) and np.array_equal(sa, sb) and np.array_equal(ca, cb)


@pytest.mark.slow
def test_resume_after_an_interrupt_equals_an_uninterrupted_run(tmp_path, monkeypatch):
    """Stopped right after its step-3 working checkpoint, then run again, training ends where an uninterrupted
    run of the same 6 steps ends: the same losses and the same weights, exactly (CPU, same threads)."""
    import autograsp.model.train as T

    torch.set_num_threads(2)
    cfg = mdet.DetectorConfig(**SMALL)
    run = TrainParams(
        labels="auto", iterations=6, batch_size=2, lr=3e-4, schedule="cosine", warmup_steps=2, checkpoint_every=3
    )
    kw = dict(progress=False, log=lambda *_: None)
    full = mtrain.train(
        _tiny_table(),
        cfg,
        run,
        0,
        out_path=tmp_path / "full.pt",
        resume_path=tmp_path / "full_last.pt",
        live_dir=tmp_path / "live_full",
        **kw,
    )
    real_save = T.save_checkpoint

    def save_then_stop(path, model, optimizer, step, *a):
        real_save(path, model, optimizer, step, *a)
        if step == 3:
            raise KeyboardInterrupt

    monkeypatch.setattr(T, "save_checkpoint", save_then_stop)
    with pytest.raises(KeyboardInterrupt):
        mtrain.train(
            _tiny_table(),
            cfg,
            run,
            0,
            out_path=tmp_path / "d.pt",
            resume_path=tmp_path / "last.pt",
            live_dir=tmp_path / "live",
            **kw,
        )
    monkeypatch.setattr(T, "save_checkpoint", real_save)
    assert not (tmp_path / "d.pt").exists() and torch.load(tmp_path / "last.pt", weights_only=True)["step"] == 3
    shutil.rmtree(tmp_path / "live")  # as DVC deletes a stage's outputs before it runs the stage again
    s = mtrain.train(
        _tiny_table(),
        cfg,
        run,
        0,
        out_path=tmp_path / "d.pt",
        resume_path=tmp_path / "last.pt",
        live_dir=tmp_path / "live",
        **kw,
    )
    assert (full["steps"], s["steps"], s["timing"]["steps_run"]) == (6, 6, 3)
    # the dvclive logs (per-step loss terms, the last step's metrics) are an uninterrupted run's, byte for byte
    files = sorted(p.relative_to(tmp_path / "live_full") for p in (tmp_path / "live_full").rglob("*") if p.is_file())
    assert any(f.suffix == ".tsv" for f in files)
    assert files == sorted(p.relative_to(tmp_path / "live") for p in (tmp_path / "live").rglob("*") if p.is_file())
    for f in files:
        assert (tmp_path / "live" / f).read_bytes() == (tmp_path / "live_full" / f).read_bytes(), f
    a, b = (torch.load(tmp_path / n, weights_only=True) for n in ("full.pt", "d.pt"))
    assert len(b["losses"]) == 6 and b["losses"] == a["losses"]
    diff = {k: float((a["state_dict"][k].float() - v.float()).abs().max()) for k, v in b["state_dict"].items()}
    assert max(diff.values()) == 0.0, sorted(diff.items(), key=lambda kv: -kv[1])[:3]


def test_grasp_3d_on_a_plane_with_known_intrinsics():
    cam = Camera(640, 480, fx=600, fy=600, cx=319.5, cy=239.5, depth_scale_m=0.001)
    depth = np.full((480, 640), 0.8, np.float32)
    g = grasp_3d(np.array([419.5, 239.5, 0.0, 10.0, 60.0]), depth, cam)
    assert np.allclose(g["center_m"], [100 * 0.8 / 600, 0, 0.8])
    assert np.allclose(g["axis"], [1, 0, 0])
    assert g["opening_m"] == pytest.approx(60 * 0.8 / 600)
    g = grasp_3d(np.array([319.5, 239.5, 90.0, 10.0, 30.0]), depth, cam)
    assert np.allclose(np.abs(g["axis"]), [0, 1, 0], atol=1e-9)
    depth[:] = 0
    assert grasp_3d(np.array([319.5, 239.5, 0.0, 10.0, 30.0]), depth, cam) is None
    assert grasp_3d(np.array([419.5, 239.5, 0.0, 10.0, 0.0]), np.full((480, 640), 0.8), cam) is None  # h = 0


def test_no_download_random_init_message():
    msgs = []
    mdet.build_detector(mdet.DetectorConfig(**SMALL, backbone_weights="/nonexistent/weights.pth"), log=msgs.append)
    assert any("random initialisation" in m and "/nonexistent/weights.pth" in m for m in msgs)


@pytest.mark.slow  # about a second (CLI, the whole chain, or many frames): make test runs it, make test-fast does not
def test_local_weights_file_is_loaded(tmp_path):
    import torchvision

    sd = torchvision.models.resnet18(weights=None).state_dict()
    torch.save(sd, tmp_path / "r18.pth")
    msgs = []
    m = mdet.build_detector(mdet.DetectorConfig(**SMALL, backbone_weights=str(tmp_path / "r18.pth")), log=msgs.append)
    assert any("ImageNet weights from" in x for x in msgs)
    assert torch.equal(m.backbone[0].weight, sd["conv1.weight"])


@pytest.mark.slow  # about a second (CLI, the whole chain, or many frames): make test runs it, make test-fast does not
def test_predict_cli_writes_grasps_with_3d(tmp_path):
    import json

    from typer.testing import CliRunner

    from autograsp.cli import app
    from autograsp.io.camera import write_camera
    from autograsp.io.images import write_depth, write_rgb

    torch.manual_seed(0)
    cfg = mdet.DetectorConfig(**{**SMALL, "crop_px": 480})
    model = mdet.build_detector(cfg, pretrained=False)
    model.roi_heads.score_thresh = 0.0
    mtrain.save_checkpoint(tmp_path / "d.pt", model, None, 0, cfg, {}, [])
    rng = np.random.default_rng(0)
    write_rgb(tmp_path / "f.png", (rng.random((480, 640, 3)) * 255).astype(np.uint8))
    write_depth(tmp_path / "d.png", np.full((480, 640), 0.9, np.float32), 0.001)
    write_camera(tmp_path / "camera.json", Camera(640, 480, 600, 600, 319.5, 239.5, 0.001))
    res = CliRunner().invoke(
        app,
        [
            "predict",
            str(tmp_path / "f.png"),
            "--model",
            str(tmp_path / "d.pt"),
            "--depth",
            str(tmp_path / "d.png"),
            "--camera",
            str(tmp_path / "camera.json"),
            "--out",
            str(tmp_path / "g.json"),
            "--overlay",
            str(tmp_path / "o.png"),
            "--score-threshold",
            "0.0",
            "--top-k",
            "5",
        ],
    )
    assert res.exit_code == 0, res.output
    grasps = json.loads((tmp_path / "g.json").read_text())["grasps"]
    assert 0 < len(grasps) <= 5
    g = grasps[0]
    assert set(g) >= {"x", "y", "theta", "w", "h", "score", "center_m", "axis", "opening_m"}
    assert g["center_m"][2] == pytest.approx(0.9)
    assert -90 <= g["theta"] < 90 and (tmp_path / "o.png").is_file()


def test_rgd_training_refuses_shards_without_depth():
    """augment.with_depth: false writes no depth; an rgd detector cannot train on that, and says which param."""
    from autograsp.model.data import ShardDataset

    t = _tiny_table(n=3)
    t.loc[1, "depth_png"] = b""
    with pytest.raises(ValueError, match="augment.with_depth"):
        ShardDataset(t, "auto", 19, mode="rgd")
    assert len(ShardDataset(t, "auto", 19, mode="rgb")) == 3  # colour-only training does not need it


@pytest.mark.slow
def test_background_images_train_with_no_rectangle_and_lower_the_scores_on_bare_ground(tmp_path):
    """The cleared frames' views (``augment.cleared_views``): rows of split ``background`` are trained on with no
    rectangle; a detector that saw bare ground as background scores it lower than one that did not."""
    import cv2

    torch.set_num_threads(2)
    cfg = mdet.DetectorConfig(**SMALL)
    rng = np.random.default_rng(5)
    ground = []
    for _ in range(6):  # the bare ground: dark with bright specks, no bar
        img = np.full((96, 96, 3), 30, np.uint8)
        for y, x in rng.integers(5, 90, (6, 2)):
            img[y - 3 : y + 3, x - 10 : x + 10] = (200, 150, 90)
        ground.append(img)
    bg = pd.DataFrame(
        [
            dict(
                rgb_png=encode_png(cv2.cvtColor(im, cv2.COLOR_RGB2BGR)),
                depth_png=encode_png(np.full((96, 96), 1000, np.uint16)),
                auto_rects=[],
                manual_rects=[],
                split="background",
            )
            for im in ground
        ]
    )
    fg = _tiny_table().assign(split="train")
    run = TrainParams(labels="auto", iterations=40, batch_size=2, lr=1e-4, schedule="constant", warmup_steps=0)
    kw = dict(progress=False, log=lambda *_: None)
    with_bg = mtrain.train(pd.concat([fg, bg], ignore_index=True), cfg, run, 0, out_path=tmp_path / "b.pt", **kw)
    without = mtrain.train(fg, cfg, run, 0, out_path=tmp_path / "a.pt", **kw)
    assert with_bg["images"] == 12 and without["images"] == 6
    ck = torch.load(tmp_path / "b.pt", weights_only=True)
    assert np.isfinite(ck["losses"]).all()

    def best_on_ground(path):
        net = mdet.build_detector(cfg, pretrained=False)
        net.load_state_dict(torch.load(path, weights_only=True)["state_dict"])
        net.eval()
        x = [torch.from_numpy(im).permute(2, 0, 1).float() / 255 for im in ground]
        with torch.no_grad():
            out = net(x)
        return float(np.mean([o["scores"].max().item() if len(o["scores"]) else 0.0 for o in out]))

    b, a = best_on_ground(tmp_path / "b.pt"), best_on_ground(tmp_path / "a.pt")
    assert b < 0.8 * a  # seed 0: 0.070 against 0.116
