"""Depth encodings of a recording's ``depth/NNNN.png``: stored values <-> metres (pure, no file I/O).

A recording says how its depth PNGs encode metres with fields of ``camera.json``:

``depth_encoding`` (optional string, default ``"scaled"``)
    ``"scaled"``: metres = value * ``depth_scale_m`` (uint16; 1 mm units when ``depth_scale_m`` = 0.001,
    0.1 mm when 0.0001). 0 = no reading. This is what the simulator's ``d435``, ``tof`` and ``ideal``
    sensors and most RGB-D drivers write.

    ``"linear8"``: 8-bit values spread linearly over a fixed depth range, as several public data sets ship
    depth (normalised for viewing). Value 0 = no reading; a value v in 1..255 means
    ``metres = depth_min_m + v * (depth_max_m - depth_min_m) / 255``, so one step is
    ``(depth_max_m - depth_min_m) / 255`` (5.1 mm for a 1.3 m range). Encoding rounds to the nearest step
    and clips readings outside the range to steps 1 and 255. The PNG may be 8-bit or 16-bit greyscale
    holding 0..255: ingest (``io/recording.validate_sequence``) accepts both for this encoding only, and the
    readers widen 8-bit depth to uint16 (the simulator writes 16-bit); a value above 255 is refused.

``depth_min_m``, ``depth_max_m`` (numbers, metres; required by ``linear8``)
    The range the 8 bits span, ``0 <= depth_min_m < depth_max_m``.

``depth_scale_m`` stays required by ``camera.json``; for ``linear8`` the simulator writes the step size
there, so a reader that ignores the encoding still gets depth *differences* right (its absolute depth is
off by ``depth_min_m``); :func:`decode_depth` ignores it for ``linear8``.

Both encodings are linear: metres = value * scale + offset where value > 0 (:func:`scale_offset`; the
frames table stores that pair as ``depth_scale_m``, ``depth_offset_m``). :func:`decode_linear` is the one
place that arithmetic is done: :func:`decode_depth` (from camera.json's fields) and
:func:`autograsp.io.images.read_depth` (from the frames table's pair) both call it.
"""

from __future__ import annotations

import math

import numpy as np

from autograsp.io.errors import BadInput

ENCODINGS = ("scaled", "linear8")


