"""Domain randomisation (``sim.domain``, sim/domain.py): what a randomised pile is recorded with."""

import colorsys
import dataclasses
import json

import numpy as np
import pytest

from autograsp.config import DomainParams, ParamsError, load_params
from autograsp.io.images import read_depth, read_depth_raw, read_rgb
from autograsp.core.seeding import rng_for
from autograsp.sim.camera import SimCamera
from autograsp.sim.domain import draw_look
from autograsp.sim.record import pile_look, simulate_sequence

from conftest import REPO, small_config


def _recorded_camera(out):
    """A simulated sequence's camera.json, and the SimCamera it records (intrinsics and pose)."""
    from autograsp.io.camera import Camera

    cam = json.loads((out / "camera.json").read_text())
    return cam, SimCamera(
        Camera(cam["width"], cam["height"], cam["fx"], cam["fy"], cam["cx"], cam["cy"], 0.001),
        np.array(cam["T_world_camera"]),
    )


def test_only_the_train_split_draws_a_look_and_the_draws_are_the_seeds():
    off = small_config()
    assert pile_look(off, "train", "pile00") is None  # the default: the fixed look
    on = small_config(domain=DomainParams(randomise=True))
    assert pile_look(on, "test", "pile00") is None  # the test split keeps the fixed look
    a, b = pile_look(on, "train", "pile00"), pile_look(on, "train", "pile01")
    assert a == pile_look(on, "train", "pile00") and a != b


def test_every_draw_is_within_its_range():
    d = DomainParams(randomise=True, sensors=("d435", "tof"))
    looks = [draw_look(d, 0.11, rng_for(3, "train", f"pile{i:02d}", "domain")) for i in range(200)]
    for lk in looks:
        eye, target = np.array(lk.eye), np.array(lk.target)
        assert d.height_m[0] <= eye[2] <= d.height_m[1]
        tilt = np.degrees(np.arctan2(np.hypot(*(eye - target)[:2]), eye[2]))
        assert d.tilt_deg[0] - 1e-9 <= tilt <= d.tilt_deg[1] + 1e-9
        assert np.all(np.abs(target[:2]) <= d.target_jitter_m) and target[2] == 0
        assert d.fx_scale[0] <= lk.fx_scale <= d.fx_scale[1]
        assert lk.tray is None or (lk.tray[0] >= 0.11 + d.tray_margin_m[0] and d.tray_height_m[0] <= lk.tray[2])
    # the shares come out near what they say (200 piles: within about 4 standard errors)
    for share, got in (
        (d.plain_ground_share, np.mean([lk.ground_rgb is not None for lk in looks])),
        (d.tray_share, np.mean([lk.tray is not None for lk in looks])),
        (0.5, np.mean([lk.sensor == "tof" for lk in looks])),
    ):
        assert abs(got - share) < 0.14, (share, got)


def test_a_bad_range_or_profile_is_refused_by_name(tmp_path):
    with pytest.raises(ParamsError, match="sim.domain.sensors"):
        load_params(REPO / "params.yaml", ["sim.domain.sensors=[d435,kinect9]"])
    with pytest.raises(ParamsError, match="sim.domain.height_m"):
        load_params(REPO / "params.yaml", ["sim.domain.height_m=[0.9,0.5]"])


