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


@pytest.mark.slow
def test_calibrate_finds_the_bumped_pairs(tmp_path):
    seq = tmp_path / "bump"
    cfg = small_config(sensor="d435", seed=3, logs_min=6, logs_max=6, p_camera_bumped=0.5)
    simulate_sequence(seq, cfg, "train", "bump", faults=True)
    steps = pd.read_parquet(seq / "truth/steps.parquet")
    bumped = steps["fault"].to_numpy()[1:] == "camera_bumped"  # pair i -> frame i+1's step
    assert bumped.any() and not bumped.all()
    cal = calibrate_recording(seq, k=4.0, min_change_m=0.02)["bump"]
    fit, motion = np.asarray(cal.motion_fit_px), np.asarray(cal.motion_px)
    # a bump of 6-20 mm and 0.5-2 degrees moves a 320x240 image by 1 px or more; a steady camera not at all
    assert fit[bumped].min() > 1.0 and fit[~bumped].max() < 0.3
    assert motion[~bumped].max() == 0.0 and motion[bumped].max() > 3.0
    assert {c.name: c.verdict for c in cal.checks}["motion"] == "bad"
    assert cal.n_steady == int((~bumped).sum())
    # the motion reported is QA's: the masks stage's motion_px of each pair (label.pair.label_pair)
    from autograsp.calibrate import read_sequence_frames
    from autograsp.config import DiffParams, RefineParams
    from autograsp.label.pair import label_pair

    frames, fx = read_sequence_frames(seq)
    qa_motion = [
        label_pair(a[1], b[1], a[0], b[0], DiffParams(k=4.0), RefineParams(), fx)[2]["motion_px"]
        for a, b in zip(frames[:-1], frames[1:])
    ]
    assert list(cal.motion_px) == qa_motion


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


@pytest.mark.slow  # about a second (CLI, the whole chain, or many frames): make test runs it, make test-fast does not
def test_calibrate_on_real_bin_pairs(realdata):
    """arc-bin-pairs: a RealSense SR300 over a bin, depth in 0.1 mm; every object leaves between the two
    frames, so the static part is the bin and its surroundings only."""
    for cam in (0, 1):
        frames = []
        for name in ("input", "background"):
            rgb = cv2.cvtColor(cv2.imread(str(realdata / f"{name}-{cam}.color.png")), cv2.COLOR_BGR2RGB)
            d = cv2.imread(str(realdata / f"{name}-{cam}.depth.png"), cv2.IMREAD_UNCHANGED) * np.float32(1e-4)
            frames.append((rgb, d))
        from autograsp.io.importer import read_intrinsics_txt

        fx = read_intrinsics_txt(realdata / f"camera-{cam}.intrinsics.txt")[0]
        cal = calibrate_pairs(frames, k=4.0, min_change_m=0.02, fx=fx)
        sigma = float(cal.noise.sigma(cal.median_depth_m))
        assert 0.0005 < sigma < 0.005  # a short-range structured-light sensor at 0.5-0.8 m: 1-3 mm
        assert cal.noise.quantum_m == pytest.approx(1e-4, rel=0.2)
        assert 0.1 < cal.holes_share < 0.6  # the SR300 loses the bin's dark and steep parts
        assert cal.motion_px[0] < 1.0  # the cameras are fixed
        # most of the bin changed: the static share left for the noise is small but enough
        assert cal.noise.n_pixels.sum() > 10000


def _numbered_sequence(seq, n, upper=(), size=(48, 64)):
    """A still camera: frame k's depth is a plane at 800 + k mm (so the order shows), its RGB noise; frame
    numbers 0 .. n-1 without zero padding, the names in ``upper`` with a .PNG extension."""
    from autograsp.io.camera import Camera, write_camera

    h, w = size
    rng = np.random.default_rng(0)
    (seq / "rgb").mkdir(parents=True)
    (seq / "depth").mkdir()
    write_camera(seq / "camera.json", Camera(w, h, 60.0, 60.0, w / 2, h / 2, 0.001))
    for k in range(n):
        ext = ".PNG" if k in upper else ".png"
        cv2.imwrite(str(seq / "rgb" / f"{k}{ext}"), rng.integers(0, 256, (h, w, 3), dtype=np.uint8))
        cv2.imwrite(str(seq / "depth" / f"{k}{ext}"), np.full((h, w), 800 + k, np.uint16))


def test_frames_are_read_in_ingest_order_with_any_extension_case(tmp_path):
    """0.png .. 10.png in numeric order (not 0, 1, 10, 2 ...), 3.PNG and 7.PNG included: the listing is
    ingest's (io.recording.validate_sequence)."""
    from autograsp.calibrate import read_sequence_frames

    seq = tmp_path / "seq"
    _numbered_sequence(seq, 11, upper=(3, 7))
    frames, fx = read_sequence_frames(seq)
    assert fx == 60.0
    assert [round(float(d.mean()) * 1000) for _, d in frames] == [800 + k for k in range(11)]


