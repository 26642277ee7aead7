"""Detector.predict: whole-frame views at the trained metric scale, and the reason given for no grasp."""

from __future__ import annotations

import json
import logging

import numpy as np
import pandas as pd
import pytest

from autograsp.core import rect as R
from autograsp.core.views import centre_transform, unwarp_rects, warp_image
from autograsp.io.camera import Camera
from autograsp.io.images import BadInput, encode_png
from autograsp.model import tiles as T

from lazy import lazy

torch = lazy("torch")
pytestmark = pytest.mark.torch  # its tests share the one xdist worker that imports torch (conftest.py)
mdet = lazy("autograsp.model.detector")
mpred = lazy("autograsp.model.predict")

SIZE = 64


class Stub:
    """A network that returns, for its k-th call, one box of 10 x 6 px centred at view px (20, 30),
    angle class 3, score 0.9 - 0.05 k (or ``score`` for every call); records the images it was given."""

    def __init__(self, score: float | None = None, n_boxes: int = 1):
        self.calls, self.score, self.n_boxes = [], score, n_boxes

    def eval(self):
        return self

    def __call__(self, images):
        k = len(self.calls)
        self.calls.append(images[0].clone())
        s = self.score if self.score is not None else 0.9 - 0.05 * k
        boxes = torch.tensor([[15.0 + 7 * i, 27.0, 25.0 + 7 * i, 33.0] for i in range(self.n_boxes)])
        scores = torch.tensor([s - 0.01 * i for i in range(self.n_boxes)], dtype=torch.float32)
        return [{"boxes": boxes, "labels": torch.full((self.n_boxes,), 4), "scores": scores}]


def stub_detector(score=None, n_boxes=1, **cfg) -> tuple[mpred.Detector, Stub]:
    net = Stub(score, n_boxes)
    c = mdet.DetectorConfig(**{"size": SIZE, "crop_px": 100, "input": "rgb", **cfg})
    return mpred.Detector(net, c), net


def camera(w, h, fx) -> Camera:
    return Camera(w, h, fx, fx, (w - 1) / 2, (h - 1) / 2, 0.001)


def test_tiles_cover_every_pixel_of_the_frame():
    for w, h, side in ((640, 480, 480.0), (640, 480, 300.0), (1280, 720, 271.3), (320, 240, 500.0), (640, 480, 640.0)):
        views = T.frame_views(w, h, SIZE, side)
        covered = np.zeros((h, w), bool)  # every pixel of the frame, [y, x]
        for tf in views:
            assert tf.scale == pytest.approx(SIZE / side) and tf.angle_deg == 0
            # no rotation: M = [[s, 0, tx], [0, s, ty]], so a pixel's view x depends on its x alone (and y on
            # y): the pixels a view holds are the rows it holds x the columns it holds
            assert tf.M[0, 1] == 0 and tf.M[1, 0] == 0
            qx = np.arange(w) * tf.M[0, 0] + tf.M[0, 2]
            qy = np.arange(h) * tf.M[1, 1] + tf.M[1, 2]
            covered |= np.outer((qy >= -0.5) & (qy <= SIZE - 0.5), (qx >= -0.5) & (qx <= SIZE - 0.5))
        assert covered.all(), (w, h, side, (~covered).sum())
        n_x, n_y = len(T.tile_centres(w, side)), len(T.tile_centres(h, side))
        assert len(views) == n_x * n_y
        # no more tiles than needed: one fewer per axis would leave a gap at 25 % overlap
        assert n_x == 1 or (n_x - 1) * side * 0.75 < w - side + side * 0.75