def _field(enc: dict, key: str, where: str) -> float:
    if key not in enc:
        raise BadInput(f"{where}: depth encoding {enc.get('depth_encoding', 'scaled')!r} needs field {key}")
    v = enc[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise BadInput(f"{where}: field {key} must be a finite number, found {v!r}")
    return float(v)


def _kind(enc: dict, where: str) -> str:
    kind = enc.get("depth_encoding", "scaled")
    if kind not in ENCODINGS:
        raise BadInput(f"{where}: unknown depth_encoding {kind!r} (known: {', '.join(ENCODINGS)})")
    return kind


def _range(enc: dict, where: str) -> tuple[float, float]:
    lo, hi = _field(enc, "depth_min_m", where), _field(enc, "depth_max_m", where)
    if not 0 <= lo < hi:
        raise BadInput(f"{where}: need 0 <= depth_min_m < depth_max_m, found {lo:g} and {hi:g}")
    return lo, hi


def scale_offset(encoding: dict, where: str = "camera.json") -> tuple[float, float]:
    """``(scale, offset)`` in metres with metres = value * scale + offset for a reading (value > 0):
    ``(depth_scale_m, 0)`` for ``scaled``, ``((depth_max_m - depth_min_m) / 255, depth_min_m)`` for ``linear8``.
    Validates the encoding's name and fields (BadInput naming ``where``), not the sign of ``depth_scale_m``.

    >>> [round(v, 9) for v in scale_offset({"depth_encoding": "linear8", "depth_min_m": 0.5, "depth_max_m": 1.775})]
    [0.005, 0.5]
    """
    if _kind(encoding, where) == "linear8":
        lo, hi = _range(encoding, where)
        return (hi - lo) / 255.0, lo
    return _field(encoding, "depth_scale_m", where), 0.0


def decode_linear(raw: np.ndarray, scale_m: float, offset_m: float = 0.0, where: str = "depth") -> np.ndarray:
    """Stored values -> float32 metres, ``value * scale_m + offset_m`` where value > 0, 0 = no reading.

    ``raw``: (H, W) integer array (a non-integer or non-2-D one raises BadInput naming ``where``). The
    arithmetic is float32: ``float32(value) * float32(scale_m)``, then ``+ float32(offset_m)``.
    """
    raw = np.asarray(raw)
    if raw.ndim != 2 or raw.dtype.kind not in "ui":
        raise BadInput(f"{where}: depth must be a 2-D integer array, got {raw.dtype} {raw.shape}")
    z = raw.astype(np.float32) * np.float32(scale_m)
    if offset_m:
        z[raw > 0] += np.float32(offset_m)
    return z


def decode_depth(raw: np.ndarray, encoding: dict, where: str = "camera.json") -> np.ndarray:
    """Stored depth values -> metres.

    Parameters
    ----------
    raw : ndarray, shape (H, W), uint8 or uint16
        The depth PNG's values as stored; 0 = no reading.
    encoding : dict
        ``camera.json`` fields (the whole object is fine): ``depth_encoding`` (absent = ``"scaled"``),
        ``depth_scale_m`` for ``scaled``, ``depth_min_m`` and ``depth_max_m`` (metres) for ``linear8``.
    where : str
        What to name in error messages (the camera.json or PNG path).

    Returns
    -------
    ndarray, shape (H, W), float32
        Depth in metres, 0 where there is no reading.

    Raises
    ------
    BadInput
        Unknown encoding, a missing or non-numeric field, an empty range, a non-integer or non-2-D array,
        or (``linear8``) a value above 255.

    Examples
    --------
    >>> enc = {"depth_encoding": "linear8", "depth_min_m": 0.5, "depth_max_m": 1.775}
    >>> [round(float(v), 4) for v in decode_depth(np.array([[0, 1, 255]], np.uint16), enc)[0]]
    [0.0, 0.505, 1.775]
    """
    raw = np.asarray(raw)
    if raw.ndim != 2 or raw.dtype.kind not in "ui":
        raise BadInput(f"{where}: depth must be a 2-D integer array, got {raw.dtype} {raw.shape}")
    scale, offset = scale_offset(encoding, where)
    if _kind(encoding, where) == "scaled":
        if scale <= 0:
            raise BadInput(f"{where}: depth_scale_m must be positive, found {scale:g}")
    elif raw.size and int(raw.max()) > 255:
        raise BadInput(f"{where}: depth_encoding linear8 holds values 0..255, found {int(raw.max())}")
    return decode_linear(raw, scale, offset, where)


def encode_depth(depth_m: np.ndarray, encoding: dict, where: str = "encoding") -> np.ndarray:
    """Metres -> stored values (uint16), the inverse of :func:`decode_depth` up to one step.

    Parameters
    ----------
    depth_m : ndarray, shape (H, W), float
        Depth in metres; 0, negative or non-finite = no reading.
    encoding : dict
        As for :func:`decode_depth`.

    Returns
    -------
    ndarray, shape (H, W), uint16
        ``scaled``: round(metres / depth_scale_m), clipped to 1..65535 for readings; ``linear8``:
        round((metres - depth_min_m) * 255 / range) clipped to 1..255 for readings. 0 = no reading.
    """
    z = np.nan_to_num(np.asarray(depth_m, np.float64), nan=0.0, posinf=0.0, neginf=0.0)
    reading = z > 0
    if _kind(encoding, where) == "scaled":
        scale = _field(encoding, "depth_scale_m", where)
        if scale <= 0:
            raise BadInput(f"{where}: depth_scale_m must be positive, found {scale:g}")
        q = np.clip(np.round(z / scale), 1, 65535)
    else:
        lo, hi = _range(encoding, where)
        q = np.clip(np.round((z - lo) * (255.0 / (hi - lo))), 1, 255)
    q[~reading] = 0
    return q.astype(np.uint16)
