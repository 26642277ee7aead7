"""sim/sensor.PROFILES: the sensor profiles listed once; running one by name gives exactly what the
simulator wrote before the registry (``_before``: the branching sim/record.sense_frame had; same RNG draws,
same stored depth, same camera.json fields)."""

from __future__ import annotations

import numpy as np
import pytest

from autograsp.io.depthcodec import encode_depth
from autograsp.sim import sensor as S
from autograsp.sim.pipeline import config_from_params
from autograsp.sim.record import sense_frame
from autograsp.sim.sensor import apply_d435, apply_noise, apply_tof, drift_rgb


def _before(cfg, rgb, clean_m, fx, rng, rgb_rng):
    """sim/record.sense_frame and SimConfig.depth_encoding as they were before the registry (8eae18b)."""
    if cfg.sensor == "normalised8":
        lo, hi = cfg.normalised8.depth_min_m, cfg.normalised8.depth_max_m
        enc = {"depth_scale_m": (hi - lo) / 255.0, "depth_encoding": "linear8", "depth_min_m": lo, "depth_max_m": hi}
    else:
        enc = {"depth_scale_m": cfg.depth_scale_m}
    if cfg.sensor == "ideal":
        return rgb, encode_depth(apply_noise(clean_m, cfg.noise, rng), enc), enc
    if cfg.sensor == "tof":
        depth = apply_tof(clean_m, rgb, cfg.tof, rng)
    else:
        depth = apply_d435(clean_m, rgb, fx, cfg.d435, rng)
    return drift_rgb(rgb, cfg.rgb_drift, rgb_rng), encode_depth(depth, enc), enc


def _frame():
    rng = np.random.default_rng(5)
    clean = np.full((48, 64), 0.9, np.float32)
    clean[10:30, 20:40] = 0.8  # a box: edges, occlusion band, flying pixels
    clean[:, :3] = 0.0  # nothing hit
    rgb = rng.integers(0, 255, (48, 64, 3), dtype=np.uint8)
    rgb[30:, :] = 5  # dark and textureless
    return rgb, clean


@pytest.mark.parametrize("name", S.SENSORS)
def test_a_profile_by_name_equals_the_simulator_frame(name):
    cfg = config_from_params(sensor=name)
    rgb, clean = _frame()
    want_rgb, want_depth, want_enc = _before(cfg, rgb, clean, 61.5, np.random.default_rng(1), np.random.default_rng(2))
    got_rgb, depth_m = S.sense(cfg, rgb, clean, 61.5, np.random.default_rng(1), np.random.default_rng(2))
    np.testing.assert_array_equal(got_rgb, want_rgb)
    np.testing.assert_array_equal(encode_depth(depth_m, S.depth_encoding(cfg)), want_depth)
    assert S.depth_encoding(cfg) == cfg.depth_encoding() == want_enc
    rec_rgb, rec_depth = sense_frame(cfg, rgb, clean, 61.5, np.random.default_rng(1), np.random.default_rng(2))
    np.testing.assert_array_equal(rec_rgb, want_rgb)
    np.testing.assert_array_equal(rec_depth, want_depth)
    assert (got_rgb is rgb) == (name == "ideal")  # every profile but ideal drifts the RGB


def test_profiles_are_one_list():
    from autograsp.config import SimParams
    from autograsp.config.sensor import SENSORS

    assert S.SENSORS == SENSORS == ("d435", "tof", "normalised8", "ideal")
    assert SimParams.from_dict({**SimParams().to_dict(), "sensor": "tof"}).sensor == "tof"
    with pytest.raises(Exception, match="sim.sensor: 'sonar' is not one of"):
        SimParams.from_dict({**SimParams().to_dict(), "sensor": "sonar"})
    assert all(S.PROFILES[n].name == n for n in S.SENSORS)
    cfg = config_from_params()
    for p in S.PROFILES.values():  # every named params attribute exists
        assert hasattr(cfg, p.params) and (p.encoding_params is None or hasattr(cfg, p.encoding_params))
    with pytest.raises(ValueError, match="sensor 'sonar' is not one of d435, tof, normalised8, ideal"):
        S.profile("sonar")
    enc = S.depth_encoding(config_from_params(sensor="normalised8"))
    assert enc["depth_encoding"] == "linear8" and enc["depth_scale_m"] == pytest.approx(1.3 / 255)
