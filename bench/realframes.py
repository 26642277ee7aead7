"""Real RGB-D frames never trained on: a detector's grasps, and a detector-free baseline's, judged by object masks.

The sets (``../shared/realdata``; the bench says so and exits 0 where they are absent):

- ``arc-bin``: ``arc-bin-pairs``, two cameras over one picking bin of household objects (640x480, depth in
  0.1 mm). An object pixel is one at least 1 cm nearer than the same camera's empty-bin frame; the empty bins
  are rows too (every grasp there is a false one).
- ``gqcnn-primesense``: ``gqcnn-clutter/primesense``, five overhead structured-light frames of a table top
  (640x480, float metres, every pixel read); the set's object masks.
- ``gqcnn-phoxi``: ``gqcnn-clutter/phoxi``, five structured-light scans of a heaped bin (516x386 depth, 0 = no
  reading; the colour at twice that size, resized to register it); the set's object masks.

Per frame and method (``detector``: the model with its own inference settings, ``inference.key=value``
overrides laid over them, whole frame, the bench's threshold; ``baseline``: grasps across the shorter extent of
each blob standing above the fitted support, :func:`autograsp.trials.policies.blob_grasps`):
``grasps`` (at most 10), ``on object`` (the share of them whose centre lies on an object mask), ``in stroke``
(the share whose opening, by ``grasp3d`` in metres, is within ``trials.gripper.max_opening_m``), ``ms`` (the
median of 3 whole calls). Then one summary line per set and method: ``SET METHOD frames=<n> worst_grasps=<n>
worst_on_object=<r> worst_in_stroke=<r> frames_meeting=<k>`` (meeting: >= 5 grasps, >= 0.85 on an object,
>= 0.9 in the stroke). Keep one set out of a choice made on another and read them apart.

Usage: python bench/realframes.py [MODEL: a .pt/.onnx file or a DVC experiment's name; default models/final.pt,
the baseline alone where there is none] [THRESHOLD, default the model's] [inference.key=value ...]
[--sets arc-bin,gqcnn-primesense,gqcnn-phoxi] [--figure out.png: every frame, objects green, detector grasps red,
baseline blue]
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "tools"))

from autograsp.core import rect as R  # noqa: E402
from autograsp.config import load_params  # noqa: E402
from autograsp.scene.grasp3d import grasp_3d  # noqa: E402
from autograsp.io.camera import Camera  # noqa: E402
from autograsp.trials.policies import blob_grasps  # noqa: E402

REAL = ROOT.parent / "shared" / "realdata"
ARC_SCALE_M = 1e-4  # arc-bin-pairs' README: value / 10000 = metres
OBJECT_ABOVE_M = 0.01
GOAL = dict(grasps=5, on_object=0.85, in_stroke=0.9)  # issue 47's bar, per frame
SETS = ("arc-bin", "gqcnn-primesense", "gqcnn-phoxi")


def _rgb(path: Path) -> np.ndarray:
    return cv2.cvtColor(cv2.imread(str(path)), cv2.COLOR_BGR2RGB)


def arc_frames():
    """(name, rgb, depth_m, camera, object mask) of arc-bin-pairs: both bins with objects, then both empty."""
    d = REAL / "arc-bin-pairs"
    out, empty = [], []
    for n in (0, 1):
        K = np.loadtxt(d / f"camera-{n}.intrinsics.txt")
        rgb, bg_rgb = _rgb(d / f"input-{n}.color.png"), _rgb(d / f"background-{n}.color.png")
        depth, bg = (
            cv2.imread(str(d / f"{k}-{n}.depth.png"), cv2.IMREAD_UNCHANGED).astype(np.float32) * ARC_SCALE_M
            for k in ("input", "background")
        )
        H, W = depth.shape
        cam = Camera(W, H, float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2]), ARC_SCALE_M)
        m = ((depth > 0) & (bg > 0) & (bg - depth >= OBJECT_ABOVE_M)).astype(np.uint8)
        obj = cv2.morphologyEx(m, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8)) > 0
        out.append((f"input-{n}", rgb, depth, cam, obj))
        empty.append((f"background-{n} (empty)", bg_rgb, bg, cam, np.zeros_like(obj)))
    return out + empty


def gqcnn_frames(sensor: str):
    """(name, rgb, depth_m, camera, object mask) of the five gqcnn-clutter frames of ``sensor``."""
    d = REAL / "gqcnn-clutter" / sensor
    intr = json.loads((d / f"{sensor}.intr").read_text())
    cam = Camera(
        int(intr["_width"]),
        int(intr["_height"]),
        float(intr["_fx"]),
        float(intr["_fy"]),
        float(intr["_cx"]),
        float(intr["_cy"]),
        0.001,
    )
    out = []
    for n in range(5):
        depth = np.load(d / f"depth_{n}.npy")[..., 0].astype(np.float32)
        rgb = _rgb(d / f"color_{n}.png")
        if rgb.shape[:2] != depth.shape:  # phoxi: the colour at twice the depth's size, the same view
            rgb = cv2.resize(rgb, (depth.shape[1], depth.shape[0]), interpolation=cv2.INTER_AREA)
        obj = cv2.imread(str(d / f"segmask_{n}.png"), cv2.IMREAD_GRAYSCALE) > 0
        out.append((f"{sensor}-{n}", rgb, depth, cam, obj))
    return out


def load_set(name: str):
    return arc_frames() if name == "arc-bin" else gqcnn_frames(name.split("-", 1)[1])


def judge(grasps: np.ndarray, depth: np.ndarray, cam: Camera, obj: np.ndarray, stroke_m: float):
    """(share of the grasps' centres on the mask, share whose metric opening is within the stroke)."""
    if not len(grasps):
        return 0.0, 0.0
    H, W = obj.shape
    on = [bool(obj[min(H - 1, max(0, int(round(g[1])))), min(W - 1, max(0, int(round(g[0]))))]) for g in grasps]
    g3 = [grasp_3d(np.asarray(g[:5], float), depth, cam) for g in grasps]
    ok = [g is not None and g["opening_m"] <= stroke_m for g in g3]
    return float(np.mean(on)), float(np.mean(ok))


def timed(call):
    """(the call's result, the median ms of 3 more calls)."""
    out = call()
    ms = []
    for _ in range(3):
        t = time.perf_counter()
        call()
        ms.append(1e3 * (time.perf_counter() - t))
    return out, float(np.median(ms))


def draw(rgb, obj, rects_by_colour) -> np.ndarray:
    im = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)
    im[obj] = (0.6 * im[obj] + 0.4 * np.array([0, 160, 0])).astype(np.uint8)
    for colour, rects in rects_by_colour:
        for c in R.to_corners(np.asarray(rects, float).reshape(-1, 5)):
            cv2.polylines(im, [np.round(c).astype(np.int32).reshape(-1, 1, 2)], True, colour, 2)
    return cv2.resize(im, (int(im.shape[1] * 240 / im.shape[0]), 240), interpolation=cv2.INTER_AREA)


