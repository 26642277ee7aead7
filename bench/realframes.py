"""Zero-shot on real frames: a detector trained only on simulation, run on real RGB-D frames it never saw.

For each frame of ``../shared/realdata/arc-bin-pairs`` with objects (``input-N``: a picking bin filled with
household objects, 640x480, depth in 0.1 mm): the detector's grasps over the whole frame at its trained
metric scale (``view: frame``), and, judged without labels:

- ``grasps``: how many it returns (score >= the threshold, at most ``top_k``);
- ``on_object``: the share of its top-10 centres on an object, an object pixel being at least 1 cm nearer
  the camera than the same camera's empty-bin frame (``background-N``): the recording's own support, bin
  walls included, rather than a fitted plane that the bin's walls would break;
- ``on_object_rgbd``: the same share with an object pixel also where the colour changed from the empty bin
  (:func:`colour_mask`): a dark or shiny object (a blue torch) or a transparent one gives the depth camera no
  reading, so the depth rule alone calls a grasp on it off any object;
- ``stroke_ok``: the share of those grasps whose opening (``grasp3d``, metres) is within the gripper's
  stroke (``trials.gripper.max_opening_m``).

The detector runs with its own inference settings (the model file's ``inference`` block; params.yaml's for
a file without one) over the whole frame, with any ``inference.key=value`` overrides laid over them (e.g.
``inference.covered_end=support``, ``inference.covered_rise_m=0``, ``inference.workspace=support``,
``inference.view_scales=[0.6,1]``); the threshold and top 10 are the bench's.

Usage: python bench/realframes.py [model: a .pt or .onnx file, or a DVC experiment's name (its models/final.pt);
default models/final.pt] [score threshold, default 0.3] [block.key=value ...] [--figure out.png: the frames
side by side, objects green, grasps red, with workspace support the workspace's outline blue]
[--scale-sweep 1,0.7,0.5,0.35: first a table of each view scale alone (grasps, shares, best score per frame), to see
at which multiples of the trained scale the detector finds these objects]. Prints a table
(``predict ms``: the median of 3 whole ``predict_with_info`` calls on the frame, torch threads as is); its last line ``worst grasps=<n> worst on_object=<r>
worst stroke_ok=<r> worst on_object_rgbd=<r>`` (over the frames with objects; the rows ``background-N`` are the same
cameras' empty bin, where every grasp is a false one). Without ../shared/realdata it says so and exits 0.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from autograsp.config import load_params  # noqa: E402
from autograsp.grasp3d import grasp_3d  # noqa: E402
from autograsp.io.camera import Camera  # noqa: E402
from autograsp.model.predict import Detector  # noqa: E402
from autograsp.workspace import support_footprint  # noqa: E402

DATA = ROOT.parent / "shared" / "realdata" / "arc-bin-pairs"
DEPTH_SCALE_M = 1e-4  # the set's README: value / 10000 = metres
OBJECT_ABOVE_M = 0.01
COLOUR_DELTA_E = 25.0  # CIELAB distance (after a 5x5 Gaussian) from the empty bin's colour that marks an object


def read_rgbd(kind: str, n: int):
    """(rgb, depth_m) of ``{kind}-{n}`` (kind ``input``: the bin with objects; ``background``: the empty bin)."""
    rgb = cv2.cvtColor(cv2.imread(str(DATA / f"{kind}-{n}.color.png")), cv2.COLOR_BGR2RGB)
    depth = cv2.imread(str(DATA / f"{kind}-{n}.depth.png"), cv2.IMREAD_UNCHANGED).astype(np.float32) * DEPTH_SCALE_M
    return rgb, depth


def read_camera(n: int, shape: tuple[int, int]) -> Camera:
    """Camera ``n`` for its (H, W) frames: intrinsics from ``camera-N.intrinsics.txt`` (px), the set's depth unit."""
    K = np.loadtxt(DATA / f"camera-{n}.intrinsics.txt")
    H, W = shape
    return Camera(W, H, float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2]), DEPTH_SCALE_M)


