"""Noise estimate from a pair and the noise-adaptive change detector (label/noise.py)."""

import cv2
import numpy as np
import pytest

from autograsp.config import D435Params, Normalised8Params, ToFParams
from autograsp.io.depthcodec import decode_depth, encode_depth
from autograsp.label.noise import depth_change_adaptive, depth_quantum, estimate_noise, estimate_pair_noise
from autograsp.sim.sensor import NoiseModel, apply_d435, apply_noise, apply_tof, d435_sigma

H, W, FX = 480, 640, 615.0


def true_sigma(z):
    return 0.0005 + 0.002 * z**2  # 1 mm at 0.5 m, 5 mm at 1.5 m


def ramp(h=H, w=W, z0=0.5, z1=1.5):
    return np.repeat(np.linspace(z0, z1, h)[:, None], w, 1)


def noisy_pair(rng, quantum=0.001, changed=None):
    z = ramp()
    frames = []
    for _ in range(2):
        f = z + rng.standard_normal(z.shape) * true_sigma(z)
        frames.append(np.round(f / quantum) * quantum)
    b, a = frames
    if changed is not None:  # the removed object: a big depth change over a region
        a[changed] = b[changed] + 0.05
    # outliers: flying pixels and holes
    out = rng.random(z.shape) < 0.01
    a[out] = rng.uniform(0.4, 1.6, out.sum())
    a[rng.random(z.shape) < 0.02] = 0
    return b, a


def test_estimate_recovers_sigma_curve_and_quantum():
    rng = np.random.default_rng(1)
    box = np.zeros((H, W), bool)
    box[100:250, 200:330] = True  # 6 % of the frame changed
    b, a = noisy_pair(rng, changed=box)
    est = estimate_pair_noise(b, a, k=4)
    assert est.quantum_m == pytest.approx(0.001, rel=0.2)
    assert len(est.bins_z) >= 15
    np.testing.assert_allclose(est.sigma_z, true_sigma(est.bins_z), rtol=0.2)
    zs = np.array([0.6, 1.0, 1.4])
    np.testing.assert_allclose(est.sigma(zs), true_sigma(zs), rtol=0.2)
    s0, s2 = est.fit_quadratic()
    assert s0 == pytest.approx(0.0005, abs=0.0003) and s2 == pytest.approx(0.002, rel=0.2)
    # without the robust statistics the changed box and the outliers would inflate the estimate
    naive = np.std((a - b)[(a > 0) & (b > 0)]) / np.sqrt(2)
    assert naive > 3 * true_sigma(1.5)


def test_quantum_of_8bit_depth_and_of_continuous_depth():
    rng = np.random.default_rng(2)
    z = ramp(z0=0.85, z1=1.15) + rng.standard_normal((H, W)) * 0.003
    enc = {"depth_encoding": "linear8", "depth_min_m": 0.5, "depth_max_m": 1.8}
    q8 = decode_depth(encode_depth(z, enc), enc)
    assert depth_quantum(q8) == pytest.approx(1.3 / 255, rel=0.2)
    assert depth_quantum(z) < 1e-5  # float depth: no quantum to speak of
    assert depth_quantum(np.zeros((4, 4))) == 0.0


def test_one_step_flicker_of_8bit_depth_is_not_a_change():
    # the real recordings: 5 mm steps, noise below a step, values flicker by one step
    rng = np.random.default_rng(3)
    z = ramp(z0=0.85, z1=1.15)
    enc = {"depth_encoding": "linear8", "depth_min_m": 0.5, "depth_max_m": 1.8}
    b, a = (decode_depth(encode_depth(z + rng.standard_normal(z.shape) * 0.0015, enc), enc) for _ in range(2))
    flicker = np.abs(a - b) > 0.004
    assert flicker.mean() > 0.1  # the frames do flicker by one step on many pixels
    ch = depth_change_adaptive(b, a, k=4)
    assert ch.grew.mean() + ch.shrank.mean() < 1e-3


def test_estimate_rejects_too_few_pixels():
    with pytest.raises(ValueError, match="static pixels"):
        estimate_noise(np.zeros((10, 10)), np.zeros((10, 10)))


# --- the detector on each simulated sensor -------------------------------------------------------------


