"""Real-like tabletop removal recordings of household things (issue 45), for tests/test_real_mixed.py: a table
seen from above, each frame one removal on from the last, written as a user's recording is (depth PNG, RGB
PNG, camera.json; no truth/, no labels_manual/). Objects: a log (a capsule of a cylinder's height profile), a
standing box (a flat top at its height), a bowl (a ring of its rim height around a hollow whose floor lies
``BOWL_FLOOR_M`` above the table: rim grasps). A box may stand nearer than the sensor's minimum range: its
top then reads nothing (0), as a D435 or a Kinect v2 gives for a surface that near.

Depth: 1 mm Gaussian noise, quantised to 1 mm, 0.2 % readings missing at random; RGB: each object's colour,
shaded, on a grey table with a grain, with noise."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from autograsp.io.camera import Camera, write_camera
from autograsp.io.images import write_depth, write_rgb

W, H, FX = 160, 120, 150.0
TABLE_M = 0.80
BOWL_FLOOR_M = 0.004  # a bowl's floor (its bottom's thickness) above the table: inside the noise of a removal


def _axis_distance(p0, p1) -> np.ndarray:
    """Distance (px) of every pixel of the frame to the segment p0-p1."""
    yy, xx = np.mgrid[0:H, 0:W].astype(float)
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    d = p1 - p0
    t = np.clip(((xx - p0[0]) * d[0] + (yy - p0[1]) * d[1]) / float(d @ d), 0, 1)
    return np.hypot(xx - p0[0] - t * d[0], yy - p0[1] - t * d[1])


def log(x0, y0, x1, y1, r_px) -> dict:
    """A log lying from (x0, y0) to (x1, y1) px, radius ``r_px``."""
    return dict(kind="log", axis=(x0, y0, x1, y1), r=r_px, rgb=(150.0, 98.0, 58.0))


def box(x0, y0, x1, y1, height_m, rgb=(60.0, 90.0, 170.0)) -> dict:
    """A standing box, footprint [x0, x1) x [y0, y1) px, top ``height_m`` above the table."""
    return dict(kind="box", rect=(x0, y0, x1, y1), height=height_m, rgb=rgb)


def bowl(cx, cy, r_out_px, wall_px, height_m) -> dict:
    """A bowl at (cx, cy) px: rim of outer radius ``r_out_px`` and ``wall_px`` thick, ``height_m`` high."""
    return dict(kind="bowl", centre=(cx, cy), r=r_out_px, wall=wall_px, height=height_m, rgb=(200.0, 200.0, 190.0))


def _draw(z: np.ndarray, rgb: np.ndarray, o: dict) -> None:
    """Draw one object into the clean depth ``z`` (m) and colour ``rgb`` (float), in place."""
    yy, xx = np.mgrid[0:H, 0:W].astype(float)
    if o["kind"] == "log":
        d = _axis_distance(o["axis"][:2], o["axis"][2:])
        on = d < o["r"]
        r_m, d_m = o["r"] * TABLE_M / FX, d * TABLE_M / FX
        top = TABLE_M - r_m - np.sqrt(np.clip(r_m ** 2 - d_m ** 2, 0, None))
        shade = np.sqrt(np.clip(1 - (d / o["r"]) ** 2, 0, 1))
    elif o["kind"] == "box":
        x0, y0, x1, y1 = o["rect"]
        on = (xx >= x0) & (xx < x1) & (yy >= y0) & (yy < y1)
        top, shade = np.full(z.shape, TABLE_M - o["height"]), np.ones(z.shape)
    else:
        rr = np.hypot(xx - o["centre"][0], yy - o["centre"][1])
        on = rr < o["r"]
        rim = rr >= o["r"] - o["wall"]
        top = np.where(rim, TABLE_M - o["height"], TABLE_M - BOWL_FLOOR_M)
        shade = np.where(rim, 1.0, 0.8)
    z[on] = top[on]
    rgb[on] = np.asarray(o["rgb"]) * (0.6 + 0.4 * shade[on, None])


def write_scene(seq: Path, frames: list[list[dict]], seed: int, min_range_m: float = 0.0) -> None:
    """One recording: frame k shows the objects of ``frames[k]``. Readings nearer than ``min_range_m`` are
    0 (no reading), as a sensor's minimum range gives."""
    rng = np.random.default_rng(seed)
    grain = cv2.GaussianBlur(rng.normal(0, 25, (H, W)), (0, 0), 2.0)[..., None]  # the table's wood, every frame
    for k, objs in enumerate(frames):
        z = np.full((H, W), TABLE_M)
        rgb = np.empty((H, W, 3))
        rgb[:] = (120, 116, 110)
        rgb += grain
        for o in objs:
            _draw(z, rgb, o)
        near = z < min_range_m
        z = z + rng.normal(0, 0.001, z.shape)
        z[rng.random(z.shape) < 0.002] = 0
        z[near] = 0
        write_depth(seq / "depth" / f"{k:04d}.png", z, 0.001)
        write_rgb(seq / "rgb" / f"{k:04d}.png", np.clip(rgb + rng.normal(0, 3, rgb.shape), 0, 255).astype(np.uint8))
    write_camera(seq / "camera.json", Camera(W, H, FX, FX, (W - 1) / 2, (H - 1) / 2, 0.001))


def removals(objects: list[dict], takes: list[int] | None = None) -> list[list[dict]]:
    """The frames of a recording that takes ``objects`` away in order, ``takes[i]`` of them at step i (1 each
    by default): frame 0 shows them all, the last none."""
    takes = takes or [1] * len(objects)
    frames, left = [list(objects)], list(objects)
    for t in takes:
        left = left[t:]
        frames.append(list(left))
    return frames
