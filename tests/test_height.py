"""model.input rgh: height above the support as the third channel, the same for an object wherever the camera
stands (autograsp.scene.height), written by augment and computed by Detector.predict from depth and camera."""

from __future__ import annotations

import numpy as np
import pytest

from autograsp.scene.height import HEIGHT_SCALE_M, NETWORK_FLOOR, height_map, height_units, network_channel
from autograsp.io.camera import Camera
from autograsp.io.images import BadInput

W, H, FX = 320, 240, 300.0


def tilted_scene(eye_height_m: float, tilt_deg: float, box_m: float = 0.04) -> tuple[np.ndarray, np.ndarray]:
    """Depth (m) of a floor seen by a camera ``eye_height_m`` above it, its optical axis ``tilt_deg`` from the
    vertical (about the image x axis), with a box ``box_m`` tall whose top is a square of 8 cm on a side under
    the image centre; and the box's top as a pixel mask. Rays are intersected exactly with the two planes."""
    t = np.radians(tilt_deg)
    v, u = np.mgrid[0:H, 0:W].astype(float)
    ray_c = np.stack([(u - (W - 1) / 2) / FX, (v - (H - 1) / 2) / FX, np.ones_like(u)], -1)
    # camera frame -> world (z up, the camera at height eye_height_m): rotate about x by 180 - tilt
    a = np.pi - t
    Rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    ray_w = ray_c @ Rx.T
    eye = np.array([0.0, 0.0, eye_height_m])
    # where the optical axis meets the floor: the box's centre there
    axis = Rx @ np.array([0.0, 0.0, 1.0])
    centre = eye + axis * (-eye_height_m / axis[2])
    s_floor = -eye_height_m / ray_w[..., 2]
    s_top = (box_m - eye_height_m) / ray_w[..., 2]
    p_top = eye + s_top[..., None] * ray_w
    on_top = (np.abs(p_top[..., 0] - centre[0]) < 0.04) & (np.abs(p_top[..., 1] - centre[1]) < 0.04)
    s = np.where(on_top, s_top, s_floor)
    return (s * ray_c[..., 2]).astype(np.float32), on_top


@pytest.mark.parametrize("eye,tilt", [(0.5, 0.0), (0.9, 0.0), (0.6, 30.0), (0.45, 35.0)])
def test_a_box_reads_its_height_whatever_the_camera_height_and_tilt(eye, tilt):
    z, top = tilted_scene(eye, tilt)
    h = height_map(z, FX, FX, (W - 1) / 2, (H - 1) / 2)
    floor = ~top & (z > 0)
    assert np.abs(np.median(h[top]) - 0.04) < 1e-3
    assert np.abs(np.median(h[floor])) < 1e-3 and np.percentile(np.abs(h[floor]), 99) < 2e-3
    # depth itself does not: the box's top reads a different depth at each camera, and a tilted floor spans more
    # than the box is tall
    if tilt:
        assert np.ptp(z[floor]) > 0.04


def test_no_reading_stays_no_reading_and_the_support_is_not_a_hole():
    z, top = tilted_scene(0.6, 20.0)
    z[:10, :] = 0
    z[50:60, 50:60] = np.nan
    u = height_units(z, FX, FX, (W - 1) / 2, (H - 1) / 2)
    assert (u[:10] == 0).all() and (u[50:60, 50:60] == 0).all()
    c = network_channel(u)
    assert (c[:10] == 0).all()
    floor = ~top & (u > 0)
    assert np.abs(np.median(c[floor]) - NETWORK_FLOOR) < 0.01
    assert np.abs(np.median(c[top]) - (NETWORK_FLOOR + (1 - NETWORK_FLOOR) * 0.04 / HEIGHT_SCALE_M)) < 0.01


def test_a_frame_with_too_few_readings_has_no_plane_and_reads_as_holes():
    z = np.zeros((H, W), np.float32)
    z[0, :50] = 1.0
    assert height_map(z, FX, FX, W / 2, H / 2) is None
    assert not height_units(z, FX, FX, W / 2, H / 2).any()


