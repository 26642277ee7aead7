"""Simulated depth sensors (sim/sensor.py), the depth codecs (io/depthcodec.py) and the sim config."""

import numpy as np
import pytest

from autograsp.config import D435Params, Params, RGBDriftParams, SimParams, ToFParams
from autograsp.io.depthcodec import decode_depth, encode_depth, scale_offset
from autograsp.io.images import BadInput
from autograsp.sim.pipeline import config_from_params
from autograsp.sim.sensor import apply_d435, apply_tof, d435_sigma, drift_rgb, occlusion_band, tof_sigma

FX = 615.0
LINEAR8 = {"depth_encoding": "linear8", "depth_min_m": 0.5, "depth_max_m": 1.8}


def textured(h, w, seed=0, level=140):
    return np.clip(np.random.default_rng(seed).normal(level, 30, (h, w, 3)), 0, 255).astype(np.uint8)


# --- codecs -------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "enc,step", [({"depth_scale_m": 0.001}, 0.001), ({"depth_scale_m": 0.0001}, 0.0001), (LINEAR8, 1.3 / 255)]
)
def test_codec_round_trip_within_half_a_step(enc, step):
    z = np.random.default_rng(0).uniform(0.6, 1.7, (50, 60))
    z[::7, ::5] = 0  # no reading
    raw = encode_depth(z, enc)
    assert raw.dtype == np.uint16
    back = decode_depth(raw, enc)
    assert back.dtype == np.float32
    assert np.all(back[z == 0] == 0) and np.all(back[z > 0] > 0)
    assert np.abs(back - z)[z > 0].max() <= step / 2 + 1e-6
    assert scale_offset(enc)[0] == pytest.approx(step)


def test_linear8_clips_out_of_range_readings_and_keeps_zero_for_none():
    raw = encode_depth(np.array([[0.0, 0.1, 0.5, 1.8, 3.0, np.nan]]), LINEAR8)
    assert raw.tolist() == [[0, 1, 1, 255, 255, 0]]
    assert decode_depth(np.array([[0, 255]], np.uint8), LINEAR8).tolist() == [[0.0, pytest.approx(1.8)]]


def test_absent_encoding_means_scaled():
    raw = np.array([[0, 1000, 1500]], np.uint16)
    assert decode_depth(raw, {"depth_scale_m": 0.001}).tolist() == [[0.0, 1.0, pytest.approx(1.5)]]


@pytest.mark.parametrize(
    "enc,raw,msg",
    [
        ({"depth_encoding": "log16", "depth_scale_m": 0.001}, [[1]], "unknown depth_encoding 'log16'"),
        ({"depth_encoding": "linear8", "depth_min_m": 0.5}, [[1]], "needs field depth_max_m"),
        ({"depth_encoding": "linear8", "depth_min_m": 1.0, "depth_max_m": 0.5}, [[1]], "depth_min_m < depth_max_m"),
        (LINEAR8, [[300]], "values 0..255, found 300"),
        ({"depth_scale_m": "0.001"}, [[1]], "must be a finite number"),
    ],
)
def test_codec_errors_name_the_file_and_reason(enc, raw, msg):
    with pytest.raises(BadInput, match=msg) as e:
        decode_depth(np.array(raw, np.uint16), enc, where="seq/camera.json")
    assert str(e.value).startswith("seq/camera.json: ")


# --- d435 ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("z", [0.5, 1.0, 1.5])
def test_d435_noise_follows_the_stereo_formula(z):
    p = D435Params(random_dropout=0.0, lowtex_dropout=0.0)
    clean = np.full((300, 300), z, np.float32)
    out = apply_d435(clean, textured(300, 300), FX, p, np.random.default_rng(1))
    assert np.all(out > 0)  # a flat textured plane: no edge, no hole
    expect = z * z * 0.08 / (FX * 0.050)
    assert float(d435_sigma(z, FX, p)) == pytest.approx(expect)
    assert np.std(out - z) == pytest.approx(expect, rel=0.05)