@pytest.mark.slow
def test_a_randomised_pile_is_seen_by_its_drawn_camera_in_its_tray_on_its_ground(tmp_path):
    """Every part of the look reaches the recording: camera.json holds the drawn camera, the tray's walls
    stand still and are background, the support has the drawn hue, and truth/look.json says what was drawn."""
    d = DomainParams(
        randomise=True,
        plain_ground_share=1.0,
        tray_share=1.0,
        height_m=(0.9, 1.0),
        tilt_deg=(0.0, 10.0),
        ground_saturation=(0.7, 0.8),
        ground_value=(0.6, 0.7),
        sensors=("tof",),
        tray_margin_m=(0.12, 0.13),
    )
    cfg = small_config(domain=d, sensor="ideal")
    out = tmp_path / "s"
    simulate_sequence(out, cfg, "train", "pile00", faults=False)
    look = pile_look(cfg, "train", "pile00")
    cam = json.loads((out / "camera.json").read_text())
    assert cam["fx"] == pytest.approx(307.5 * look.fx_scale)
    T = np.array(cam["T_world_camera"])
    assert np.allclose(T[:3, 3], look.eye, atol=1e-6)
    saved = json.loads((out / "truth/look.json").read_text())
    assert saved["sensor"] == "tof" and saved["eye"] == pytest.approx(list(look.eye))
    # the walls' tops, projected with the recorded camera: background (id 0), nearer than the ground behind
    from autograsp.io.camera import Camera

    sc = SimCamera(Camera(cam["width"], cam["height"], cam["fx"], cam["fy"], cam["cx"], cam["cy"], 0.001), T)
    hx, hy, h = look.tray
    tops = np.array([[hx + 0.005, 0, h], [-hx - 0.005, 0, h], [0, hy + 0.005, h], [0, -hy - 0.005, h]])
    uv, z = sc.project(tops)
    seg0, seg1 = (read_depth_raw(out / f"truth/seg/000{i}.png", allow_8bit=False) for i in (0, 1))
    d0, d1 = (read_depth(out / f"depth/000{i}.png", 0.001) for i in (0, 1))
    inside = [
        (int(round(u)), int(round(v)), zz)
        for (u, v), zz in zip(uv, z)
        if 2 <= u < cam["width"] - 2 and 2 <= v < cam["height"] - 2
    ]
    assert inside, "no wall top in view"
    for u, v, zz in inside:
        assert seg0[v, u] == 0 and seg1[v, u] == 0
        assert abs(float(d0[v, u]) - zz) < 0.03  # the wall's top is where the tray was drawn
        assert abs(float(d1[v, u]) - float(d0[v, u])) < 0.01  # and it did not move
    # the support: the pixels of id 0 inside the tray have the drawn hue
    rgb = read_rgb(out / "rgb/0000.png")
    pts = sc.backproject_world(*np.meshgrid(np.arange(cam["width"]), np.arange(cam["height"])), d0)
    floor = (seg0 == 0) & (d0 > 0) & (np.abs(pts[..., 2]) < 0.003) & (np.abs(pts[..., 0]) < hx - 0.02)
    assert floor.sum() > 500
    med = np.median(rgb[floor].astype(float), axis=0) / 255
    got_h = colorsys.rgb_to_hsv(*med)[0]
    want_h = colorsys.rgb_to_hsv(*look.ground_rgb)[0]
    assert min(abs(got_h - want_h), 1 - abs(got_h - want_h)) < 0.04, (got_h, want_h)


def test_surroundings_stand_beyond_the_tray_still_and_in_their_own_colour(tmp_path):
    """sim.domain.surround_share: blocks of the drawn size and hue stand beyond the tray's walls; they are
    background (id 0), do not move between frames and rise to their drawn height; a look without them
    draws the same camera, tray and colours as before they existed (their draws come last)."""
    d = DomainParams(
        randomise=True,
        plain_ground_share=1.0,
        tray_share=1.0,
        height_m=(0.9, 1.0),
        tilt_deg=(0.0, 5.0),
        surround_share=1.0,
        surround_reach_m=(0.0, 0.05),
        surround_size_m=(0.1, 0.12),
        surround_height_m=(0.1, 0.2),
        tray_margin_m=(0.12, 0.13),
    )
    cfg = small_config(domain=d, sensor="ideal")
    look = pile_look(cfg, "train", "pile00")
    plain = pile_look(
        small_config(domain=dataclasses.replace(d, surround_share=0.0), sensor="ideal"), "train", "pile00"
    )
    assert look.surround and not plain.surround
    assert dataclasses.replace(look, surround=()) == plain
    hx, hy, _ = look.tray
    for cx, cy, bx, by, h, *rgb in look.surround:
        assert abs(cx) - bx >= hx + 0.01 - 1e-9 or abs(cy) - by >= hy + 0.01 - 1e-9
        assert 0.05 <= bx <= 0.06 and 0.1 <= h <= 0.2
    out = tmp_path / "s"
    simulate_sequence(out, cfg, "train", "pile00", faults=False)
    cam, sc = _recorded_camera(out)
    seg0 = read_depth_raw(out / "truth/seg/0000.png", allow_8bit=False)
    d0, d1 = (read_depth(out / f"depth/000{i}.png", 0.001) for i in (0, 1))
    rgb = read_rgb(out / "rgb/0000.png")
    seen = 0
    for cx, cy, bx, by, h, *alb in look.surround:
        ((u, v),) = np.round(sc.project(np.array([[cx, cy, h]]))[0]).astype(int)
        zz = float(sc.project(np.array([[cx, cy, h]]))[1][0])
        if not (3 <= u < cam["width"] - 3 and 3 <= v < cam["height"] - 3):
            continue
        # background that stays; the block's top there, or another block in front of it
        assert seg0[v, u] == 0 and float(d0[v, u]) < zz + 0.01 and abs(float(d1[v, u]) - float(d0[v, u])) < 0.005
        if abs(float(d0[v, u]) - zz) > 0.01:
            continue
        seen += 1
        got = colorsys.rgb_to_hsv(*(rgb[v - 2 : v + 3, u - 2 : u + 3].reshape(-1, 3).mean(0) / 255))[0]
        want = colorsys.rgb_to_hsv(*alb)[0]
        if colorsys.rgb_to_hsv(*alb)[1] > 0.3:  # a hue only where the colour has one
            assert min(abs(got - want), 1 - abs(got - want)) < 0.05, (got, want)
    assert seen, "no block's top centre in view"
    saved = json.loads((out / "truth/look.json").read_text())
    assert len(saved["surround"]) == len(look.surround)