def object_mask(depth: np.ndarray, bg: np.ndarray) -> np.ndarray:
    """Pixels at least ``OBJECT_ABOVE_M`` nearer than the empty bin (both read), slightly opened."""
    m = ((depth > 0) & (bg > 0) & (bg - depth >= OBJECT_ABOVE_M)).astype(np.uint8)
    return cv2.morphologyEx(m, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8)) > 0


def colour_mask(rgb: np.ndarray, bg_rgb: np.ndarray) -> np.ndarray:
    """Pixels whose colour (``rgb``, (H, W, 3) uint8) differs from the empty bin's (``bg_rgb``, same camera) by more
    than ``COLOUR_DELTA_E`` in CIELAB, both blurred 5x5, opened 5x5: the objects whether the depth camera read them
    or not (the bin and the camera do not move between the two frames)."""
    lab = [cv2.cvtColor(cv2.GaussianBlur(im, (5, 5), 0), cv2.COLOR_RGB2LAB).astype(np.float32) for im in (rgb, bg_rgb)]
    m = (np.linalg.norm(lab[0] - lab[1], axis=2) > COLOUR_DELTA_E).astype(np.uint8)
    return cv2.morphologyEx(m, cv2.MORPH_OPEN, np.ones((5, 5), np.uint8)) > 0


