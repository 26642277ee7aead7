"""`autograsp import bag`: ROS 1 / ROS 2 / RealSense bags of a pile being cleared -> keyframed recordings.

The bags are written here with rosbags' writers from a synthetic scene: boxes and discs (depth bumps)
on a table plane 0.7 m below a 160x120 camera, cleared in 3 removals; an "arm" (a near blob with a
skin-coloured patch) crosses the view for each removal and once more with nothing removed; the depth
has 1 mm gaussian noise and random holes that come and go (and bursts of many holes).
"""

from __future__ import annotations

import doctest

import numpy as np
import pytest
from typer.testing import CliRunner

from autograsp.io import bag as B
from autograsp.io import keyframes as KF
from autograsp.io.images import BadInput, read_depth, read_rgb
from autograsp.io.recording import scan_recordings

W, H = 160, 120
K_COLOR = np.array([[140.0, 0, 79.5], [0, 140.0, 59.5], [0, 0, 1]])
TABLE_Z = 0.7
FPS = 10.0
SETTLE_S = 1.0
# (kind, centre x, centre y [m, colour camera frame], size, top z [m], RGB); removed in this order
OBJECTS = [
    ("box", -0.12, -0.06, (0.045, 0.03), 0.655, (200, 40, 40)),
    ("disc", 0.10, 0.05, 0.035, 0.66, (40, 170, 60)),
    ("box", 0.02, -0.03, (0.04, 0.035), 0.64, (50, 70, 210)),
    ("disc", -0.05, 0.08, 0.04, 0.665, (220, 200, 40)),
]
TABLE_RGB = (120, 120, 120)
ARM_RGB = (205, 150, 120)
ARM_Z = 0.35
# timeline: ("state", k, n frames) or ("arm", k_before, k_after, n frames)
TIMELINE = [
    ("state", 0, 20),
    ("arm", 0, 1, 8),
    ("state", 1, 15),
    ("arm", 1, 1, 6),
    ("state", 1, 15),
    ("arm", 1, 2, 8),
    ("state", 2, 20),
    ("arm", 2, 3, 8),
    ("state", 3, 20),
]


def render(K, size, origin, objects, with_rgb=False):
    """Ray-cast the scene (top faces of the objects over the table) from a camera at ``origin``
    (colour-camera frame, same orientation): depth (H, W) float64 m, and RGB (H, W, 3) uint8."""
    w, h = size
    u, v = np.meshgrid(np.arange(w, dtype=float), np.arange(h, dtype=float))
    dx, dy = (u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1]
    depth = np.full((h, w), TABLE_Z - origin[2])
    rgb = np.empty((h, w, 3), np.uint8)
    rgb[:] = TABLE_RGB
    for kind, cx, cy, s, top, colour in objects:
        z = top - origin[2]
        x, y = origin[0] + z * dx, origin[1] + z * dy
        if kind == "box":
            inside = (np.abs(x - cx) <= s[0]) & (np.abs(y - cy) <= s[1])
        else:
            inside = (x - cx) ** 2 + (y - cy) ** 2 <= s * s
        hit = inside & (z < depth)
        depth[hit] = z
        rgb[hit] = colour
    return (depth, rgb) if with_rgb else depth


def states():
    """Clean depth and RGB of the 4 states of the pile (k = objects removed)."""
    return [render(K_COLOR, (W, H), (0, 0, 0), OBJECTS[k:], with_rgb=True) for k in range(len(OBJECTS))]


def pile_frames(seed=0):
    """The recording: list of (t s, rgb, depth m with noise and holes (0)), the state of each frame
    (-1 while the arm is in view) and the expected keyframe indices."""
    rng = np.random.default_rng(seed)
    clean = states()
    frames, state_of, expected = [], [], []
    yy, xx = np.mgrid[0:H, 0:W]
    for seg in TIMELINE:
        if seg[0] == "state":
            k, n = seg[1], seg[2]
            expected.append(len(frames) + int(round(SETTLE_S * FPS)))
            for _ in range(n):
                frames.append((clean[k][1].copy(), clean[k][0].copy()))
                state_of.append(k)
        else:
            k0, k1, n = seg[1:]
            for i in range(n):
                k = k0 if i < n // 2 else k1
                d, rgb = clean[k][0].copy(), clean[k][1].copy()
                ax, ay = 30 + 100 * i / max(n - 1, 1), 40 + 30 * i / max(n - 1, 1)
                arm = (xx - ax) ** 2 + (yy - ay) ** 2 <= 18**2
                d[arm], rgb[arm] = ARM_Z, ARM_RGB
                frames.append((rgb, d))
                state_of.append(-1)
    out = []
    for i, (rgb, d) in enumerate(frames):
        d = d + rng.normal(0, 0.001, d.shape)
        holes = rng.random(d.shape) < (0.15 if i % 7 == 3 else 0.02)
        d[holes] = 0.0
        out.append((i / FPS, rgb, d.astype(np.float32)))
    assert expected[2] - 10 == 49  # the run after the no-removal crossing: not a keyframe
    del expected[2]
    return out, np.array(state_of), expected


