"""The workspace (src/autograsp/scene/workspace.py): the support's footprint, and the detector that seeks grasps on it."""

from __future__ import annotations

import numpy as np
import pytest

from autograsp.io.camera import Camera
from autograsp.scene.workspace import inside, support_footprint

F = 300.0


def _bin(noise_m: float = 0.002, seed: int = 0, tilt_deg: float = 25.0):
    """A bin seen by a camera tilted by ``tilt_deg`` about x (120 x 200 px, f 300 px): its floor (rows 20..100,
    x 30..170) 0.8 m away along the optical axis; walls 6 px wide standing 12 cm; around them clutter in blocks
    of 10 px at 0.1-0.4 m beyond the floor (the shelf, other bins: no plane); on the floor an object 4 cm high
    that lies across it from wall to wall (rows 55..62: the floor in two halves) and a box 3 cm high against
    the left wall (rows 30..40, x 30..45). Returns (depth, object mask, wall mask)."""
    H, W = 120, 200
    rng = np.random.default_rng(seed)
    v = np.arange(H, dtype=float)[:, None] + np.zeros((1, W))
    t = np.deg2rad(tilt_deg)
    # the floor: the plane with normal (0, -sin t, -cos t) through (0, 0, 0.8 cos t / cos t), ray (u, v, 1) z
    floor = 0.8 * np.cos(t) / (np.sin(t) * (v - H / 2) / F + np.cos(t))
    up = 1 / np.cos(t)  # metres of depth per metre of height, near the optical axis
    z = floor + np.kron(rng.uniform(0.1, 0.4, (H // 10, W // 10)), np.ones((10, 10))) * up
    walls = np.zeros((H, W), bool)
    walls[14:106, 24:176] = True
    walls[20:100, 30:170] = False
    z[walls] = floor[walls] - 0.12 * up
    z[20:100, 30:170] = floor[20:100, 30:170]
    obj = np.zeros((H, W), bool)
    obj[55:62, 30:170] = True
    z[obj] = floor[obj] - 0.04 * up
    box = np.zeros((H, W), bool)
    box[30:40, 30:45] = True
    z[box] = floor[box] - 0.03 * up
    z = z + rng.normal(0, noise_m, z.shape)
    z[rng.random(z.shape) < 0.05] = 0.0  # readings missing anywhere
    return z.astype(np.float32), obj | box, walls


def test_the_footprint_of_a_bin_holds_its_floor_and_objects_not_its_walls_or_surroundings():
    for seed in range(3):
        z, obj, walls = _bin(seed=seed)
        fp = support_footprint(z, F, F, 100.0, 60.0)
        assert fp[obj].all(), seed  # the object across the floor and the box against its wall
        assert not fp[walls].any(), seed  # every wall pixel is off it
        assert fp[20:100, 30:170].mean() > 0.97  # the floor, but for a line of its border pixels
        assert fp.sum() < 1.02 * 80 * 140  # nothing beyond the floor's outline (the clutter)


def test_a_floor_cut_in_two_keeps_both_halves_and_a_small_patch_of_the_same_plane_does_not_join():
    z, obj, walls = _bin(noise_m=0.0)
    fp = support_footprint(z, F, F, 100.0, 60.0)
    assert fp[22:54, 32:168].all() and fp[63:98, 32:168].all()  # both halves, the object between them
    # a patch of the floor's plane beyond the right wall (a neighbouring bin's floor at the same height): the
    # hull would swallow the right wall if it joined; a fifth of the floor's area, it does not
    t = np.deg2rad(25.0)
    v = np.arange(120, dtype=float)[:, None] + np.zeros((1, 200))
    floor = 0.8 * np.cos(t) / (np.sin(t) * (v - 60) / F + np.cos(t))
    z[40:80, 178:198] = floor[40:80, 178:198]
    fp2 = support_footprint(z, F, F, 100.0, 60.0)
    assert not fp2[walls].any() and not fp2[40:80, 178:198].any()
    # as large as a half of the floor, it joins: then the hull spans the wall between (keep_share's meaning)
    assert support_footprint(z, F, F, 100.0, 60.0, keep_share=0.05)[40:80, 170:176].all()


def test_no_plane_no_footprint_and_points_outside_the_image_are_off_it():
    assert support_footprint(np.zeros((50, 60), np.float32), F, F, 30.0, 25.0) is None
    fp = np.ones((10, 10), bool)
    assert inside(fp, np.array([[-1.0, 5.0], [5.0, 10.0], [9.4, 9.4]])).tolist() == [False, False, True]


# --- the detector on the workspace ---------------------------------------------------------------------------


def _blob_frame():
    """A camera straight above a bin (640 x 480, f 600 px): floor 1.0 m away (rows 100..380, x 120..520), walls
    20 px wide standing 12 cm, clutter outside; a bright object 3 cm high on the floor and a bright label on
    the left wall."""
    rng = np.random.default_rng(1)
    z = np.kron(rng.uniform(1.1, 1.4, (24, 32)), np.ones((20, 20)))
    z[80:400, 100:540] = 0.88
    z[100:380, 120:520] = 1.0
    rgb = np.full((480, 640, 3), 60, np.uint8)
    z[200:230, 200:230] = 0.97
    rgb[200:230, 200:230] = 255  # the object
    rgb[240:260, 102:118] = 255  # the label on the wall
    return rgb, z.astype(np.float32), Camera(640, 480, 600.0, 600.0, 319.5, 239.5, 0.001)


@pytest.mark.torch
def test_the_detector_on_the_support_sees_the_object_not_the_label_on_the_wall():
    from test_predict import BlobStub, SIZE
    from autograsp.model.detector import DetectorConfig
    from autograsp.model.predict import Detector

    rgb, z, cam = _blob_frame()
    det = Detector(BlobStub(), DetectorConfig(size=SIZE, crop_px=100, input="rgb"))
    anywhere = det.predict(rgb, z, cam, score_threshold=0.5, top_k=100, view="frame", covered_rise_m=0)
    tol = 100 / SIZE  # a view pixel, in source px
    assert sorted(g["x"] for g in anywhere) == pytest.approx([109.5, 214.5], abs=tol)  # the label, the object
    net = BlobStub()
    det = Detector(net, DetectorConfig(size=SIZE, crop_px=100, input="rgb"))
    g, info = det.predict_with_info(
        rgb, z, cam, score_threshold=0.5, top_k=100, view="frame", covered_rise_m=0, workspace="support"
    )
    assert len(g) == 1 and (g[0]["x"], g[0]["y"]) == pytest.approx((214.5, 214.5), abs=tol)
    assert info["workspace"] == "support" and info["region"] == (120, 100, 520, 380)
    # tiles over the floor's box only (5 x 4 of 100 px, 25 % overlap)
    from autograsp.model.tiles import tile_centres

    assert info["views"] == len(tile_centres(400, 100.0)) * len(tile_centres(280, 100.0)) == len(net.calls) == 20
    # one view larger than the floor's box (500 px, on its centre) spans the wall: the wall reaches it black
    net = BlobStub()
    det = Detector(net, DetectorConfig(size=SIZE, crop_px=500, input="rgb"))
    g, info = det.predict_with_info(
        rgb, z, cam, score_threshold=0.5, top_k=100, view="frame", covered_rise_m=0, workspace="support"
    )
    assert info["views"] == 1 and len(g) == 1
    assert (g[0]["x"], g[0]["y"], g[0]["w"]) == pytest.approx((214.5, 214.5, 30), abs=2 * 500 / SIZE)
    (tf,) = det.views(640, 480, z, cam, "frame", footprint=support_footprint(z, 600.0, 600.0, 319.5, 239.5))[0]
    q = np.round(tf.M[:, :2] @ np.array([110.0, 250.0]) + tf.M[:, 2]).astype(int)  # the label, in the view
    assert (q >= 0).all() and (q < SIZE).all() and float(net.calls[0][:, q[1], q[0]].max()) == 0.0
    # the whole frame in that one view: the label is seen, and the blob spans it and the object
    det = Detector(BlobStub(), DetectorConfig(size=SIZE, crop_px=500, input="rgb"))
    g = det.predict(rgb, z, cam, score_threshold=0.5, top_k=100, view="frame", covered_rise_m=0)
    assert len(g) == 1 and 150 < g[0]["x"] < 180  # half-way between the label (110) and the object (214.5)


@pytest.mark.torch
def test_a_frame_without_a_support_plane_keeps_the_whole_frame(caplog):
    from test_predict import BlobStub, SIZE
    from autograsp.model.detector import DetectorConfig
    from autograsp.model.predict import Detector

    rgb, z, cam = _blob_frame()
    z[:] = 0.0
    z[:5, :5] = 1.0  # too few readings for a plane
    det = Detector(BlobStub(), DetectorConfig(size=SIZE, crop_px=100, input="rgb"))
    g, info = det.predict_with_info(
        rgb, z, cam, score_threshold=0.5, top_k=100, view="frame", covered_rise_m=0, workspace="support"
    )
    assert info["workspace"] == "frame" and len(g) == 2 and "no support plane" in caplog.text
    with pytest.raises(Exception, match="needs depth"):
        det.predict(rgb, None, None, view="frame", workspace="support")


@pytest.mark.torch
def test_one_plane_fit_per_frame_serves_the_height_channel_the_workspace_and_the_support_end(monkeypatch):
    from test_predict import BlobStub, SIZE
    import autograsp.scene.height as heightmod
    from autograsp.model.detector import DetectorConfig
    from autograsp.model import predict as mpred

    rgb, z, cam = _blob_frame()
    fits = []
    real_fit = heightmod.fit_plane
    monkeypatch.setattr(heightmod, "fit_plane", lambda *a, **k: fits.append(1) or real_fit(*a, **k))
    det = mpred.Detector(BlobStub(), DetectorConfig(size=SIZE, crop_px=100, input="rgh"))
    g = det.predict(
        rgb,
        z,
        cam,
        score_threshold=0.5,
        top_k=100,
        view="frame",
        covered_rise_m=0.015,
        covered_end="support",
        workspace="support",
    )
    assert len(fits) == 1 and len(g) == 1 and g[0]["x"] == pytest.approx(214.5, abs=100 / SIZE)  # the object
    # and the one fit gives what each part's own fit gives: the footprint and the network's height units
    h = heightmod.height_map(z, cam.fx, cam.fy, cam.cx, cam.cy)
    assert mpred.footprint_of_height(h).tolist() == support_footprint(z, cam.fx, cam.fy, cam.cx, cam.cy).tolist()
    assert np.array_equal(mpred.units_of_height(h, z.shape), heightmod.height_units(z, cam.fx, cam.fy, cam.cx, cam.cy))