def test_a_detection_in_each_tile_maps_back_to_its_full_frame_place():
    # 640x480, a metric side of exactly 300 px: x centres 149.5, 319.5, 489.5; y centres 149.5, 329.5
    mpp = 300 / (SIZE * 600 / 1.0)  # side = SIZE * mpp * fx / z
    det, net = stub_detector(input_m_per_px=mpp)
    rgb = np.zeros((480, 640, 3), np.uint8)
    depth = np.full((480, 640), 1.0)
    grasps, info = det.predict_with_info(
        rgb, depth, camera(640, 480, 600.0), score_threshold=0.0, top_k=100, view="frame"
    )
    assert info["scale_from"] == "metric" and info["side_px"] == pytest.approx(300.0)
    centres = [(cx, cy) for cy in (149.5, 329.5) for cx in (149.5, 319.5, 489.5)]
    assert len(net.calls) == 6 and len(grasps) == 6
    s = 300 / SIZE  # source px per view px
    for k, ((cx, cy), g) in enumerate(zip(centres, grasps)):  # best score first = call order
        assert g["score"] == pytest.approx(0.9 - 0.05 * k)
        assert g["x"] == pytest.approx(cx + (20 - (SIZE - 1) / 2) * s, abs=1e-9)
        assert g["y"] == pytest.approx(cy + (30 - (SIZE - 1) / 2) * s, abs=1e-9)
        assert (g["w"], g["h"]) == pytest.approx((6 * s, 10 * s))
        assert g["theta"] == pytest.approx(R.class_angle(np.array([3]), det.cfg.angle_bins)[0])


class BlobStub(Stub):
    """A network that finds the bright blob of its view: the bounding box of the pixels whose red channel is
    above 0.5, score 0.8, angle class 0; nothing where there is none."""

    def __call__(self, images):
        self.calls.append(images[0].clone())
        ys, xs = np.nonzero(images[0][0].numpy() > 0.5)
        if len(xs) == 0:
            return [
                {"boxes": torch.zeros((0, 4)), "labels": torch.zeros(0, dtype=torch.int64), "scores": torch.zeros(0)}
            ]
        box = torch.tensor([[xs.min() - 0.5, ys.min() - 0.5, xs.max() + 0.5, ys.max() + 0.5]], dtype=torch.float32)
        return [{"boxes": box, "labels": torch.ones(1, dtype=torch.int64), "scores": torch.tensor([0.8])}]


@pytest.mark.parametrize(
    "x0,y0", [(0, 220), (610, 220), (300, 0), (300, 450), (0, 0), (610, 450), (140, 220), (160, 220)]
)
def test_a_blob_at_any_border_or_between_tiles_is_found_once_where_it_is(x0, y0):
    # crop_px 100 (no camera: the pixel scale) -> 9 x 7 tiles of a 640x480 frame; a 30 x 30 blob at each
    # border and corner, and across the overlap of two tiles (x centres 117 and 184.5 overlap on 134.5..167:
    # blobs at x 140..170 and 160..190 are cut by the first tile's edge and whole in the second)
    det = mpred.Detector(BlobStub(), mdet.DetectorConfig(size=SIZE, crop_px=100, input="rgb"))
    rgb = np.zeros((480, 640, 3), np.uint8)
    rgb[y0 : y0 + 30, x0 : x0 + 30] = 255
    g = det.predict(rgb, score_threshold=0.5, top_k=100, view="frame")
    assert len(g) == 1, g
    # the blob's centre within a view pixel (100 / 64 source px) of the truth; its size likewise
    assert (g[0]["x"], g[0]["y"]) == pytest.approx((x0 + 14.5, y0 + 14.5), abs=100 / SIZE)
    assert (g[0]["w"], g[0]["h"]) == pytest.approx((30, 30), abs=2 * 100 / SIZE)


def test_the_centre_view_misses_a_blob_at_the_border_that_the_frame_view_finds():
    det = mpred.Detector(BlobStub(), mdet.DetectorConfig(size=SIZE, crop_px=480, input="rgb"))
    rgb = np.zeros((480, 640, 3), np.uint8)
    rgb[220:250, 0:30] = 255  # x < 80: outside the centre 480 px square
    assert det.predict(rgb, score_threshold=0.5) == []
    g = det.predict(rgb, score_threshold=0.5, view="frame")
    assert len(g) == 1 and g[0]["x"] == pytest.approx(14.5, abs=480 / SIZE)