def test_d435_occlusion_band_lies_left_of_a_near_object_with_the_stereo_width():
    z = np.full((60, 200), 1.0, np.float32)
    z[:, 100:150] = 0.6  # a near block
    band = occlusion_band(z, FX, 0.050, 0.01)
    width = FX * 0.050 * (1 / 0.6 - 1 / 1.0)  # 20.5 px
    cols = np.nonzero(band[30])[0]
    assert cols.min() == 100 - int(np.floor(width)) and cols.max() == 99
    assert not band[:, 150:].any()  # nothing on the right side, nothing on the block itself
    out = apply_d435(z, textured(60, 200), FX, D435Params(), np.random.default_rng(0))
    assert np.all(out[band] == 0)


def test_d435_flying_pixels_and_flickering_holes_along_edges():
    z = np.full((200, 200), 1.0, np.float32)
    z[50:150, 50:150] = 0.9
    rgb = textured(200, 200)
    p = D435Params(random_dropout=0.0, lowtex_dropout=0.0)
    a = apply_d435(z, rgb, FX, p, np.random.default_rng(1))
    b = apply_d435(z, rgb, FX, p, np.random.default_rng(2))
    edge = np.zeros_like(z, bool)
    edge[50:150, [49, 50, 149, 150]] = True
    edge[[49, 50, 149, 150], 50:150] = True
    # mixed depths well between the two surfaces on the edge, none far from it
    mid = (a > 0.92) & (a < 0.98)
    assert mid[edge].mean() > 0.05 and mid[70:130, 70:130].mean() == 0
    band = occlusion_band(z, FX, p.baseline_m, p.edge_jump_m)
    flicker = ((a == 0) ^ (b == 0)) & ~band
    assert flicker[edge].mean() > 0.2 and flicker[70:130, 70:130].mean() == 0
    assert np.all(a[band] == 0) and np.all(b[band] == 0)  # the band is geometry: it stays


def test_d435_drops_textureless_patches_more():
    z = np.full((200, 200), 1.0, np.float32)
    rgb = textured(200, 200)
    rgb[:, 100:] = 128  # flat colour
    out = apply_d435(z, rgb, FX, D435Params(lowtex_dropout=0.2), np.random.default_rng(0))
    assert (out[:, 110:] == 0).mean() > 5 * (out[:, :90] == 0).mean()


# --- tof ----------------------------------------------------------------------------------------------


def test_tof_noise_is_nearly_independent_of_depth_and_grows_on_dark_surfaces():
    p = ToFParams(random_dropout=0.0, dark_dropout=0.0)
    grey = np.full((300, 300, 3), 128, np.uint8)
    s = {
        z: np.std(apply_tof(np.full((300, 300), z, np.float32), grey, p, np.random.default_rng(3)) - z)
        for z in (0.5, 1.5)
    }
    assert 0.0012 < s[0.5] < s[1.5] < 1.5 * s[0.5] and s[1.5] < 0.002
    assert s[0.5] == pytest.approx(float(tof_sigma(0.5, 128 / 255, p)), rel=0.05)
    dark = np.full((300, 300, 3), 30, np.uint8)
    s_dark = np.std(apply_tof(np.full((300, 300), 1.0, np.float32), dark, p, np.random.default_rng(3)) - 1.0)
    assert s_dark > 1.5 * s[0.5]


def test_tof_loses_dark_surfaces_and_blurs_edges():
    z = np.full((200, 200), 1.0, np.float32)
    z[:, 100:] = 0.9
    rgb = np.full((200, 200, 3), 150, np.uint8)
    rgb[:100, :] = 10  # a dark top half
    out = apply_tof(z, rgb, ToFParams(), np.random.default_rng(0))
    assert (out[:100, :90] == 0).mean() > 0.3 and (out[100:, :90] == 0).mean() < 0.01
    zone = out[100:, 98:102]
    assert ((zone > 0.915) & (zone < 0.985)).mean() > 0.3  # multipath and mixed pixels at the step
    away = out[100:, :90]
    assert np.abs(away[away > 0] - 1.0).max() < 0.02  # and nothing of it away from the step