def test_augment_writes_the_height_channel_for_rgh(tmp_path):
    from autograsp.augment import augment_image
    from autograsp.config import AugmentParams
    from autograsp.io.images import decode_png, write_depth, write_rgb

    z, top = tilted_scene(0.6, 25.0)
    write_rgb(tmp_path / "rgb.png", np.full((H, W, 3), 120, np.uint8))
    write_depth(tmp_path / "d.png", z, 0.0001)
    job = dict(
        split="test",
        frame_key="test/s/0000",
        source_pair="test/s/0000",
        random=False,
        factor=1,
        rgb_path=str(tmp_path / "rgb.png"),
        depth_path=str(tmp_path / "d.png"),
        auto=np.zeros((0, 5)),
        manual=np.zeros((0, 5)),
    )
    cfg = AugmentParams(size=H, crop_px=H, max_shift_px=0, shard_size=5, with_depth=True)
    raw = decode_png(augment_image((job, cfg, 0))[0]["depth_png"])
    hgt = decode_png(
        augment_image(
            ({**job, "channel": "height", "camera": (FX, FX, (W - 1) / 2, (H - 1) / 2, 0.0001, 0.0)}, cfg, 0)
        )[0]["depth_png"]
    )
    # the centre square of the frame: the box's top reads 4 cm (400 units + 1) and the floor 0 (1), not depth
    x0 = (W - H) // 2
    top_c = top[:, x0 : x0 + H]
    assert abs(float(np.median(hgt[top_c])) - 401) <= 10 and abs(float(np.median(hgt[~top_c])) - 1) <= 10
    assert float(np.median(raw[top_c])) > 4000


@pytest.mark.torch
def test_an_rgh_detector_needs_the_camera_and_sees_the_height():
    import torch

    from autograsp.model.detector import DetectorConfig
    from autograsp.model.predict import Detector

    class Recorder:
        def __init__(self):
            self.seen = []

        def eval(self):
            return self

        def __call__(self, images):
            self.seen.append(images[0].clone())
            return [
                {"boxes": torch.zeros((0, 4)), "labels": torch.zeros(0, dtype=torch.int64), "scores": torch.zeros(0)}
            ]

    z, top = tilted_scene(0.6, 25.0)
    rgb = np.full((H, W, 3), 120, np.uint8)
    net = Recorder()
    det = Detector(net, DetectorConfig(size=H, crop_px=H, input="rgh"))
    with pytest.raises(BadInput, match="rgh detector"):
        det.predict(rgb, z)
    det.predict(rgb, z, Camera(W, H, FX, FX, (W - 1) / 2, (H - 1) / 2, 0.0001), covered_rise_m=0)
    third = net.seen[0][2].numpy()
    x0 = (W - H) // 2
    top_c = top[:, x0 : x0 + H]
    expect = NETWORK_FLOOR + (1 - NETWORK_FLOOR) * 0.04 / HEIGHT_SCALE_M
    assert abs(float(np.median(third[top_c])) - expect) < 0.01
    assert abs(float(np.median(third[~top_c])) - NETWORK_FLOOR) < 0.01


def test_the_training_scale_of_height_shards_comes_from_the_source_depth(tmp_path):
    """Height shards hold no depth: the metres per view pixel that predict's whole-frame views are cut at
    must be read from the source frames (warped as the view was), and equal the depth shards' value."""
    import pandas as pd

    from autograsp.augment import write_shards
    from autograsp.config import AugmentParams
    from autograsp.io.images import write_depth, write_rgb
    from autograsp.model.tiles import training_input_m_per_px_of_shards

    z, _ = tilted_scene(0.6, 25.0)
    write_rgb(tmp_path / "rgb.png", np.full((H, W, 3), 120, np.uint8))
    write_depth(tmp_path / "d.png", z, 0.0001)
    frames = pd.DataFrame(
        dict(
            split=["train"],
            sequence=["s"],
            frame=[0],
            fx=[FX],
            depth_scale_m=[0.0001],
            depth_offset_m=[0.0],
            depth_path=["d.png"],
        )
    )
    base = dict(
        split="train",
        frame_key="train/s/0000",
        source_pair="train/s/0000",
        random=True,
        factor=6,
        rgb_path=str(tmp_path / "rgb.png"),
        depth_path=str(tmp_path / "d.png"),
        auto=np.array([[160.0, 120.0, 0.0, 10.0, 30.0]]),
        manual=np.zeros((0, 5)),
    )
    cfg = AugmentParams(size=64, crop_px=200, max_shift_px=20, shard_size=10, with_depth=True)
    write_shards([base], cfg, 0, tmp_path / "depth", workers=1)
    write_shards(
        [{**base, "channel": "height", "camera": (FX, FX, (W - 1) / 2, (H - 1) / 2, 0.0001, 0.0)}],
        cfg,
        0,
        tmp_path / "height",
        workers=1,
    )
    from_depth = training_input_m_per_px_of_shards(tmp_path / "depth" / "train", frames)
    assert from_depth == pytest.approx(float(np.median(z)) / (FX * 64 / 200), rel=0.1)
    got = training_input_m_per_px_of_shards(tmp_path / "height" / "train", frames, root=tmp_path)
    assert got == pytest.approx(from_depth, rel=1e-9)
    # read as depth, the heights would give a scale thousands of times too fine (the bug this guards against)
    assert training_input_m_per_px_of_shards(tmp_path / "height" / "train", frames) < from_depth / 50
