"""What every label format shares: the two kinds of format, the records they trade, strict text helpers.

A format is one module of this package holding ``FORMAT``, an instance of :class:`PerFrameFormat` (one
text file per frame: Cornell, Jacquard) or :class:`DatasetFormat` (one file for a whole export: COCO,
CVAT, Label Studio). The package finds the modules itself (:mod:`._registry`), so a new format is its
module plus its test.

Annotation tools (CVAT, Label Studio) put the image origin at the top-left pixel's outer corner, so pixel
``i`` spans ``[i, i + 1)``; ours is at that pixel's centre. :func:`to_tool_boxes` and
:func:`from_tool_boxes` carry the half-pixel shift and our names over to the tools' rotated box.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np

from autograsp.core import rect as R
from autograsp.io.images import BadInput

#: Tool coordinate = ours + TOOL_SHIFT_PX (tools: origin at the image's outer corner; ours: pixel centre).
TOOL_SHIFT_PX = 0.5


@dataclass(frozen=True)
class FrameLabels:
    """One exported frame: where it is and its rectangles.

    ``rgb_path`` is relative to the repository root, as in the grasps table; ``rects`` is (N, 5) ours
    (``rect.COLUMNS``); ``width``, ``height`` are the image's size in px, 0 when the format needs none.
    """

    split: str
    sequence: str
    frame: int
    rgb_path: str
    rects: np.ndarray
    width: int = 0
    height: int = 0


@dataclass(frozen=True)
class ImageLabels:
    """The rectangles a tool's file gives for one image.

    ``name`` is the image as the file names it (a path, its last parts ``<split>/<seq>/rgb/NNNN.png``
    tell the recording and frame); ``rects`` (N, 5) ours; ``width``, ``height`` px or None when the file
    does not say; ``where`` names the file and the image for messages.
    """

    name: str
    rects: np.ndarray
    width: int | None
    height: int | None
    where: str


class LabelFormat:
    """Base of the two kinds; ``name`` is what ``--format`` takes.

    An importable format overrides ``read(path)``: a :class:`PerFrameFormat` returns the file's
    rectangles (N, 5) ours, a :class:`DatasetFormat` a list of :class:`ImageLabels`; both raise
    BadInput naming the file (and line or image) on anything they cannot use.
    """

    name: ClassVar[str]
    #: one line for ``--help`` and error messages
    summary: ClassVar[str] = ""

    @property
    def can_import(self) -> bool:
        return type(self).read is not LabelFormat.read

    def read(self, path):
        raise BadInput(f"{path}: the {self.name} format is export only")


class PerFrameFormat(LabelFormat):
    """One text file per frame, ``<split>/<seq>/<frame:04d><suffix>``; import takes the frame number
    from the file name (its first run of digits)."""

    suffix: ClassVar[str]

    def format_rects(self, rects) -> str:
        """Rectangles (N, 5) ours -> the file's text."""
        raise NotImplementedError


class DatasetFormat(LabelFormat):
    """One file (``filename``) for all exported frames; import finds each image's frame by its name."""

    filename: ClassVar[str]

    def dumps(self, frames: list[FrameLabels]) -> str:
        """All frames (with ``width``, ``height``) -> the file's text, deterministically."""
        raise NotImplementedError


# --- strict helpers ------------------------------------------------------------------------------


def read_text(path: Path) -> str:
    """A label file as text: BadInput naming it when missing, binary or not UTF-8 (a BOM is dropped)."""
    if not path.is_file():
        raise BadInput(f"{path}: missing label file")
    data = path.read_bytes()
    if b"\x00" in data:
        raise BadInput(f"{path}: binary file (NUL bytes), expected a text label file")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise BadInput(f"{path}: not UTF-8 text ({e.reason} at byte {e.start})") from e


def number(tok, where: str, allow_nan: bool = False) -> float:
    """``tok`` as a float, or BadInput ``<where>: ...`` when it is not a number or not finite."""
    try:
        v = float(tok)
    except (TypeError, ValueError) as e:
        raise BadInput(f"{where}: not a number: {tok!r}") from e
    if math.isinf(v) or (math.isnan(v) and not allow_nan):
        raise BadInput(f"{where}: value must be finite, got {tok!r}")
    return v


def json_number(v, where: str) -> float:
    """A parsed JSON value as a finite float: BadInput ``<where>: ...`` for a string (``"45"``), a boolean
    (``true``), null, NaN or infinity, which :func:`number` would take (``float("45")``, ``float(True)``)."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        kind = {str: "string", bool: "boolean", type(None): "null", list: "array", dict: "object"}.get(type(v), "value")
        raise BadInput(f"{where}: not a number: a JSON {kind} {v!r}")
    try:
        f = float(v)
    except OverflowError as e:  # an int of hundreds of digits
        raise BadInput(f"{where}: value must be finite, got a number of {len(str(v))} digits") from e
    if not math.isfinite(f):
        raise BadInput(f"{where}: value must be finite, got {v!r}")
    return f


def finite_rects(rects, what: str) -> np.ndarray:
    """Rectangles (N, 5) checked for a writer: ValueError on NaN/Inf or a side <= 0."""
    r = R.as_rects(rects)
    if not np.isfinite(r).all():
        raise ValueError(f"{what}: rectangles with NaN or Inf values")
    if len(r) and (r[:, 3:5] <= 0).any():
        raise ValueError(f"{what}: rectangles need w > 0 and h > 0")
    return r


def fmt_num(v) -> str:
    """A coordinate as text: rounded to 1e-9 (far below a pixel), shortest form, never ``-0.0``."""
    return repr(round(float(v), 9) + 0.0)


# --- the tools' rotated box ----------------------------------------------------------------------


def to_tool_boxes(rects) -> np.ndarray:
    """Our rectangles (N, 5) -> tool boxes (N, 5) ``cx, cy, bw, bh, rot``.

    ``cx, cy``: centre with the tools' origin (ours + :data:`TOOL_SHIFT_PX`), px; ``bw`` = our ``h``
    (the opening, along the rotated box's width); ``bh`` = our ``w`` (the jaws); ``rot`` = our ``theta``
    as degrees clockwise on screen (from +x toward +y, y down), in [0, 360).

    >>> to_tool_boxes([[320, 240, -30, 50, 100]]).tolist()
    [[320.5, 240.5, 100.0, 50.0, 330.0]]
    """
    r = R.as_rects(rects)
    rot = np.mod(r[:, 2], 360.0)
    rot = np.where(rot >= 360.0, rot - 360.0, rot)  # mod of a tiny negative rounds to 360.0
    return np.stack([r[:, 0] + TOOL_SHIFT_PX, r[:, 1] + TOOL_SHIFT_PX, r[:, 4], r[:, 3], rot], axis=1)


def from_tool_boxes(boxes) -> np.ndarray:
    """Tool boxes (N, 5) ``cx, cy, bw, bh, rot`` (see :func:`to_tool_boxes`; ``rot`` any range) -> ours.

    >>> from_tool_boxes([[320.5, 240.5, 100, 50, 330]]).tolist()
    [[320.0, 240.0, -30.0, 50.0, 100.0]]
    """
    b = R.as_rects(boxes)
    return np.stack([b[:, 0] - TOOL_SHIFT_PX, b[:, 1] - TOOL_SHIFT_PX, R.wrap_angle(b[:, 4]), b[:, 3], b[:, 2]], axis=1)