# --- rgb drift and config -----------------------------------------------------------------------------


def test_rgb_drift_is_small_seeded_and_differs_between_frames():
    rgb = textured(50, 50)
    p = RGBDriftParams()
    a = drift_rgb(rgb, p, np.random.default_rng(1))
    b = drift_rgb(rgb, p, np.random.default_rng(2))
    assert np.array_equal(a, drift_rgb(rgb, p, np.random.default_rng(1)))
    ma, mb, m0 = (x.reshape(-1, 3).mean(0) for x in (a, b, rgb))
    assert not np.allclose(ma, mb, atol=0.1)
    assert np.all(np.abs(ma / m0 - 1) < 0.06) and np.all(np.abs(mb / m0 - 1) < 0.06)


def test_sim_params_choose_the_sensor():
    assert SimParams().sensor == "d435" == Params().sim.sensor
    cfg = config_from_params(SimParams(), seed=0, split="train")
    assert cfg.sensor == "d435" and cfg.d435 == D435Params() and cfg.p_camera_bumped == 0.05
    test = config_from_params(SimParams().replace(sensor="normalised8"), seed=0, split="test")
    assert test.p_camera_bumped == 0.0 and test.depth_encoding()["depth_encoding"] == "linear8"
    assert test.depth_encoding()["depth_scale_m"] == pytest.approx(1.3 / 255)
    with pytest.raises(ValueError, match="sensor 'kinect'"):
        config_from_params(sensor="kinect")
    from autograsp.config import ParamsError

    with pytest.raises(ParamsError, match=r"sim\.sensor: 'kinect' is not one of"):
        SimParams.from_dict({**SimParams().to_dict(), "sensor": "kinect"})
    with pytest.raises(ParamsError, match="depth_min_m < depth_max_m"):
        SimParams.from_dict({**SimParams().to_dict(), "normalised8": {"depth_min_m": 1.0, "depth_max_m": 0.5}})


@pytest.mark.parametrize(
    "enc",
    [
        {"depth_scale_m": 0.00025},
        {"depth_encoding": "linear8", "depth_min_m": 0.37, "depth_max_m": 2.11, "depth_scale_m": 0.1},
    ],
)
def test_one_depth_decoder_for_camera_json_and_the_frames_table(tmp_path, enc):
    # camera.json's fields (decode_depth) and the frames table's (scale, offset) pair (read_depth, via
    # read_camera) give the same float32 metres, bit for bit
    import json

    from autograsp.io.camera import read_camera
    from autograsp.io.depthcodec import scale_offset
    from autograsp.io.images import read_depth, write_png

    raw = np.random.default_rng(3).integers(0, 256, (12, 16)).astype(np.uint16)
    raw[0] = 0
    write_png(tmp_path / "d.png", raw)
    (tmp_path / "camera.json").write_text(
        json.dumps({"width": 16, "height": 12, "fx": 1.0, "fy": 1.0, "cx": 7.5, "cy": 5.5, **enc})
    )
    cam = read_camera(tmp_path / "camera.json")
    assert (cam.depth_scale_m, cam.depth_offset_m) == scale_offset(enc)
    want = decode_depth(raw, enc)
    got = read_depth(tmp_path / "d.png", cam.depth_scale_m, cam.depth_offset_m)
    assert got.dtype == want.dtype == np.float32 and np.array_equal(got, want) and (got[0] == 0).all()
    lo = enc.get("depth_min_m", 0.0)
    assert float(got[1, 0]) == pytest.approx(lo + raw[1, 0] * scale_offset(enc)[0], abs=1e-6)