def box_scene(rng):
    """A tilted textured table 0.85-1.10 m away with three boxes 6 cm tall; the middle one is removed."""
    v = np.arange(H)[:, None] * np.ones((1, W))
    table = 0.85 + 0.25 * v / H
    boxes = [(60, 80, 180, 160), (250, 150, 350, 260), (420, 300, 560, 380)]  # x0, y0, x1, y1
    tex = cv2.GaussianBlur(rng.random((H, W)).astype(np.float32), (0, 0), 2)
    tex = (tex - tex.mean()) / tex.std()
    albedo = np.clip(0.55 + 0.12 * tex, 0.05, 1)
    frames = []
    for present in (boxes, [boxes[0], boxes[2]]):
        z = table.copy()
        al = albedo.copy()
        for x0, y0, x1, y1 in present:
            z[y0:y1, x0:x1] -= 0.06
            al[y0:y1, x0:x1] = np.clip(0.3 + 0.08 * tex[y0:y1, x0:x1], 0.05, 1)
        rgb = np.clip(al[..., None] * np.array([230, 200, 170]), 0, 255).astype(np.uint8)
        frames.append((z.astype(np.float32), rgb))
    truth = np.zeros((H, W), bool)
    x0, y0, x1, y1 = boxes[1]
    truth[y0:y1, x0:x1] = True
    return frames, truth


def sense(profile, z, rgb, rng):
    if profile == "ideal":
        return np.round(apply_noise(z, NoiseModel(), rng) / 0.001) * 0.001
    if profile == "tof":
        return np.round(apply_tof(z, rgb, ToFParams(), rng) / 0.001) * 0.001
    d = apply_d435(z, rgb, FX, D435Params(), rng)
    if profile == "normalised8":
        p = Normalised8Params()
        enc = {"depth_encoding": "linear8", "depth_min_m": p.depth_min_m, "depth_max_m": p.depth_max_m}
        return decode_depth(encode_depth(d, enc), enc)
    return np.round(d / 0.001) * 0.001  # 1 mm units of the uint16 PNG


def iou(a, b):
    return (a & b).sum() / (a | b).sum()


def refined(mask):
    """The pipeline's kind of clean-up: closing, opening, the largest component."""
    ell = lambda k: cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))  # noqa: E731
    m = cv2.morphologyEx(mask.astype(np.uint8), cv2.MORPH_CLOSE, ell(7))
    m = cv2.morphologyEx(m, cv2.MORPH_OPEN, ell(5))
    n, lab, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
    if n < 2:
        return np.zeros(mask.shape, bool)
    return lab == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))


@pytest.mark.parametrize("profile", ["d435", "tof", "normalised8", "ideal"])
def test_adaptive_detector_finds_the_removed_box_on_each_sensor(profile):
    rng = np.random.default_rng(10)
    ((zb, rgb_b), (za, rgb_a)), truth = box_scene(rng)
    before = sense(profile, zb, rgb_b, np.random.default_rng(11))
    after = sense(profile, za, rgb_a, np.random.default_rng(12))
    ch = depth_change_adaptive(before, after, k=4)
    assert iou(refined(ch.grew), truth) >= 0.9
    # little change away from the box: the threshold follows the sensor's noise
    away = ~cv2.dilate(truth.astype(np.uint8), np.ones((9, 9), np.uint8)).astype(bool)
    assert (ch.grew | ch.shrank)[away].mean() < 0.01


def test_d435_noise_estimate_matches_the_model():
    rng = np.random.default_rng(4)
    z = ramp(z0=0.6, z1=1.4).astype(np.float32)
    rgb = np.clip(rng.normal(140, 30, (H, W, 3)), 0, 255).astype(np.uint8)  # textured: no low-texture holes
    b, a = (np.round(apply_d435(z, rgb, FX, D435Params(), np.random.default_rng(s)) / 0.001) * 0.001 for s in (5, 6))
    est = estimate_noise(b, a)
    np.testing.assert_allclose(est.sigma_z, d435_sigma(est.bins_z, FX, D435Params()), rtol=0.2)
    assert est.quantum_m == pytest.approx(0.001, rel=0.2)