def test_max_frames_reads_only_the_frames_it_keeps(tmp_path):
    """A corrupt frame past max_frames is never read (it was: every frame was decoded, then cut)."""
    seq = tmp_path / "seq"
    _numbered_sequence(seq, 6)
    data = (seq / "rgb/4.png").read_bytes()
    (seq / "rgb/4.png").write_bytes(data[:60])  # the header survives, the pixels do not
    cal = calibrate_recording(seq, k=4.0, min_change_m=0.02, max_frames=3)["seq"]
    assert len(cal.motion_px) == 2  # pairs 0-1 and 1-2
    with pytest.raises(Exception, match="4.png"):
        calibrate_recording(seq, k=4.0, min_change_m=0.02)


def _plane_frames(sigma_m, n=3, seed=0):
    """``n`` frames of a still camera over a textured plane at 0.8 m with Gaussian depth noise ``sigma_m``."""
    rng = np.random.default_rng(seed)
    rgb = cv2.GaussianBlur(rng.integers(0, 256, (120, 160, 3), dtype=np.uint8), (5, 5), 1.5)
    return [
        (rgb, np.round((0.8 + rng.normal(0, sigma_m, (120, 160))) / 1e-4).astype(np.float32) * np.float32(1e-4))
        for _ in range(n)
    ]


def test_pooled_k_keeps_the_margin_on_the_noisier_sequence():
    """Two sequences: a quiet one keeps k = 4, a noisy one needs it lowered. The pooled diff.k must keep the
    2x margin under the smallest change on (at least 90 % of) the pairs, so here on the noisy one's pairs too:
    the maximum (the old pooling) gave 4, whose threshold on the noisy sequence is above half the change."""
    from autograsp.calibrate import pooled_k, pooled_snippet

    quiet = calibrate_pairs(_plane_frames(0.0005), k=4.0, min_change_m=0.02, fx=200.0)
    noisy = calibrate_pairs(_plane_frames(0.0022, seed=1), k=4.0, min_change_m=0.02, fx=200.0)
    assert quiet.k == 4.0 and 2.5 < noisy.k < 3.9, (quiet.k, noisy.k)
    cals = {"a": quiet, "b": noisy}
    k = pooled_snippet(cals)["diff"]["k"]
    assert k == pytest.approx(noisy.k, rel=0.01) and pooled_k(cals) == noisy.k
    assert float(noisy.noise.threshold(noisy.median_depth_m, k)) <= 0.5 * 0.02 * 1.01
    # 2 noisy pairs among 18 quiet ones (10 %) do not set k for all
    many = {f"q{i}": quiet for i in range(9)} | {"b": noisy}
    assert pooled_k(many) == 4.0


def test_motion_is_the_verified_one_qa_reads_on_a_real_static_pair(realdata, tmp_path):
    """arc-bin-pairs camera 0 read background -> input (the cameras are fixed): the raw registration finds
    0.7 px, which warping does not confirm. calibrate reported that raw motion (a 'moved' pair, no steady
    pair for the noise, qa.max_motion_px 2.1); QA's motion_px (label.pair.register_pair) is 0."""
    from autograsp.io.camera import Camera, write_camera
    from autograsp.io.importer import read_intrinsics_txt

    seq = tmp_path / "cam0"
    (seq / "rgb").mkdir(parents=True)
    (seq / "depth").mkdir()
    for k, name in enumerate(("background", "input")):
        cv2.imwrite(str(seq / "rgb" / f"{k:04d}.png"), cv2.imread(str(realdata / f"{name}-0.color.png")))
        cv2.imwrite(
            str(seq / "depth" / f"{k:04d}.png"), cv2.imread(str(realdata / f"{name}-0.depth.png"), cv2.IMREAD_UNCHANGED)
        )
    fx, fy, cx, cy = read_intrinsics_txt(realdata / "camera-0.intrinsics.txt")
    write_camera(seq / "camera.json", Camera(640, 480, fx, fy, cx, cy, 1e-4))
    cal = calibrate_recording(seq, k=4.0, min_change_m=0.02)["cam0"]
    assert cal.motion_px == (0.0,) and cal.n_steady == 1
    assert {c.name: c.verdict for c in cal.checks}["motion"] == "ok"
    assert cal.snippet()["qa"]["max_motion_px"] == 0.7  # the default: the check stays on
    assert cal.motion_fit_px[0] > 0.5  # what the registration alone finds