def load_detector(argv, p, overrides):
    """The detector to bench (None: the baseline alone) and the threshold."""
    from reevaluate import model_path, run_settings

    from autograsp.model.predict import Detector

    model = Path(argv[0]) if argv else ROOT / "models" / "final.pt"
    if not model.is_file() and not argv:
        print(f"no {model.relative_to(ROOT)}: the baseline alone (run `dvc repro`, or name a model or an experiment)")
        return None, None
    det = Detector.load(model if model.is_file() else model_path(argv[0]))
    det.settings = run_settings(det, p, overrides).overridden(view="frame", top_k=10)
    thr = float(argv[1]) if len(argv) > 1 else det.settings.score_threshold
    s = det.settings
    print(
        f"detector {model}: threshold {thr:g}; workspace {s.workspace}, covered end {s.covered_end}, view scales "
        f"{list(s.view_scales)}"
    )
    return det, thr


def bench_set(name, det, thr, p, fig_panels) -> list[str]:
    """The table of one set; returns its summary lines."""
    stroke, jaw = p.trials.gripper.max_opening_m, p.trials.gripper.finger_width_m
    methods = (["detector"] if det is not None else []) + ["baseline"]
    rows = {m: [] for m in methods}
    print(f"\n{name}\n| frame | method | object px | grasps | on object | in stroke | ms | why empty |")
    print("|---|---|---|---|---|---|---|---|")
    for fname, rgb, depth, cam, obj in load_set(name):
        drawn = []
        for m in methods:
            if m == "detector":
                (got, info), ms = timed(lambda: det.predict_with_info(rgb, depth, cam, score_threshold=thr))
                g = np.array([[x[c] for c in R.COLUMNS] for x in got], float).reshape(-1, 5)
                why = info.get("why", "")
            else:
                g, ms = timed(lambda: blob_grasps(depth, cam, jaw))
                why = "" if len(g) else "no blob above the support"
            on, ok = judge(g, depth, cam, obj, stroke)
            print(f"| {fname} | {m} | {int(obj.sum())} | {len(g)} | {on:.2f} | {ok:.2f} | {ms:.0f} | {why} |")
            if obj.any():
                rows[m].append((len(g), on, ok))
            drawn.append(((0, 0, 255) if m == "detector" else (255, 120, 0), g))
        if fig_panels is not None:
            fig_panels.append(draw(rgb, obj, drawn))
    lines = []
    for m, r in rows.items():
        if not r:
            continue
        n, on, ok = (np.array(v) for v in zip(*r))
        meet = int(np.sum((n >= GOAL["grasps"]) & (on >= GOAL["on_object"]) & (ok >= GOAL["in_stroke"])))
        lines.append(
            f"{name} {m} frames={len(r)} worst_grasps={n.min()} worst_on_object={on.min():.2f} "
            f"worst_in_stroke={ok.min():.2f} frames_meeting={meet}"
        )
    return lines


def main(argv: list[str]) -> int:
    fig = sets = None
    if "--figure" in argv:
        i = argv.index("--figure")
        fig, argv = argv[i + 1], argv[:i] + argv[i + 2 :]
    if "--sets" in argv:
        i = argv.index("--sets")
        sets, argv = argv[i + 1].split(","), argv[:i] + argv[i + 2 :]
    overrides = [a for a in argv if "=" in a]
    argv = [a for a in argv if "=" not in a]
    if not REAL.is_dir():
        print(f"skipped: {REAL} is absent (the real recordings stay in ../shared)")
        return 0
    p = load_params(ROOT / "params.yaml", overrides)
    det, thr = load_detector(argv, p, overrides)
    panels = [] if fig else None
    summary = []
    for name in sets or SETS:
        summary += bench_set(name, det, thr, p, panels)
    print()
    print("\n".join(summary))
    if fig and panels:
        rows = [
            np.hstack(panels[i : i + 4])
            if len(panels[i : i + 4]) == 4
            else np.hstack(
                panels[i : i + 4] + [np.zeros((240, panels[0].shape[1] * (4 - len(panels[i : i + 4])), 3), np.uint8)]
            )
            for i in range(0, len(panels), 4)
        ]
        width = max(r.shape[1] for r in rows)
        rows = [np.pad(r, ((0, 0), (0, width - r.shape[1]), (0, 0))) for r in rows]
        cv2.imwrite(fig, np.vstack(rows))
        print(f"wrote {fig}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