def test_a_removed_object_alone_in_its_depth_bin_is_still_found():
    # a board leaning on a table 1.125 m away, 4 to 12 cm above it: its pixels are all the readings of
    # their depth bin, whose robust spread (the board's slope) would pass for noise in that bin alone
    rng = np.random.default_rng(7)
    table = np.full((H, W), 1.125)
    truth = np.zeros((H, W), bool)
    truth[150:300, 200:460] = True
    height = np.where(truth, 0.04 + 0.08 * (np.arange(W)[None, :] - 200) / 260, 0)
    b, a = (
        np.round((f + rng.standard_normal(f.shape) * true_sigma(f)) / 0.001) * 0.001 for f in (table - height, table)
    )
    one_pass = estimate_noise(b, a)
    assert one_pass.sigma(1.08) > 3 * true_sigma(1.08)  # the trap
    ch = depth_change_adaptive(b, a, k=4)
    assert iou(ch.grew, truth) > 0.95


# --- one estimator, no import circle ------------------------------------------------------------------


def _module_imports() -> dict[str, set[str]]:
    """autograsp module -> the autograsp modules it imports anywhere in its text (inside functions too)."""
    import ast
    from pathlib import Path

    src = Path(__file__).resolve().parents[1] / "src"
    mods = {
        ".".join(f.relative_to(src).with_suffix("").parts).removesuffix(".__init__"): f
        for f in (src / "autograsp").rglob("*.py")
    }
    graph = {}
    for name, f in mods.items():
        deps = set()
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.Import):
                deps |= {a.name for a in node.names if a.name in mods}
            elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                subs = {f"{node.module}.{a.name}" for a in node.names} & mods.keys()
                deps |= subs or ({node.module} & mods.keys())
        graph[name] = deps - {name}
    return graph


def _circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The import circles of ``graph``: its strongly connected components of more than one module."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    names = sorted(set(graph) | {b for bs in graph.values() for b in bs})
    ix = {n: i for i, n in enumerate(names)}
    edges = [(ix[a], ix[b]) for a, bs in graph.items() for b in bs]
    rows, cols = zip(*edges) if edges else ((), ())
    adj = coo_matrix((np.ones(len(edges)), (rows, cols)), shape=(len(names),) * 2)
    _, comp = connected_components(adj, directed=True, connection="strong")
    groups = [[n for n in names if comp[ix[n]] == c] for c in set(comp.tolist())]
    return sorted(g for g in groups if len(g) > 1)


def test_the_circle_finder_finds_one():
    assert _circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_import_circle_in_the_labeller_and_io():
    # label/diff.py imported label/noise.py (adaptive) and label/noise.py label/diff.py (Change)
    graph = _module_imports()
    assert "autograsp.label.noise" in graph["autograsp.label.diff"]
    sub = {
        m: {d for d in ds if d.startswith(("autograsp.label.", "autograsp.io."))}
        for m, ds in graph.items()
        if m.startswith(("autograsp.label.", "autograsp.io."))
    }
    assert _circles(sub) == []


def test_keyframes_and_the_labeller_share_the_noise_estimator():
    from autograsp.io import depthnoise, keyframes
    from autograsp.label import noise

    assert noise.estimate_noise is depthnoise.estimate_noise and noise.NoiseEstimate is depthnoise.NoiseEstimate
    assert keyframes.noise_scale_z2 is depthnoise.noise_scale_z2
    # the keyframe scale is exactly the formula it had: 1.4826 * median(|a - b| / z^2) / sqrt(2), z the nearer
    rng = np.random.default_rng(3)
    a = ramp(60, 80) + rng.standard_normal((60, 80)) * 0.002
    b = ramp(60, 80) + rng.standard_normal((60, 80)) * 0.002
    a[0, :5] = 0
    b[1, :5] = np.nan
    v = (a > 0) & (b > 0) & np.isfinite(a) & np.isfinite(b)
    z = np.minimum(a[v], b[v])
    assert depthnoise.noise_scale_z2(a, b) == float(1.4826 * np.median(np.abs(a[v] - b[v]) / (z * z)) / np.sqrt(2.0))
    assert depthnoise.noise_scale_z2(np.zeros((4, 4)), a[:4, :4]) is None