# ------------------------------------------------------------------------------------------------
# writing bags with rosbags


def _typestore(ros):
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS1_NOETIC if ros == 1 else Stores.ROS2_HUMBLE)


def _header(ts, ros, t_ns, frame_id="camera"):
    T = ts.types["builtin_interfaces/msg/Time"]
    Hd = ts.types["std_msgs/msg/Header"]
    stamp = T(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)
    return Hd(seq=0, stamp=stamp, frame_id=frame_id) if ros == 1 else Hd(stamp=stamp, frame_id=frame_id)


def _image(ts, ros, t_ns, arr, encoding):
    Img = ts.types["sensor_msgs/msg/Image"]
    arr = np.ascontiguousarray(arr)
    h, w = arr.shape[:2]
    return Img(
        header=_header(ts, ros, t_ns),
        height=h,
        width=w,
        encoding=encoding,
        is_bigendian=0,
        step=arr.nbytes // h,
        data=np.frombuffer(arr.tobytes(), np.uint8),
    )


def _info(ts, ros, t_ns, K, size):
    CI = ts.types["sensor_msgs/msg/CameraInfo"]
    roi = ts.types["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
    P = np.hstack([K, np.zeros((3, 1))]).ravel()
    mats = dict(D=np.zeros(5), K=K.ravel().astype(float), R=np.eye(3).ravel(), P=P)
    if ros == 2:
        mats = {k.lower(): v for k, v in mats.items()}
    return CI(
        header=_header(ts, ros, t_ns),
        height=size[1],
        width=size[0],
        distortion_model="plumb_bob",
        binning_x=0,
        binning_y=0,
        roi=roi,
        **mats,
    )


class BagWriter:
    """Both rosbags writers behind one small interface: ``write(topic, t_ns, msg)``."""

    def __init__(self, path, ros, mcap=False):
        from rosbags.rosbag1 import Writer as W1
        from rosbags.rosbag2 import StoragePlugin, Writer as W2

        self.ros, self.ts = ros, _typestore(ros)
        storage = StoragePlugin.MCAP if mcap else StoragePlugin.SQLITE3
        self.w = W1(path) if ros == 1 else W2(path, version=9, storage_plugin=storage)
        self.cons = {}

    def __enter__(self):
        self.w.open()
        return self

    def __exit__(self, *exc):
        self.w.close()

    def write(self, topic, t_ns, msg):
        mt = msg.__msgtype__
        if topic not in self.cons:
            self.cons[topic] = self.w.add_connection(topic, mt, typestore=self.ts)
        ser = self.ts.serialize_ros1 if self.ros == 1 else self.ts.serialize_cdr
        self.w.write(self.cons[topic], t_ns, ser(msg, mt))


T0_NS = 1_700_000_000_000_000_000


def write_pile_bag(path, ros, frames, topics, depth_enc, color_enc, extra_depth=False, mcap=False):
    """A ROS bag of the recording; depth 16UC1 (mm, 0 = hole) or 32FC1 (m, NaN = hole); ROS 2: SQLite
    storage, or MCAP (ROS 2's default since Iron)."""
    with BagWriter(path, ros, mcap) as bw:
        ts = bw.ts
        bw.write(topics["info"], T0_NS, _info(ts, ros, T0_NS, K_COLOR, (W, H)))
        if extra_depth:  # unaligned depth of another size and its info: auto-detection must skip them
            bw.write("/camera/depth/camera_info", T0_NS, _info(ts, ros, T0_NS, K_COLOR * 0.5, (80, 60)))
        for i, (t, rgb, d) in enumerate(frames):
            tn = T0_NS + int(round(t * 1e9))
            col = rgb if color_enc == "rgb8" else rgb[..., ::-1]
            bw.write(topics["rgb"], tn, _image(ts, ros, tn, col, color_enc))
            if depth_enc == "16UC1":
                dd = np.round(d * 1000).astype(np.uint16)
            else:
                dd = np.where(d > 0, d, np.nan).astype(np.float32)
            td = tn + 3_000_000  # depth 3 ms after colour
            bw.write(topics["depth"], td, _image(ts, ros, td, dd, depth_enc))
            if extra_depth and i < 3:
                bw.write("/camera/depth/image_rect_raw", td, _image(ts, ros, td, dd[::2, ::2].copy(), depth_enc))


ROS1_TOPICS = dict(
    rgb="/camera/color/image_raw", depth="/camera/aligned_depth_to_color/image_raw", info="/camera/color/camera_info"
)
ROS2_TOPICS = dict(rgb="/rgb/image", depth="/depth/image", info="/rgb/camera_info")


@pytest.fixture(scope="module")
def pile():
    return pile_frames()


@pytest.fixture(scope="module")
def bags(tmp_path_factory, pile):
    frames, _, _ = pile
    d = tmp_path_factory.mktemp("bags")
    write_pile_bag(d / "pile.bag", 1, frames, ROS1_TOPICS, "16UC1", "rgb8", extra_depth=True)
    write_pile_bag(d / "pile_ros2", 2, frames, ROS2_TOPICS, "32FC1", "bgr8")
    return {"ros1": d / "pile.bag", "ros2": d / "pile_ros2"}


# ------------------------------------------------------------------------------------------------
# keyframes (pure)


def _keyframes(times, depths, settle_s, **kw) -> list[int]:
    """The indices of the frames a :class:`KeyframeSelector` keeps, fed the frames in order."""
    sel = KF.KeyframeSelector(settle_s, **kw)
    return [i for i, (t, d) in enumerate(zip(times, depths)) if sel.update(t, d)]


def test_keyframes_one_per_stable_state(pile):
    frames, state_of, expected = pile
    times = np.array([f[0] for f in frames])
    idx = _keyframes(times, (f[2] for f in frames), SETTLE_S)
    assert idx == expected
    assert [int(state_of[i]) for i in idx] == [0, 1, 2, 3]


def test_keyframes_noise_is_not_change_and_noise_scale_is_estimated(pile):
    frames, state_of, _ = pile
    times = np.array([f[0] for f in frames])
    # a still scene of 5 s: one keyframe only, however the holes and the noise flicker
    still = [f[2] for f, s in zip(frames, state_of) if s == 0][:20] * 3
    idx = _keyframes(np.arange(len(still)) / FPS, still, SETTLE_S)
    assert idx == [10]
    sel = KF.KeyframeSelector(SETTLE_S)
    for t, _, d in frames:
        sel.update(t, d)
    # sigma(z) = s z^2 with 1 mm at ~0.69 m: s ~ 0.0021 / m
    assert 0.0017 < sel.noise_scale < 0.0025
    # without the noise-aware test a threshold below the noise sees change everywhere: never stable
    assert _keyframes(times, (f[2] for f in frames), SETTLE_S, change_thresh_m=0.0005, noise_k=0.0) == []
    with pytest.raises(ValueError, match="settle_s"):
        KF.KeyframeSelector(0.0)


# ------------------------------------------------------------------------------------------------
# registration (pure)


def test_register_identity_is_unchanged():
    rng = np.random.default_rng(1)
    d = rng.uniform(0.4, 1.0, (30, 40)).astype(np.float32)
    d[rng.random(d.shape) < 0.1] = 0
    out = B.register_depth_to_color(d, K_COLOR, K_COLOR, np.eye(4), (40, 30))
    assert out.dtype == np.float32 and out.shape == (30, 40)
    np.testing.assert_array_equal(out, d)


def test_register_translation_shifts_by_fx_tx_over_z_and_keeps_nearest():
    K = np.array([[100.0, 0, 39.5], [0, 100.0, 29.5], [0, 0, 1]])
    d = np.ones((60, 80))
    d[:, 40:60] = 0.5  # a near box over a plane at 1 m
    T = np.eye(4)
    T[0, 3] = 0.05  # plane shifts 100 * 0.05 / 1 = 5 px, box 10 px
    out = B.register_depth_to_color(d, K, K, T, (80, 60))
    row = np.zeros(80)
    row[5:45] = 1.0  # plane from depth columns 0..39
    row[45:50] = 0.0  # the box's shadow: seen by nobody
    row[50:70] = 0.5  # the box, nearer, hides the plane behind it (z-buffer)
    row[70:80] = 1.0  # plane from depth columns 65..74
    np.testing.assert_array_equal(out, np.tile(row, (60, 1)).astype(np.float32))


def test_register_splats_to_a_finer_colour_camera_without_pinholes():
    Kd = np.array([[50.0, 0, 19.5], [0, 50.0, 14.5], [0, 0, 1]])
    Kc = np.array([[100.0, 0, 39.5], [0, 100.0, 29.5], [0, 0, 1]])
    out = B.register_depth_to_color(np.full((30, 40), 0.8), Kd, Kc, np.eye(4), (80, 60))
    assert (out == np.float32(0.8)).all()


def test_pair_by_time_one_to_one_within_tolerance():
    pairs = B.pair_by_time(np.array([0, 100, 200, 300, 304]), np.array([305, 2, 198, 150]), 10)
    assert pairs == [(0, 1), (2, 2), (4, 0)]  # 100 has no depth within 10; 305 goes to the closer 304
    # a tie goes to the earlier colour frame
    assert B.pair_by_time(np.array([300, 310]), np.array([305]), 10) == [(0, 0)]


def test_doctests():
    for mod in (B, KF):
        res = doctest.testmod(mod)
        assert res.attempted > 0 and res.failed == 0


# ------------------------------------------------------------------------------------------------
# bags -> recordings


@pytest.mark.parametrize("which", ["ros1", "ros2"])
def test_import_bag_writes_the_stable_states(tmp_path, bags, pile, which):
    frames, _, _ = pile
    clean = states()
    raw = tmp_path / "raw"
    seq = raw / "train" / "seq01"
    n = B.import_bag(bags[which], seq, settle_s=SETTLE_S)
    assert n == 4
    res = scan_recordings(raw)
    assert res.skipped == []
    assert res.frames["frame"].tolist() == [0, 1, 2, 3]
    row = res.frames.iloc[0]
    assert (row.width, row.height, row.fx, row.cx, row.depth_scale_m) == (W, H, 140.0, 79.5, 0.001)
    for k in range(4):
        d = read_depth(seq / "depth" / f"{k:04d}.png", 0.001)
        rgb = read_rgb(seq / "rgb" / f"{k:04d}.png")
        np.testing.assert_array_equal(rgb, clean[k][1])  # colour order right, the arm absent
        valid = d > 0
        assert 0.8 < valid.mean() < 0.995  # one sensor frame: its holes kept, no more
        errs = [np.abs(d[valid] - c[0][valid]) for c in clean]
        assert np.median(errs[k]) < 0.0015 and np.mean(errs[k] < 0.005) > 0.99
        assert int(np.argmin([np.mean(e > 0.01) for e in errs])) == k


def test_read_bag_streams_detects_topics_and_pairs_frames(bags, pile):
    frames, _, _ = pile
    s = B.read_bag_streams(bags["ros1"])
    assert (s.rgb_topic, s.depth_topic, s.info_topic) == (ROS1_TOPICS["rgb"], ROS1_TOPICS["depth"], ROS1_TOPICS["info"])
    assert not s.registered and len(s) == len(frames)
    assert (s.camera.width, s.camera.height, s.camera.fx, s.camera.cy) == (W, H, 140.0, 59.5)
    got = list(s.frames())
    t0 = got[0][0]
    for (t, rgb, d), (te, rgbe, de) in zip(got[:15], frames[:15]):
        assert abs((t - t0) - te) < 1e-6
        np.testing.assert_array_equal(rgb, rgbe)
        np.testing.assert_array_equal(d, np.round(de * 1000).astype(np.float32) * np.float32(0.001))
    s2 = B.read_bag_streams(bags["ros2"])
    assert (s2.rgb_topic, s2.depth_topic, s2.info_topic) == (
        ROS2_TOPICS["rgb"],
        ROS2_TOPICS["depth"],
        ROS2_TOPICS["info"],
    )
    _, rgb, d = next(iter(s2.frames()))
    np.testing.assert_array_equal(rgb, frames[0][1])
    np.testing.assert_array_equal(d, frames[0][2])  # 32FC1 metres, NaN holes -> 0
    # a pairing tolerance below the 3 ms colour/depth offset pairs nothing
    with pytest.raises(BadInput, match="within"):
        B.read_bag_streams(bags["ros1"], max_pair_dt_s=0.001)


def test_ambiguous_topics_are_a_clear_error(tmp_path, pile):
    frames, _, _ = pile
    path = tmp_path / "two_cams.bag"
    with BagWriter(path, 1) as bw:
        bw.write("/cam/camera_info", T0_NS, _info(bw.ts, 1, T0_NS, K_COLOR, (W, H)))
        for t, rgb, d in frames[:3]:
            tn = T0_NS + int(t * 1e9)
            for name in ("/left/image", "/right/image"):
                bw.write(name, tn, _image(bw.ts, 1, tn, rgb, "rgb8"))
            bw.write("/depth", tn, _image(bw.ts, 1, tn, np.round(d * 1000).astype(np.uint16), "16UC1"))
    with pytest.raises(BadInput) as e:
        B.read_bag_streams(path)
    msg = str(e.value)
    assert str(path) in msg and "/left/image" in msg and "/right/image" in msg and "--rgb-topic" in msg
    s = B.read_bag_streams(path, rgb_topic="/right/image")
    assert (s.rgb_topic, s.depth_topic, s.info_topic, len(s)) == ("/right/image", "/depth", "/cam/camera_info", 3)
    with pytest.raises(BadInput, match="--depth-topic /nope is not in the bag"):
        B.read_bag_streams(path, rgb_topic="/left/image", depth_topic="/nope")


@pytest.mark.slow  # about a second (CLI, the whole chain, or many frames): make test runs it, make test-fast does not
def test_out_folder_refused_unless_force_and_failures_leave_nothing(tmp_path, bags):
    seq = tmp_path / "train" / "seq01"
    seq.mkdir(parents=True)
    (seq / "keep.txt").write_text("x")
    with pytest.raises(BadInput, match="not empty.*--force"):
        B.import_bag(bags["ros2"], seq, settle_s=SETTLE_S)
    assert (seq / "keep.txt").is_file()
    # a settle window longer than any still run: no keyframe, an error, and the old folder untouched
    with pytest.raises(BadInput, match="no keyframe"):
        B.import_bag(bags["ros2"], seq, settle_s=30.0, force=True)
    assert sorted(p.name for p in tmp_path.joinpath("train").iterdir()) == ["seq01"]
    assert (seq / "keep.txt").is_file()
    assert B.import_bag(bags["ros2"], seq, settle_s=SETTLE_S, force=True) == 4
    assert not (seq / "keep.txt").exists()
    assert sorted(p.name for p in tmp_path.joinpath("train").iterdir()) == ["seq01"]


@pytest.mark.slow  # about a second (CLI, the whole chain, or many frames): make test runs it, make test-fast does not
def test_cli_import_bag(tmp_path, bags, pile):
    from autograsp.cli import app

    frames, _, _ = pile
    runner = CliRunner()
    out = tmp_path / "test" / "s1"
    r = runner.invoke(app, ["import", "bag", str(bags["ros1"]), "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert len(list((out / "rgb").glob("*.png"))) == len(frames)  # no --settle: every pair
    r = runner.invoke(app, ["import", "bag", str(bags["ros1"]), "--out", str(out), "--settle", "1"])
    assert r.exit_code == 2 and "error:" in r.stderr and "--force" in r.stderr
    r = runner.invoke(
        app,
        [
            "import",
            "bag",
            str(bags["ros1"]),
            "--out",
            str(out),
            "--settle",
            "1",
            "--force",
            "--rgb-topic",
            ROS1_TOPICS["rgb"],
            "--depth-topic",
            ROS1_TOPICS["depth"],
            "--info-topic",
            ROS1_TOPICS["info"],
        ],
    )
    assert r.exit_code == 0, r.output
    assert len(list((out / "rgb").glob("*.png"))) == 4
    assert scan_recordings(tmp_path).skipped == []
    r = runner.invoke(app, ["import", "bag", str(tmp_path / "missing.bag"), "--out", str(tmp_path / "x")])
    assert r.exit_code == 2 and "error:" in r.stderr and "missing.bag" in r.stderr


# ------------------------------------------------------------------------------------------------
# RealSense .bag: unaligned depth registered with the recorded intrinsics and extrinsics


K_DEPTH = np.array([[110.0, 0, 63.5], [0, 110.0, 47.5], [0, 0, 1]])
DEPTH_SIZE = (128, 96)
DEPTH_ORIGIN = (-0.025, 0.004, 0.0)  # depth camera centre in the colour camera's frame, m
DEPTH_UNITS = 0.0001  # 100 um per unit, the "Depth Units" option


def test_realsense_bag_depth_is_registered_to_colour(tmp_path):
    rng = np.random.default_rng(3)
    path = tmp_path / "d435.bag"
    d_true, rgb = render(K_COLOR, (W, H), (0, 0, 0), OBJECTS, with_rgb=True)
    d_raw = render(K_DEPTH, DEPTH_SIZE, DEPTH_ORIGIN, OBJECTS)
    dev, dep, col = "/device_0", "/device_0/sensor_0/Depth_0", "/device_0/sensor_1/Color_0"
    with BagWriter(path, 1) as bw:
        ts = bw.ts
        Tf, V3, Q = (ts.types[f"geometry_msgs/msg/{n}"] for n in ("Transform", "Vector3", "Quaternion"))
        ident = Q(x=0.0, y=0.0, z=0.0, w=1.0)
        bw.write(f"{dev}/sensor_0/option/Depth Units/value", T0_NS, ts.types["std_msgs/msg/Float32"](data=DEPTH_UNITS))
        bw.write(f"{dep}/info/camera_info", T0_NS, _info(ts, 1, T0_NS, K_DEPTH, DEPTH_SIZE))
        bw.write(f"{col}/info/camera_info", T0_NS, _info(ts, 1, T0_NS, K_COLOR, (W, H)))
        # extrinsics to the group's reference stream (depth): T_depth_depth = I, T_depth_color
        bw.write(f"{dep}/tf/0", T0_NS, Tf(translation=V3(x=0.0, y=0.0, z=0.0), rotation=ident))
        bw.write(
            f"{col}/tf/0",
            T0_NS,
            Tf(translation=V3(x=-DEPTH_ORIGIN[0], y=-DEPTH_ORIGIN[1], z=-DEPTH_ORIGIN[2]), rotation=ident),
        )
        for i in range(4):
            tn = T0_NS + i * 33_333_333
            bw.write(f"{col}/image/data", tn, _image(ts, 1, tn, rgb, "rgb8"))
            d = d_raw + rng.normal(0, 0.0005, d_raw.shape)
            raw = np.round(d / DEPTH_UNITS).astype(np.uint16)
            bw.write(f"{dep}/image/data", tn + 1_000_000, _image(ts, 1, tn + 1_000_000, raw, "mono16"))
    s = B.read_bag_streams(path)
    assert s.registered and (s.rgb_topic, s.depth_topic) == (f"{col}/image/data", f"{dep}/image/data")
    assert s.info_topic == f"{col}/info/camera_info" and len(s) == 4
    _, rgb0, d = next(iter(s.frames()))
    assert d.shape == (H, W)
    np.testing.assert_array_equal(rgb0, rgb)
    valid = d > 0
    assert valid.mean() > 0.9
    err = np.abs(d - d_true)
    assert np.mean(err[valid] < 0.003) > 0.97
    on_objects = valid & (d_true < TABLE_Z - 0.01)
    assert on_objects.sum() > 500 and np.mean(err[on_objects] < 0.003) > 0.9
    # the same depth taken as if already aligned would be off on the objects' edges: the test can fail
    naive = B.register_depth_to_color(d_raw, K_DEPTH, K_COLOR, np.eye(4), (W, H))
    assert np.mean(np.abs(naive - d_true)[on_objects] < 0.003) < 0.8
    n = B.import_bag(path, tmp_path / "raw" / "train" / "rs", settle_s=None)
    assert n == 4 and scan_recordings(tmp_path / "raw").skipped == []


def test_compressed_streams_in_an_mcap_ros2_bag(tmp_path, pile):
    """CompressedImage colour (PNG) and compressedDepth (16UC1 PNG behind its 12-byte header), MCAP storage."""
    import cv2
    from rosbags.rosbag2 import StoragePlugin, Writer

    frames, _, _ = pile
    ts = _typestore(2)
    CImg = ts.types["sensor_msgs/msg/CompressedImage"]
    path = tmp_path / "compressed"
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        cons = {
            t: w.add_connection(t, mt, typestore=ts)
            for t, mt in (
                ("/c/image/compressed", CImg.__msgtype__),
                ("/d/image/compressedDepth", CImg.__msgtype__),
                ("/c/camera_info", "sensor_msgs/msg/CameraInfo"),
            )
        }
        w.write(
            cons["/c/camera_info"],
            T0_NS,
            ts.serialize_cdr(_info(ts, 2, T0_NS, K_COLOR, (W, H)), "sensor_msgs/msg/CameraInfo"),
        )
        for t, rgb, d in frames[:3]:
            tn = T0_NS + int(round(t * 1e9))
            png = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))[1]
            dpng = cv2.imencode(".png", np.round(d * 1000).astype(np.uint16))[1]
            for topic, fmt, data in (
                ("/c/image/compressed", "rgb8; png compressed bgr8", png),
                (
                    "/d/image/compressedDepth",
                    "16UC1; compressedDepth png",
                    np.concatenate([np.zeros(12, np.uint8), dpng]),
                ),
            ):
                msg = CImg(header=_header(ts, 2, tn), format=fmt, data=np.asarray(data, np.uint8).ravel())
                w.write(cons[topic], tn, ts.serialize_cdr(msg, CImg.__msgtype__))
    s = B.read_bag_streams(path)
    assert (s.rgb_topic, s.depth_topic, len(s)) == ("/c/image/compressed", "/d/image/compressedDepth", 3)
    for (_, rgb, d), (_, rgbe, de) in zip(s.frames(), frames[:3]):
        np.testing.assert_array_equal(rgb, rgbe)
        np.testing.assert_array_equal(d, np.round(de * 1000).astype(np.float32) * np.float32(0.001))


def test_a_bare_mcap_file_imports_like_its_mcap_bag_folder(tmp_path, pile):
    """ROS 2 records MCAP by default (Iron on): a bag folder (metadata.yaml + .mcap) and, as users pass
    around, its .mcap file alone (rosbags >= 0.11 reads one without metadata.yaml) give the same recording."""
    import filecmp

    frames, _, _ = pile
    folder = tmp_path / "pile_mcap"
    write_pile_bag(folder, 2, frames, ROS2_TOPICS, "32FC1", "bgr8", mcap=True)
    (mcap,) = folder.glob("*.mcap")
    bare = tmp_path / "pile.mcap"
    bare.write_bytes(mcap.read_bytes())
    out = {}
    for name, src in (("folder", folder), ("file", bare)):
        out[name] = tmp_path / name / "train" / "seq01"
        assert B.import_bag(src, out[name], settle_s=SETTLE_S) == 4, name
    files = sorted(p.relative_to(out["folder"]) for p in out["folder"].rglob("*") if p.is_file())
    assert len(files) == 9  # camera.json, 4 RGB, 4 depth
    assert files == sorted(p.relative_to(out["file"]) for p in out["file"].rglob("*") if p.is_file())
    for f in files:
        assert filecmp.cmp(out["folder"] / f, out["file"] / f, shallow=False), f


def test_an_imported_bag_is_labelled_by_the_unchanged_pipeline(tmp_path, bags):
    """import bag -> `autograsp label` with the default params: every removal is one kept pair with grasps
    (boxes and discs: compact objects, kept by the default qa.objects=any)."""
    from typer.testing import CliRunner

    from autograsp.cli import app
    from autograsp.io.tables import read_table

    seq = tmp_path / "raw" / "train" / "seq01"
    B.import_bag(bags["ros1"], seq, settle_s=SETTLE_S)
    res = CliRunner().invoke(
        app, ["label", str(seq), "--out", str(tmp_path / "labels"), "--params", str(tmp_path / "absent.yaml")]
    )
    assert res.exit_code == 0, res.output
    qa = read_table(tmp_path / "labels/qa.parquet")
    grasps = read_table(tmp_path / "labels/grasps.parquet")
    assert len(qa) == 3 and qa["keep"].all(), qa
    assert grasps.groupby("pair_id").size().min() >= 5


# ------------------------------------------------------------------------------------------------
# the package's pure parts (decode, topics, pairing, realsense) on hand-made messages


def _msg(**kw):
    from types import SimpleNamespace

    return SimpleNamespace(**kw)


def test_decode_drops_row_padding_and_reads_big_endian_depth():
    from autograsp.io.bag import decode as D

    rgb = np.arange(2 * 3 * 3, dtype=np.uint8).reshape(2, 3, 3)
    bgr_rows = np.ascontiguousarray(rgb[..., ::-1]).reshape(2, 9)
    padded = np.concatenate([bgr_rows, np.full((2, 7), 255, np.uint8)], axis=1)  # 7 bytes of row padding
    m = _msg(height=2, width=3, step=16, encoding="bgr8", data=padded.ravel())
    np.testing.assert_array_equal(D.decode_color(m, D.IMAGE, "x"), rgb)  # sheared if step were ignored
    mm = np.array([[1000, 2000], [0, 65535]], ">u2")
    d = D.decode_depth(
        _msg(height=2, width=2, step=4, encoding="16UC1", is_bigendian=1, data=np.frombuffer(mm.tobytes(), np.uint8)),
        D.IMAGE,
        "x",
    )
    np.testing.assert_array_equal(d, np.array([[1.0, 2.0], [0.0, 65.535]], np.float32))
    with pytest.raises(BadInput, match="x: image of 3x2 with step 8 has 18 bytes"):
        D.decode_color(_msg(height=2, width=3, step=8, encoding="rgb8", data=np.zeros(18, np.uint8)), D.IMAGE, "x")
    with pytest.raises(BadInput, match="x: depth encoding 'mono16' not supported"):
        D.decode_depth(_msg(height=1, width=1, step=2, encoding="mono16", is_bigendian=0, data=[0, 0]), D.IMAGE, "x")


def test_topics_are_found_from_the_topic_table_alone():
    from autograsp.io.bag import topics as TP

    IMG, INFO = "sensor_msgs/msg/Image", "sensor_msgs/msg/CameraInfo"
    table = {
        "/cam/color/image_raw": IMG,
        "/cam/infra1/image_raw": IMG,
        "/cam/aligned_depth_to_color/image_raw": IMG,
        "/cam/depth/image_rect_raw": IMG,
        "/cam/color/camera_info": INFO,
        "/cam/depth/camera_info": INFO,
    }
    enc = {
        "/cam/color/image_raw": "rgb8",
        "/cam/infra1/image_raw": "mono8",
        "/cam/aligned_depth_to_color/image_raw": "16UC1",
        "/cam/depth/image_rect_raw": "16UC1",
    }
    first = lambda t: (IMG, _msg(encoding=enc[t]))  # noqa: E731
    assert TP.image_topics("b", table, first) == ("/cam/color/image_raw", "/cam/aligned_depth_to_color/image_raw")
    assert TP.info_topic_for("b", table, "/cam/color/image_raw") == "/cam/color/camera_info"
    with pytest.raises(BadInput, match=r"b: several depth image topics \(/a, /b\); pass --depth-topic"):
        TP.choose_topic("b", "depth image", ["/b", "/a"], TP.DEPTH_PREFER, "--depth-topic")
    with pytest.raises(BadInput, match="--info-topic /cam/color/image_raw carries sensor_msgs/msg/Image"):
        TP.info_topic_for("b", table, "/cam/color/image_raw", "/cam/color/image_raw")
    with pytest.raises(BadInput, match="b: --rgb-topic /x is not in the bag"):
        TP.check_given("b", table, rgb_topic="/x")


def test_frame_times_use_one_clock_for_both_streams():
    from autograsp.io.bag.pairing import frame_times

    hdr = [(np.array([10, 20]), np.array([1, 2])), (np.array([11, 21]), np.array([3, 4]))]
    assert [t.tolist() for t in frame_times(hdr)] == [[10, 20], [11, 21]]
    hdr[1] = (np.array([11, 0]), np.array([3, 4]))  # one unset stamp: record times
    assert [t.tolist() for t in frame_times(hdr)] == [[1, 2], [3, 4]]


def test_quaternion_matrix_normalises_and_refuses_zero():
    R = B.quaternion_matrix(0.0, 0.0, 2.0, 2.0)  # 90 degrees about z, not unit
    np.testing.assert_allclose(R, [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)
    with pytest.raises(ValueError, match="quaternion"):
        B.quaternion_matrix(0.0, 0.0, 0.0, 0.0)


def test_imported_folder_is_readable_by_others(tmp_path, bags):
    # a bag import used to leave the sequence folder as tempfile.mkdtemp made it: 0o700
    import stat

    seq = tmp_path / "raw" / "train" / "seq01"
    B.import_bag(bags["ros2"], seq, settle_s=SETTLE_S)
    assert stat.S_IMODE(seq.stat().st_mode) == 0o755