@pytest.mark.parametrize("w,h,fx", [(640, 480, 600.0), (1280, 720, 915.0)])
@pytest.mark.parametrize("z", [0.6, 1.0])
def test_views_have_the_trained_metres_per_pixel_at_any_resolution_and_distance(w, h, fx, z):
    mpp = 0.0021  # 2.1 mm per network pixel in training
    det, _ = stub_detector(input_m_per_px=mpp)
    depth = np.full((h, w), z)
    depth[::7, ::5] = 0  # holes do not move the scene depth
    tfs, info = det.views(w, h, depth, camera(w, h, fx), "frame")
    assert info["scale_from"] == "metric" and info["scene_depth_m"] == pytest.approx(z)
    for tf in tfs:
        assert T.input_m_per_px(tf, z, fx) == pytest.approx(mpp, rel=1e-12)
    assert info["frame_m_per_px"] == pytest.approx(mpp, rel=1e-12)
    # the views' side in metres is the training's, whatever the camera
    assert info["side_px"] * z / fx == pytest.approx(SIZE * mpp, rel=1e-12)


class ScaleBlobStub(BlobStub):
    """BlobStub that, like a trained network, knows one object size: it answers only for a blob whose box is
    ``width_px`` +- 10 % wide in its view, and scores it by its pixels (0.5 + n / 4000), so where tiles
    overlap the tile that holds the blob whole outranks one that cuts it."""

    def __init__(self, width_px: float):
        super().__init__()
        self.width_px = width_px

    def __call__(self, images):
        out = super().__call__(images)
        b = out[0]["boxes"]
        ok = (
            torch.ones(len(b), dtype=torch.bool)
            if len(b) == 0
            else (torch.abs((b[:, 2] - b[:, 0]) - self.width_px) <= 0.1 * self.width_px)
        )
        n = int((images[0][0].numpy() > 0.5).sum())
        return [
            {
                "boxes": b[ok],
                "labels": out[0]["labels"][ok],
                "scores": torch.full((int(ok.sum()),), 0.5 + min(n, 1500) / 4000.0),
            }
        ]


def test_the_same_scene_at_two_resolutions_and_two_distances_gives_the_same_3d_grasp():
    """Issue 20's scale test: a disc 3 cm across, 4 cm right of the optical axis, on a plane 0.6 m or 1.0 m
    away, seen at 640x480 (fx 600) and 1280x720 (fx 915). The frame views have the trained metres per pixel,
    so the network (a stub that boxes the bright blob of its view) sees the disc at one size in every case,
    and the grasp back in metres (``grasp_3d``) is the same in all four: centres within 3 mm of each other and
    of the truth, openings within 2.1 mm (a view pixel) of each other and 4.2 mm of the disc's 3 cm (the box
    holds the view pixels above half brightness, whole pixels). The disc is less than the tiles' overlap (a
    quarter of the 13.4 cm a view covers here), so one tile holds it whole. The stub answers only at the
    trained size (``ScaleBlobStub``): views at the pixel scale instead find it in none of the four."""
    from autograsp.scene.grasp3d import grasp_3d

    mpp = 0.0021
    got = []
    for w, h, fx in ((640, 480, 600.0), (1280, 720, 915.0)):
        for z in (0.6, 1.0):
            cam = camera(w, h, fx)
            vv, uu = np.mgrid[0:h, 0:w]
            X, Y = (uu - cam.cx) / fx * z, (vv - cam.cy) / fx * z
            disc = (X - 0.04) ** 2 + Y**2 <= 0.015**2
            rgb = np.zeros((h, w, 3), np.uint8)
            rgb[disc] = 255
            stub = ScaleBlobStub(0.03 / mpp)
            det = mpred.Detector(stub, mdet.DetectorConfig(size=SIZE, crop_px=100, input="rgb", input_m_per_px=mpp))
            depth = np.full((h, w), z)
            g = det.predict(rgb, depth, cam, score_threshold=0.5, top_k=100, view="frame")
            assert len(g) == 1, (w, z, g)
            # without the camera the views are crop_px (100 px) wide: the disc is 0.03 fx / z source px,
            # 64 / 100 of that in the view (11.5, 19.2, 17.6 and 29.3 px here, not 14.3 +- 10 %): not found
            assert det.predict(rgb, score_threshold=0.5, top_k=100, view="frame") == [], (w, z)
            r = np.array([g[0]["x"], g[0]["y"], g[0]["theta"], g[0]["w"], g[0]["h"]])
            g3 = grasp_3d(r, depth.astype(np.float32), cam)
            got.append((np.array(g3["center_m"]), g3["opening_m"]))
    for c, o in got:
        assert np.allclose(c[:2], [0.04, 0.0], atol=0.003), c
        assert o == pytest.approx(0.03, abs=2 * mpp), o
    assert max(np.linalg.norm(a[0][:2] - b[0][:2]) for a in got for b in got) < 0.003
    assert max(o for _, o in got) - min(o for _, o in got) <= mpp + 1e-9, [o for _, o in got]


