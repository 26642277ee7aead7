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
        top = TABLE_M - r_m - np.sqrt(np.clip(r_m**2 - d_m**2, 0, None))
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


# --- a box too near for the sensor, seen in perspective through a simulated sensor profile -----------------

PW, PH, PFX = 320, 240, 300.0  # a 640 x 480 RealSense-like camera at half resolution


def render_boxes(table_m: float, boxes, tilt_deg: float = 0.0) -> np.ndarray:
    """Clean z-depth (m, float32) of a pinhole camera (PW x PH, fx = fy = PFX) at the origin, tilted by
    ``tilt_deg`` about its x axis (0: looking straight down), over a table plane ``table_m`` below it, with
    axis-aligned boxes ``(x0, x1, y0, y1, height_m)`` (world metres on the table; +y toward the image's
    bottom at tilt 0): the nearest hit of every pixel's ray among the table, the boxes' tops and their sides."""
    t = np.deg2rad(tilt_deg)
    R = np.array([[1, 0, 0], [0, np.cos(t), -np.sin(t)], [0, np.sin(t), np.cos(t)]])
    u, v = np.meshgrid(np.arange(PW), np.arange(PH))
    d = np.stack([(u - (PW - 1) / 2) / PFX, (v - (PH - 1) / 2) / PFX, np.ones((PH, PW))], -1) @ R.T
    dx, dy, dz = d[..., 0], d[..., 1], d[..., 2]  # the world ray of each pixel per metre of camera depth
    with np.errstate(divide="ignore", invalid="ignore"):
        best = np.where(dz > 0, table_m / dz, np.inf)
        for x0, x1, y0, y1, h in boxes:
            top = table_m - h
            s = top / dz
            hit = (dz > 0) & (dx * s >= x0) & (dx * s <= x1) & (dy * s >= y0) & (dy * s <= y1)
            best = np.where(hit & (s < best), s, best)
            for f, a, b, lo, hi in (
                (x0, dx, dy, y0, y1),
                (x1, dx, dy, y0, y1),
                (y0, dy, dx, x0, x1),
                (y1, dy, dx, x0, x1),
            ):
                s = f / a
                hit = (s > 0) & (dz * s >= top) & (dz * s <= table_m) & (b * s >= lo) & (b * s <= hi)
                best = np.where(hit & (s < best), s, best)
    return np.where(np.isfinite(best), best, 0).astype(np.float32)


def table_rgb(seed: int) -> np.ndarray:
    """A grained grey table's colour frame (PH x PW, uint8), the same for the frames of one pair."""
    rng = np.random.default_rng(seed)
    grain = cv2.GaussianBlur(rng.normal(0, 30, (PH, PW)), (0, 0), 2.0)[..., None]
    return np.clip(120 + grain + rng.normal(0, 4, (PH, PW, 3)), 0, 255).astype(np.uint8)


def sensed_pair(profile: str, table_m: float, boxes_before, boxes_after, tilt_deg: float = 0.0, seed: int = 0):
    """(before, after, rgb): the two depth frames (m, 0 = no reading) of a removal as the simulated sensor
    ``profile`` (d435 | tof, sim/sensor.py, its params.yaml defaults: minimum range, occlusion band, edge
    holes, noise) reads them, and the colour frame."""
    from autograsp.config.sensor import D435Params, ToFParams
    from autograsp.sim.sensor import apply_d435, apply_tof

    rgb = table_rgb(seed)

    def sense(z, s):
        rng = np.random.default_rng(s)
        return apply_d435(z, rgb, PFX, D435Params(), rng) if profile == "d435" else apply_tof(z, rgb, ToFParams(), rng)

    return (
        sense(render_boxes(table_m, boxes_before, tilt_deg), seed),
        sense(render_boxes(table_m, boxes_after, tilt_deg), seed + 1),
        rgb,
    )
