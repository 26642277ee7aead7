"""Reading and writing RGB and depth PNGs with errors that name the file and the reason."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np


class BadInput(ValueError):
    """An input file that cannot be used; the message names the file and the reason."""


def _read(path: Path, what: str) -> np.ndarray:
    if not path.is_file():
        raise BadInput(f"{path}: missing {what} frame")
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise BadInput(f"{path}: unreadable or corrupt PNG")
    return img


def read_rgb(path) -> np.ndarray:
    """Read an 8-bit RGB PNG as (H, W, 3) uint8 in RGB order."""
    path = Path(path)
    img = _read(path, "RGB")
    if img.dtype != np.uint8:
        raise BadInput(f"{path}: RGB frame has dtype {img.dtype}, expected 8-bit")
    if img.ndim == 2:
        img = cv2.cvtColor(img, cv2.COLOR_GRAY2RGB)
    elif img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2RGB)
    else:
        img = cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
    return img


def read_depth_raw(path) -> np.ndarray:
    """Read a uint16 depth PNG as stored (0 = no reading)."""
    path = Path(path)
    d = _read(path, "depth")
    if d.dtype != np.uint16 or d.ndim != 2:
        raise BadInput(f"{path}: depth must be a single-channel uint16 PNG, got {d.dtype} {d.shape}")
    return d


def read_depth(path, depth_scale_m: float) -> np.ndarray:
    """Read a uint16 depth PNG as float32 metres (0 = no reading)."""
    return read_depth_raw(path).astype(np.float32) * np.float32(depth_scale_m)


def write_depth(path, depth_m: np.ndarray, depth_scale_m: float) -> None:
    """Write metres as a uint16 PNG (value = round(metres / scale), 0 = no reading)."""
    q = np.round(np.nan_to_num(depth_m, nan=0.0) / depth_scale_m)
    q = np.clip(q, 0, 65535).astype(np.uint16)
    write_png(path, q)


def write_rgb(path, rgb: np.ndarray) -> None:
    write_png(path, cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))


def write_png(path, img: np.ndarray, compression: int = 3) -> None:
    """Write a PNG deterministically (fixed compression level), creating folders as needed."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(path), img, [cv2.IMWRITE_PNG_COMPRESSION, compression]):
        raise OSError(f"{path}: could not write PNG")


def encode_png(img: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".png", img, [cv2.IMWRITE_PNG_COMPRESSION, 1])
    if not ok:
        raise ValueError("PNG encoding failed")
    return buf.tobytes()


def decode_png(data: bytes, flags=cv2.IMREAD_UNCHANGED) -> np.ndarray:
    img = cv2.imdecode(np.frombuffer(data, np.uint8), flags)
    if img is None:
        raise BadInput("corrupt PNG bytes")
    return img