def test_a_finer_view_scale_finds_an_object_smaller_than_the_trained_size_and_each_object_once():
    """``view_scales``: a network that knows one size (``ScaleBlobStub``: 3 cm at the trained 2.1 mm per view
    pixel) and two discs on a plane 0.8 m away, 3 cm and 1.8 cm across. At the trained scale only the 3 cm one
    is found; with (1.0, 0.6) the 1.8 cm disc too (at 0.6 x the trained metres per pixel it spans the trained
    size's pixels: 1.8 / 0.6 = 3), each disc once and where it is, and the views of both scales are counted."""
    mpp, z, fx, w, h = 0.0021, 0.8, 600.0, 640, 480
    cam = camera(w, h, fx)
    vv, uu = np.mgrid[0:h, 0:w]
    X, Y = (uu - cam.cx) / fx * z, (vv - cam.cy) / fx * z
    rgb = np.zeros((h, w, 3), np.uint8)
    rgb[(X + 0.06) ** 2 + Y**2 <= 0.015**2] = 255  # 3 cm, 6 cm left of the axis
    rgb[(X - 0.06) ** 2 + Y**2 <= 0.009**2] = 255  # 1.8 cm, 6 cm right of it
    depth = np.full((h, w), z)
    det = mpred.Detector(
        ScaleBlobStub(0.03 / mpp), mdet.DetectorConfig(size=SIZE, crop_px=100, input="rgb", input_m_per_px=mpp)
    )
    one, info1 = det.predict_with_info(rgb, depth, cam, score_threshold=0.5, top_k=100, view="frame")
    assert len(one) == 1 and one[0]["x"] == pytest.approx(cam.cx - 0.06 * fx / z, abs=2), one
    both, info = det.predict_with_info(
        rgb, depth, cam, score_threshold=0.5, top_k=100, view="frame", view_scales=(1.0, 0.6)
    )
    xs = sorted(g["x"] for g in both)
    assert len(both) == 2, both
    assert xs == pytest.approx([cam.cx - 0.06 * fx / z, cam.cx + 0.06 * fx / z], abs=2)
    fine, _ = det.views(w, h, depth, cam, "frame", scale=0.6)
    assert info["views"] == info1["views"] + len(fine) and info["view_scales"] == [1.0, 0.6]
    assert info["side_px"] == info1["side_px"]  # the info's scale is the first one's
    # the default is the trained scale alone: the same grasps as naming it
    same, _ = det.predict_with_info(rgb, depth, cam, score_threshold=0.5, top_k=100, view="frame", view_scales=[1.0])
    assert same == one
    with pytest.raises(ValueError, match="view_scales"):
        det.predict_with_info(rgb, depth, cam, view="frame", view_scales=(1.0, 0.0))


def test_without_a_recorded_training_scale_or_a_camera_the_side_is_crop_px():
    det, _ = stub_detector()  # input_m_per_px None: an older checkpoint
    _, info = det.views(640, 480, np.full((480, 640), 1.0), camera(640, 480, 600.0), "frame")
    assert info["scale_from"] == "pixels" and info["side_px"] == 100.0 and info["trained_m_per_px"] is None
    det, _ = stub_detector(input_m_per_px=0.002)
    tfs, info = det.views(640, 480, None, None, "frame")
    assert info["scale_from"] == "pixels" and info["side_px"] == 100.0 and info["frame_m_per_px"] is None
    assert len(tfs) == len(T.tile_centres(640, 100)) * len(T.tile_centres(480, 100))
    with pytest.raises(ValueError, match="centre or frame"):
        det.views(640, 480, view="tiles")


