"""Jacquard text (``<id>_grasps.txt``).

One grasp per line, ``x;y;theta;w;h`` (Jacquard's names: x; y; theta in degrees; opening; jaws size).
All in image coordinates, pixels, y toward the bottom of the image. The mapping to ours:

===========  ===========================  ===========================================
Jacquard     ours                         meaning
===========  ===========================  ===========================================
x, y         x, y                         centre, px, same origin and axes
theta        theta = wrap(theta_J)        degrees from +x toward +y (image y down)
w (opening)  h                            extent along the closing axis, px
h (jaws)     w                            jaw extent, px
===========  ===========================  ===========================================

The angle has the same sign as ours. Jacquard's documentation says that because y points down "the
angle is horizontally mirrored", i.e. against the usual y-up maths convention; measured in the image's
own x-right/y-down axes it is ours. GG-CNN's ``load_from_jacquard_file`` (dougsm/ggcnn
``utils/dataset_processing/grasp.py``, also in GR-ConvNet) agrees: it builds its ``Grasp`` with
``angle = -theta_J`` because GG-CNN's own angle is counter-clockwise as seen on screen (its closing axis
runs along ``(cos a, -sin a)`` in x-right/y-down pixels), which makes the Jacquard axis
``(cos theta_J, sin theta_J)``, ours; its ``to_jacquard`` writes ``-angle`` back. It also passes
Jacquard's ``w`` as its ``length`` (along the closing axis) and ``h`` as its ``width`` (the jaws).
``test_labelformats.py`` checks a hand-computed example against that construction. The writer emits
``theta`` in [-90, 90); Jacquard readers take any angle. Export layout:
``<out>/<split>/<sequence>/<frame:04d>_grasps.txt``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from autograsp.core import rect as R
from autograsp.io.atomic import write_text_atomic
from autograsp.io.images import BadInput
from autograsp.io.labelformats._base import PerFrameFormat, finite_rects, number, read_text


def to_jacquard(rects) -> np.ndarray:
    """Our rectangles (N, 5) -> Jacquard rows (N, 5) ``x, y, theta, w_J, h_J`` (see the module docstring).

    >>> to_jacquard([[100, 50, 30, 10, 40]]).tolist()
    [[100.0, 50.0, 30.0, 40.0, 10.0]]
    """
    r = R.as_rects(rects)
    return np.stack([r[:, 0], r[:, 1], R.wrap_angle(r[:, 2]), r[:, 4], r[:, 3]], axis=1)


def from_jacquard(rows) -> np.ndarray:
    """Jacquard rows (N, 5) ``x, y, theta, w_J (opening), h_J (jaws)`` -> our rectangles (N, 5)."""
    j = R.as_rects(rows)
    return np.stack([j[:, 0], j[:, 1], R.wrap_angle(j[:, 2]), j[:, 4], j[:, 3]], axis=1)


def read_jacquard(path) -> np.ndarray:
    """Read a Jacquard ``*_grasps.txt`` into our rectangles (N, 5), strictly.

    Each non-blank line must be 5 finite numbers separated by ``;`` with positive opening and jaw
    size; otherwise BadInput naming ``file:line``.
    """
    path = Path(path)
    rows = []
    for n, line in enumerate(read_text(path).splitlines(), 1):
        if not line.strip():
            continue
        parts = [p.strip() for p in line.strip().split(";")]
        if len(parts) != 5:
            raise BadInput(f"{path}:{n}: expected 'x;y;theta;w;h', got {line.strip()!r}")
        row = [number(p, f"{path}:{n}") for p in parts]
        if row[3] <= 0 or row[4] <= 0:
            raise BadInput(f"{path}:{n}: opening and jaw size must be > 0, got {line.strip()!r}")
        rows.append(row)
    return from_jacquard(rows) if rows else np.zeros((0, 5))


def format_jacquard(rects) -> str:
    """Our rectangles (N, 5) -> Jacquard text, one ``x;y;theta;w;h`` line (3 decimals) per grasp."""
    j = to_jacquard(finite_rects(rects, "Jacquard writer"))
    lines = [";".join(f"{v:.3f}" for v in row) for row in j]
    return "\n".join(lines) + ("\n" if lines else "")


def write_jacquard(path, rects) -> None:
    """Write rectangles (N, 5) as a Jacquard file, atomically."""
    write_text_atomic(path, format_jacquard(rects))


class Jacquard(PerFrameFormat):
    name = "jacquard"
    summary = "Jacquard x;y;theta;w;h text, one file per frame"
    suffix = "_grasps.txt"

    def format_rects(self, rects) -> str:
        return format_jacquard(rects)

    def read(self, path) -> np.ndarray:
        return read_jacquard(path)


FORMAT = Jacquard()
