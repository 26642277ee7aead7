"""camera.json: pinhole intrinsics and the depth scale of a recording."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from autograsp.io.images import BadInput

REQUIRED = ("width", "height", "fx", "fy", "cx", "cy", "depth_scale_m")


@dataclass(frozen=True)
class Camera:
    """Pinhole camera. Pixels: x right, y down; fx, fy, cx, cy in pixels; depth_scale_m in metres/unit."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    depth_scale_m: float = 0.001
    T_world_camera: list | None = field(default=None)

    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])

    def backproject(self, u, v, z) -> np.ndarray:
        """Pixel (u, v) at depth z (metres) -> 3-D point in the camera frame (x right, y down, z forward)."""
        u, v, z = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float), np.asarray(z, float))
        return np.stack([(u - self.cx) * z / self.fx, (v - self.cy) * z / self.fy, z], axis=-1)

    def to_dict(self) -> dict:
        d = asdict(self)
        if d["T_world_camera"] is None:
            del d["T_world_camera"]
        return d


def read_camera(path) -> Camera:
    path = Path(path)
    if not path.is_file():
        raise BadInput(f"{path}: missing camera.json")
    try:
        d = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise BadInput(f"{path}: not valid JSON ({e})") from e
    missing = [k for k in REQUIRED if k not in d]
    if missing:
        raise BadInput(f"{path}: missing field(s) {', '.join(missing)}")
    try:
        cam = Camera(
            width=int(d["width"]), height=int(d["height"]), fx=float(d["fx"]), fy=float(d["fy"]),
            cx=float(d["cx"]), cy=float(d["cy"]), depth_scale_m=float(d["depth_scale_m"]),
            T_world_camera=d.get("T_world_camera"),
        )
    except (TypeError, ValueError) as e:
        raise BadInput(f"{path}: bad value ({e})") from e
    if cam.fx <= 0 or cam.fy <= 0 or cam.depth_scale_m <= 0 or cam.width <= 0 or cam.height <= 0:
        raise BadInput(f"{path}: fx, fy, width, height and depth_scale_m must be positive")
    return cam


def write_camera(path, cam: Camera) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(cam.to_dict(), indent=2) + "\n")