def test_the_default_view_is_the_centre_crop_as_before():
    det, net = stub_detector(n_boxes=3, input_m_per_px=0.002)
    rng = np.random.default_rng(0)
    rgb = (rng.random((480, 640, 3)) * 255).astype(np.uint8)
    got = det.predict(rgb, np.full((480, 640), 1.0), camera(640, 480, 600.0), score_threshold=0.0)
    # the earlier predict(): one centre crop_px view, selection in view px, then back to the frame
    tf = centre_transform(640, 480, SIZE, 100)
    assert len(net.calls) == 1
    assert torch.equal(net.calls[0], torch.from_numpy(warp_image(rgb, tf, SIZE).transpose(2, 0, 1) / np.float32(255)))
    rects, scores, _ = mpred.Detector(Stub(n_boxes=3), det.cfg).predict_resized(warp_image(rgb, tf, SIZE))
    keep = R.select_candidates(rects, scores, 0.0, 0.3, 10)
    want = unwarp_rects(rects[keep], tf)
    assert np.array_equal(np.array([[g["x"], g["y"], g["theta"], g["w"], g["h"]] for g in got]), want)


def test_no_grasp_says_why_best_score_and_scale(caplog):
    det, _ = stub_detector(score=0.12, input_m_per_px=0.002)
    rgb = np.zeros((480, 640, 3), np.uint8)
    with caplog.at_level(logging.WARNING, logger="autograsp.predict"):
        g, info = det.predict_with_info(rgb, np.full((480, 640), 0.6), camera(640, 480, 600.0))
    assert g == [] and info["best_score"] == pytest.approx(0.12) and info["candidates"] == 1
    # centre view: 100 px of 1 mm at 0.6 m / 600 px -> 64 px: 1.5625 mm per network pixel, trained 2 mm
    assert info["frame_m_per_px"] == pytest.approx(0.6 / 600 * 100 / SIZE)
    assert "best score 0.120 < threshold 0.300 (1 candidates)" in info["why"]
    assert "frame scale 1.56 mm/px vs trained 2.00 mm/px (x0.78" in info["why"]
    assert info["why"] in caplog.text
    det, _ = stub_detector(score=0.5)
    assert det.predict(rgb) != []  # a found grasp has no why
    _, info = det.predict_with_info(rgb)
    assert "why" not in info and info["frame_m_per_px"] is None


