"""camera.json: pinhole intrinsics and the depth scale of a recording."""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from autograsp.io.atomic import write_text_atomic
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
    depth_offset_m: float = 0.0  # metres added to every reading (linear8 encoding: depth_min_m); 0 = scaled
    depth_encoding: dict | None = field(default=None)  # camera.json's encoding fields (io/depthcodec.py)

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
        del d["depth_offset_m"]
        enc = d.pop("depth_encoding") or {}
        return {**d, **enc}


INTEGER_FIELDS = ("width", "height")


def _number(path: Path, d: dict, key: str) -> float:
    """``d[key]`` as a finite float; a boolean, a string, NaN or infinity raises BadInput naming the field."""
    v = d[key]
    # bool is a subclass of int: `true` would silently become 1
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise BadInput(f"{path}: field {key} must be a number, found a JSON {_json_kind(v)} ({json.dumps(v)})")
    if not math.isfinite(v):
        raise BadInput(f"{path}: field {key} must be a finite number, found {v!r}")
    if key in INTEGER_FIELDS and float(v) != int(v):
        raise BadInput(f"{path}: field {key} must be a whole number of pixels, found {v!r}")
    return float(v)


def read_camera(path) -> Camera:
    """Read and check a camera.json (docs/design.md section 3).

    Parameters
    ----------
    path : str or Path
        The camera.json: a UTF-8 JSON object with numbers ``width``, ``height`` (px, whole), ``fx``, ``fy``,
        ``cx``, ``cy`` (px) and ``depth_scale_m`` (metres per depth unit), optional ``T_world_camera``.

    Returns
    -------
    Camera

    Raises
    ------
    BadInput
        Missing or unreadable file, not UTF-8, not JSON, not a JSON object, a missing field, or a field that
        is not a finite number (booleans, strings, NaN and infinity are refused), or a non-positive width,
        height, fx, fy or depth_scale_m. The message names the file and the field.
    """
    path = Path(path)
    if not path.is_file():
        what = "dangling symlink or unreadable" if path.is_symlink() else "missing"
        raise BadInput(f"{path}: {what} camera.json")
    from autograsp.io.jsonsafe import check_size, loads

    try:
        check_size(path)
        text = path.read_bytes().decode("utf-8")
    except OSError as e:
        raise BadInput(f"{path}: cannot read ({e.strerror or e})") from e
    except UnicodeDecodeError as e:
        raise BadInput(f"{path}: not UTF-8 text (byte {e.start}: {e.reason})") from e
    d = loads(text, path)  # BadInput: not JSON, nested too deep, a number of too many digits
    if not isinstance(d, dict):
        raise BadInput(f"{path}: not a JSON object (found a JSON {_json_kind(d)})")
    missing = [k for k in REQUIRED if k not in d]
    if missing:
        raise BadInput(f"{path}: missing field(s) {', '.join(missing)}")
    v = {k: _number(path, d, k) for k in REQUIRED}
    T = d.get("T_world_camera")
    if T is not None:
        try:
            ok = np.asarray(T, dtype=float).shape == (4, 4) and bool(np.isfinite(np.asarray(T, float)).all())
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise BadInput(f"{path}: field T_world_camera must be a 4x4 array of finite numbers")
    scale, offset, enc = v["depth_scale_m"], 0.0, None
    if "depth_encoding" in d:
        from autograsp.io.depthcodec import scale_offset

        enc = {k: d[k] for k in ("depth_encoding", "depth_min_m", "depth_max_m") if k in d}
        q, off = scale_offset(d, str(path))  # validates the encoding's name and fields
        if enc["depth_encoding"] == "linear8":
            scale, offset = q, off
    cam = Camera(
        width=int(v["width"]),
        height=int(v["height"]),
        fx=v["fx"],
        fy=v["fy"],
        cx=v["cx"],
        cy=v["cy"],
        depth_scale_m=scale,
        T_world_camera=T,
        depth_offset_m=offset,
        depth_encoding=enc,
    )
    bad = [k for k in ("width", "height", "fx", "fy", "depth_scale_m") if v[k] <= 0]
    if bad:
        raise BadInput(
            f"{path}: field(s) {', '.join(bad)} must be positive, found {', '.join(f'{k}={v[k]:g}' for k in bad)}"
        )
    return cam


def _json_kind(v) -> str:
    return {list: "array", str: "string", bool: "boolean", int: "number", float: "number", type(None): "null"}.get(
        type(v), type(v).__name__
    )


def write_camera(path, cam: Camera) -> None:
    """Write ``cam`` as camera.json, atomically (:func:`autograsp.io.atomic.write_text_atomic`)."""
    write_text_atomic(path, json.dumps(cam.to_dict(), indent=2) + "\n")
