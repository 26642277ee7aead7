"""`autograsp calibrate`: the sensor measured from simulated recordings of each profile and a real one."""

import json

import cv2
import numpy as np
import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

from autograsp.calibrate import calibrate_pairs, calibrate_recording
from autograsp.cli import app
from autograsp.config import D435Params, ToFParams
from autograsp.sim.record import simulate_sequence
from autograsp.sim.sensor import NoiseModel, d435_sigma, tof_sigma

from conftest import small_config


@pytest.fixture(scope="module")
def profile_recordings(tmp_path_factory):
    root = tmp_path_factory.mktemp("profiles")
    for sensor in ("d435", "tof", "normalised8", "ideal"):
        simulate_sequence(root / "train" / sensor, small_config(sensor=sensor), "train", sensor, faults=False)
    return root


def truth_sigma(sensor, z):
    fx = small_config().fx
    if sensor in ("d435", "normalised8"):
        return d435_sigma(z, fx, D435Params())
    if sensor == "ideal":
        return NoiseModel().sigma(z)
    return None


@pytest.mark.parametrize("sensor", ["d435", "tof", "normalised8", "ideal"])
def test_calibrate_measures_each_simulated_sensor(profile_recordings, sensor):
    cal = calibrate_recording(profile_recordings / "train" / sensor, k=4.0, min_change_m=0.02)[sensor]
    z = cal.median_depth_m
    sigma = float(cal.noise.sigma(z))
    if sensor == "tof":  # depends on the albedo: between that of a bright and a dark surface
        assert tof_sigma(z, 1.0, ToFParams()) * 0.8 < sigma < tof_sigma(z, 0.2, ToFParams())
    else:
        assert sigma == pytest.approx(truth_sigma(sensor, z), rel=0.2)
    q = 1.3 / 255 if sensor == "normalised8" else 0.001
    assert cal.noise.quantum_m == pytest.approx(q, rel=0.2)
    assert max(cal.motion_px) < 0.5  # the camera stood still
    assert 0 < cal.holes_share < 0.1
    names = [c.name for c in cal.checks]
    assert names == ["noise", "quantum", "holes", "flicker", "motion", "static_change"]
    snip = cal.snippet()
    assert set(snip) == {"diff", "qa"} and 2.5 <= snip["diff"]["k"] <= 4.0
    # the metric threshold of the snippet at the median depth equals the adaptive one
    thr = snip["diff"]["min_m"] + snip["diff"]["a"] * z * z
    assert thr == pytest.approx(float(cal.noise.threshold(z, cal.k)), rel=0.15)


def test_flicker_and_holes_follow_the_sensor(profile_recordings):
    cals = calibrate_recording(profile_recordings, k=4.0, min_change_m=0.02)
    assert set(cals) == {"train/d435", "train/tof", "train/normalised8", "train/ideal"}
    # active stereo drops readings along edges and textureless patches, differently each frame
    assert cals["train/d435"].flicker_share > 5 * cals["train/tof"].flicker_share
    assert cals["train/d435"].holes_share > cals["train/tof"].holes_share
    # 8-bit depth: the quantum check is no longer ok, the 1 mm sensors' is
    verdict = {k: {c.name: c.verdict for c in cal.checks} for k, cal in cals.items()}
    assert verdict["train/normalised8"]["quantum"] != "ok" and verdict["train/d435"]["quantum"] == "ok"


def test_calibrate_finds_the_bumped_pairs(tmp_path):
    seq = tmp_path / "bump"
    cfg = small_config(sensor="d435", seed=3, logs_min=6, logs_max=6, p_camera_bumped=0.5)
    simulate_sequence(seq, cfg, "train", "bump", faults=True)
    steps = pd.read_parquet(seq / "truth/steps.parquet")
    bumped = steps["fault"].to_numpy()[1:] == "camera_bumped"  # pair i -> frame i+1's step
    assert bumped.any() and not bumped.all()
    cal = calibrate_recording(seq, k=4.0, min_change_m=0.02)["bump"]
    motion = np.asarray(cal.motion_px)
    # a bump of 6-20 mm and 0.5-2 degrees moves a 320x240 image by 1 px or more; a steady camera not at all
    assert motion[bumped].min() > 1.0 and motion[~bumped].max() < 0.3
    assert {c.name: c.verdict for c in cal.checks}["motion"] == "bad"
    assert cal.n_steady == int((~bumped).sum())


def test_cli_prints_verdicts_and_writes_the_snippet(profile_recordings, tmp_path):
    out = tmp_path / "snippet.yaml"
    res = CliRunner().invoke(app, ["calibrate", str(profile_recordings / "train" / "normalised8"), "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "depth quantum: 5.10 mm" in res.output and "noise at" in res.output
    assert res.output.strip().splitlines()[-1].startswith("verdict: ")
    snip = yaml.safe_load(out.read_text())
    assert set(snip["diff"]) == {"method", "k", "min_m", "a", "b", "c"}
    # the snippet is valid params: it loads over the defaults
    from autograsp.config import Params, to_dict

    d = to_dict(Params())
    for block, keys in snip.items():
        d[block].update(keys)
    Params.from_dict(d)
    assert set(snip["qa"]) == {"max_outside_change", "max_motion_px"}
    # 8-bit depth: the metric floor holds at least one quantum
    assert snip["diff"]["min_m"] >= 1.3 / 255


def test_cli_refuses_a_folder_that_is_no_recording(tmp_path):
    res = CliRunner().invoke(app, ["calibrate", str(tmp_path)])
    assert res.exit_code == 2 and "not a recording" in res.output


def test_normalised8_camera_json_says_how_to_decode(profile_recordings):
    cam = json.loads((profile_recordings / "train/normalised8/camera.json").read_text())
    assert cam["depth_encoding"] == "linear8" and cam["depth_min_m"] < cam["depth_max_m"]
    raw = cv2.imread(str(profile_recordings / "train/normalised8/depth/0000.png"), cv2.IMREAD_UNCHANGED)
    assert raw.dtype == np.uint16 and raw.max() <= 255 and raw.min() == 0


def test_calibrate_on_real_bin_pairs(realdata):
    """arc-bin-pairs: a RealSense SR300 over a bin, depth in 0.1 mm; every object leaves between the two
    frames, so the static part is the bin and its surroundings only."""
    for cam in (0, 1):
        frames = []
        for name in ("input", "background"):
            rgb = cv2.cvtColor(cv2.imread(str(realdata / f"{name}-{cam}.color.png")), cv2.COLOR_BGR2RGB)
            d = cv2.imread(str(realdata / f"{name}-{cam}.depth.png"), cv2.IMREAD_UNCHANGED) * np.float32(1e-4)
            frames.append((rgb, d))
        cal = calibrate_pairs(frames, k=4.0, min_change_m=0.02)
        sigma = float(cal.noise.sigma(cal.median_depth_m))
        assert 0.0005 < sigma < 0.005  # a short-range structured-light sensor at 0.5-0.8 m: 1-3 mm
        assert cal.noise.quantum_m == pytest.approx(1e-4, rel=0.2)
        assert 0.1 < cal.holes_share < 0.6  # the SR300 loses the bin's dark and steep parts
        assert cal.motion_px[0] < 1.0  # the cameras are fixed
        # most of the bin changed: the static share left for the noise is small but enough
        assert cal.noise.n_pixels.sum() > 10000