@pytest.mark.slow  # about a second (CLI, the whole chain, or many frames): make test runs it, make test-fast does not
def test_predict_cli_prints_why_and_writes_info(tmp_path):
    from typer.testing import CliRunner

    from autograsp.cli import app
    from autograsp.io.camera import write_camera
    from autograsp.io.images import write_depth, write_rgb
    from autograsp.model.detector import build_detector

    torch.manual_seed(0)
    cfg = mdet.DetectorConfig(
        size=96,
        crop_px=480,
        head_width=64,
        roi_batch=32,
        rpn_pre_nms_test=100,
        rpn_post_nms_test=50,
        input_m_per_px=0.008,
    )  # 512 px views at 0.9 m: 2 tiles
    m = build_detector(cfg, pretrained=False, log=lambda *_: None)
    with torch.no_grad():
        m.roi_heads.box_predictor.cls_score.bias[0] = 30.0  # every RoI background: no candidate
    torch.save({"config": cfg.to_dict(), "state_dict": m.state_dict()}, tmp_path / "d.pt")
    write_rgb(tmp_path / "f.png", np.zeros((480, 640, 3), np.uint8))
    write_depth(tmp_path / "d.png", np.full((480, 640), 0.9, np.float32), 0.001)
    write_camera(tmp_path / "camera.json", camera(640, 480, 600.0))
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
            "--view",
            "frame",
        ],
    )
    assert res.exit_code == 0, res.output
    out = json.loads((tmp_path / "g.json").read_text())
    assert out["grasps"] == [] and out["info"]["view"] == "frame" and out["info"]["scale_from"] == "metric"
    assert out["info"]["views"] == 2 and out["info"]["side_px"] == pytest.approx(512.0)
    assert "the network returned no candidate at all" in res.output and "vs trained 8.00 mm/px" in res.output
    bad = CliRunner().invoke(
        app,
        [
            "predict",
            str(tmp_path / "f.png"),
            "--model",
            str(tmp_path / "d.pt"),
            "--view",
            "tiles",
            "--out",
            str(tmp_path / "g2.json"),
        ],
    )
    assert bad.exit_code == 2 and "--view: 'tiles' is not one of 'frame', 'centre'" in bad.output
    args = [
        "predict",
        str(tmp_path / "f.png"),
        "--model",
        str(tmp_path / "d.pt"),
        "--depth",
        str(tmp_path / "d.png"),
        "--camera",
        str(tmp_path / "camera.json"),
        "--view",
        "frame",
    ]
    two = CliRunner().invoke(app, args + ["--view-scales", "1,0.5", "--out", str(tmp_path / "g3.json")])
    assert two.exit_code == 0, two.output
    info = json.loads((tmp_path / "g3.json").read_text())["info"]
    assert info["view_scales"] == [1.0, 0.5] and info["views"] > 2  # the 256 px views of the second scale too
    for v in ("0,1", "x"):
        bad = CliRunner().invoke(app, args + ["--view-scales", v, "--out", str(tmp_path / "g4.json")])
        assert bad.exit_code == 2 and f"--view-scales {v}: expected positive numbers" in bad.output
    assert not (tmp_path / "g4.json").exists()


def test_training_scale_from_the_shards(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    rows = [
        dict(depth_png=encode_png(np.full((SIZE, SIZE), 1000, np.uint16)), scale=SIZE / 480, frame_key="train/s0/0000"),
        dict(depth_png=b"", scale=SIZE / 480, frame_key="train/s0/0000"),
        dict(depth_png=encode_png(np.full((SIZE, SIZE), 20, np.uint16)), scale=SIZE / 480, frame_key="train/s1/0003"),
    ]
    frames = pd.DataFrame(
        dict(
            split=["train", "train"],
            sequence=["s0", "s1"],
            frame=[0, 3],
            fx=[600.0, 360.0],
            depth_scale_m=[0.001, 0.005],
            depth_offset_m=[0.0, 0.5],
        )
    )
    pq.write_table(pa.Table.from_pandas(pd.DataFrame(rows)), tmp_path / "shard-00000.parquet")
    got = T.training_input_m_per_px_of_shards(tmp_path, frames)
    # 1 m / 600 px and (0.5 + 20 x 5 mm) = 0.6 m / 360 px: both 1/600 m per source px
    assert got == pytest.approx(1.0 / (600 * SIZE / 480))
    frames2 = frames.assign(fx=[600.0, 180.0])  # the second view now 2/600: the median of 1/600 and 2/600
    assert T.training_input_m_per_px_of_shards(tmp_path, frames2) == pytest.approx(1.5 / (600 * SIZE / 480))
    assert T.training_input_m_per_px(pd.DataFrame(rows[1:2]), None) is None  # RGB-only shards
    assert T.training_input_m_per_px_of_shards(tmp_path / "none", frames) is None


def test_a_checkpoint_with_a_bad_training_scale_is_refused(tmp_path):
    cfg = mdet.DetectorConfig(size=SIZE, crop_px=100, input="rgb").to_dict()
    torch.save({"config": {**cfg, "input_m_per_px": -1.0}, "state_dict": {}}, tmp_path / "d.pt")
    with pytest.raises(BadInput, match=r"d\.pt: config input_m_per_px must be a positive number"):
        mpred.Detector.load(tmp_path / "d.pt")