def main(argv: list[str]) -> int:
    fig = None
    if "--figure" in argv:
        i = argv.index("--figure")
        fig = argv[i + 1]
        argv = argv[:i] + argv[i + 2:]
    sweep = None
    if "--scale-sweep" in argv:
        i = argv.index("--scale-sweep")
        sweep = [float(v) for v in argv[i + 1].split(",")]
        argv = argv[:i] + argv[i + 2:]
    overrides = [a for a in argv if "=" in a]
    argv = [a for a in argv if "=" not in a]
    model = Path(argv[0]) if argv else ROOT / "models" / "final.pt"
    sys.path.insert(0, str(ROOT / "tools"))
    from reevaluate import model_path, run_settings

    if not model.is_file() and not argv:
        print(f"skipped: no {model.relative_to(ROOT)} (run `dvc repro`, or name a model file or an experiment)")
        return 0
    if not model.is_file():  # a DVC experiment or git revision: its models/final.pt from the DVC cache
        model = model_path(argv[0])
    thr = float(argv[1]) if len(argv) > 1 else 0.3
    if not DATA.is_dir():
        print(f"skipped: {DATA} is absent (the real recordings stay in ../shared)")
        return 0
    p = load_params(ROOT / "params.yaml", overrides)
    stroke = p.trials.gripper.max_opening_m
    det = Detector.load(model)
    det.settings = ev = run_settings(det, p, overrides).overridden(view="frame")
    print(f"model {model}, score >= {thr}, whole frame at the trained metric scale; objects = >= 1 cm nearer than "
          f"the empty bin; stroke {stroke * 1000:.0f} mm; ridge scan: rise {ev.covered_rise_m} m, end {ev.covered_end}; "
          f"workspace {ev.workspace}; view scales {list(ev.view_scales)}, lead scale {ev.lead_scale:g}")
    frames, empty = [], []  # per camera: (rgb, depth_m, Camera, object mask, object mask by depth or colour)
    for n in (0, 1):
        (rgb, depth), (bg_rgb, bg) = read_rgbd("input", n), read_rgbd("background", n)
        obj = object_mask(depth, bg)
        frames.append((rgb, depth, read_camera(n, depth.shape), obj, obj | colour_mask(rgb, bg_rgb)))
        empty.append((bg_rgb, bg))

    def run(n, scales, rgbd=None):  # camera n's frame with objects, or another frame of it (rgb, depth_m)
        rgb, depth = rgbd or frames[n][:2]
        cam = frames[n][2]
        return det.predict_with_info(rgb, depth, cam, score_threshold=thr, top_k=10, view_scales=scales)

    def share(mask, grasps):
        on = [bool(mask[int(round(g["y"])), int(round(g["x"]))]) for g in grasps]
        return float(np.mean(on)) if on else 0.0

    if sweep:
        print("| view scale alone | frame | grasps | top-10 on an object | depth or colour | best score |")
        print("|---|---|---|---|---|---|")
        for s in sweep:
            for n in (0, 1):
                grasps, info = run(n, [s])
                best = info.get("best_score")
                print(f"| {s:g} | input-{n} | {len(grasps)} | {share(frames[n][3], grasps):.2f} | "
                      f"{share(frames[n][4], grasps):.2f} | {best if best is None else round(best, 3)} |")
        print()
    print("| frame | object px | grasps | top-10 on an object | on an object, depth or colour | first on an object "
          "| opening within the stroke | best score | predict ms | why empty |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    worst = [np.inf, np.inf, np.inf, np.inf]
    panels = []
    for n in (0, 1):
        rgb, depth, cam, obj, obj_rgbd = frames[n]
        call = lambda: run(n, ev.view_scales)  # noqa: E731
        grasps, info = call()
        ms = []
        for _ in range(3):  # the whole call a robot makes on the frame: the plane, the views, the scan, the NMS
            t = time.perf_counter()
            call()
            ms.append(1e3 * (time.perf_counter() - t))
        g3 = [grasp_3d(np.array([g["x"], g["y"], g["theta"], g["w"], g["h"]]), depth, cam) for g in grasps]
        ok = [bool(g is not None and g["opening_m"] <= stroke) for g in g3]
        r_on, r_rgbd = share(obj, grasps), share(obj_rgbd, grasps)
        r_ok = float(np.mean(ok)) if ok else 0.0
        worst = [min(worst[0], len(grasps)), min(worst[1], r_on), min(worst[2], r_ok), min(worst[3], r_rgbd)]
        best = info.get("best_score")
        first = ("yes" if share(obj, grasps[:1]) else "no") if grasps else "-"
        print(f"| input-{n} | {int(obj.sum())} | {len(grasps)} | {r_on:.2f} | {r_rgbd:.2f} | {first} | {r_ok:.2f} | "
              f"{best if best is None else round(best, 3)} | {np.median(ms):.0f} | {info.get('why', '')} |")
        if fig:
            from autograsp import rect as R

            im = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)
            im[obj] = (0.6 * im[obj] + 0.4 * np.array([0, 160, 0])).astype(np.uint8)
            if ev.workspace == "support":  # the workspace's outline: where grasps were sought
                fp = support_footprint(depth, cam.fx, cam.fy, cam.cx, cam.cy)
                if fp is not None:
                    cnts, _ = cv2.findContours(fp.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
                    cv2.drawContours(im, cnts, -1, (255, 160, 0), 1)
            for g in grasps:
                pts = R.to_corners(np.array([[g["x"], g["y"], g["theta"], g["w"], g["h"]]]))[0]
                cv2.polylines(im, [np.round(pts).astype(np.int32).reshape(-1, 1, 2)], True, (0, 0, 255), 2)
            panels.append(im)
    for n in (0, 1):  # the empty bin, same camera: whatever is returned there lies on no object
        grasps, info = run(n, ev.view_scales, empty[n])
        best = info.get("best_score")
        print(f"| background-{n} (empty) | 0 | {len(grasps)} | - | - | - | - | {best if best is None else round(best, 3)} "
              f"| - | {info.get('why', '')} |")
    if fig and panels:
        cv2.imwrite(fig, np.hstack(panels))
    print(f"worst grasps={worst[0]} worst on_object={worst[1]:.2f} worst stroke_ok={worst[2]:.2f} "
          f"worst on_object_rgbd={worst[3]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
