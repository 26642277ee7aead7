"""Cornell 4-corner text (``pcdNNNNcpos.txt``; our ``labels_manual/NNNN.txt``).

One corner per line, ``x y`` separated by white space, 4 lines per rectangle. p0->p1 runs along the
closing axis (length h), p1->p2 along the jaws (length w). The Cornell dataset's own files contain groups
of ``NaN NaN`` lines: those rectangles are skipped with a warning. Everything else is strict
(:func:`read_cornell`): a file that is not UTF-8 text, a non-numeric or infinite coordinate, a group of 4
points that is not a rectangle (which is how one missing or extra line shows up: every later group would
shift), or a point count that is not a multiple of 4 raises :class:`~autograsp.io.images.BadInput` naming
``file:line`` and the reason. Export layout: ``<out>/<split>/<sequence>/<frame:04d>.txt``, drop-in for
``labels_manual/``.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np

from autograsp.core import rect as R
from autograsp.io.atomic import write_text_atomic
from autograsp.io.images import BadInput
from autograsp.io.labelformats._base import PerFrameFormat, finite_rects, number, read_text

#: A Cornell group of 4 points is a rectangle when opposite sides differ by at most SIDE_TOL of the
#: longer one and every corner is within ANGLE_TOL_DEG of 90 degrees, or (for small labels) by no more
#: than ABS_TOL_PX explains: corners rounded to whole pixels (as many converters write them) move a
#: side by up to sqrt(2) px; with 1.5 px, 1 in 5000 random integer-rounded rectangles is refused.
SIDE_TOL = 0.05
ANGLE_TOL_DEG = 5.0
ABS_TOL_PX = 1.5


def rectangle_defect(
    quad, side_tol: float = SIDE_TOL, angle_tol_deg: float = ANGLE_TOL_DEG, abs_tol_px: float = ABS_TOL_PX
) -> str | None:
    """Why 4 points are not a rectangle, or None when they are one.

    Parameters
    ----------
    quad : array_like, shape (4, 2)
        Corners ``p0..p3`` in order around the rectangle, px.
    side_tol : float
        Allowed relative difference of opposite sides (share of the longer one).
    angle_tol_deg : float
        Allowed deviation of each corner from 90 degrees.
    abs_tol_px : float
        Rounding allowance: sides may also differ by this many px, and a corner may be off by the angle
        this many px make over the shorter adjacent side.

    Returns
    -------
    str or None
        A short reason (naming corners ``p0..p3``) or None.

    Examples
    --------
    >>> rectangle_defect([[0, 0], [40, 0], [40, 10], [0, 10]]) is None
    True
    >>> rectangle_defect([[0, 0], [40, 0], [40, 10], [0, 10.5]]) is None  # within the tolerance
    True
    >>> rectangle_defect([[0, 0], [40, 0], [40, 10], [0, 30]])
    'opposite sides p0-p1 and p2-p3 are 40.0 and 44.7 px long'
    """
    q = np.asarray(quad, dtype=np.float64).reshape(4, 2)
    e = np.roll(q, -1, axis=0) - q  # e[i] = p(i+1) - p(i)
    L = np.linalg.norm(e, axis=1)
    names = ["p0-p1", "p1-p2", "p2-p3", "p3-p0"]
    if L.min() <= 1e-9:
        return f"side {names[int(L.argmin())]} has length 0"
    for a, b in ((0, 2), (1, 3)):
        if abs(L[a] - L[b]) > max(side_tol * max(L[a], L[b]), abs_tol_px):
            return f"opposite sides {names[a]} and {names[b]} are {L[a]:.1f} and {L[b]:.1f} px long"
    for i in range(4):
        u, v = -e[i - 1], e[i]  # the two sides meeting at p_i
        cos = float(np.dot(u, v) / (L[i - 1] * L[i]))
        dev = math.degrees(math.asin(min(1.0, abs(cos))))
        allowed = max(angle_tol_deg, math.degrees(math.atan(abs_tol_px / min(L[i - 1], L[i]))))
        if dev > allowed:
            return f"corner p{i} is {math.degrees(math.acos(max(-1.0, min(1.0, cos)))):.1f} degrees, not 90"
    return None


def read_cornell(
    path, side_tol: float = SIDE_TOL, angle_tol_deg: float = ANGLE_TOL_DEG, abs_tol_px: float = ABS_TOL_PX
) -> np.ndarray:
    """Read a Cornell 4-corner file into rectangles, strictly.

    Parameters
    ----------
    path : path-like
        UTF-8 text, ``x y`` (white space, e.g. tabs) per line, 4 lines per rectangle; blank lines are
        ignored.
    side_tol, angle_tol_deg, abs_tol_px : float
        How far a group of 4 may be from a rectangle, see :func:`rectangle_defect`.

    Returns
    -------
    numpy.ndarray, shape (N, 5), float64
        ``x, y, theta, w, h`` (px, degrees), in file order.

    Raises
    ------
    BadInput (a ValueError)
        Naming ``file:line`` and the reason: not UTF-8 text, not two numbers on a line, an infinite
        coordinate, a group that is not a rectangle, a point count that is not a multiple of 4.

    Warns
    -----
    UserWarning
        For each file with rectangles holding NaN (skipped, as the Cornell dataset's own files need).
    """
    path = Path(path)
    pts, lines = [], []
    for n, line in enumerate(read_text(path).splitlines(), 1):
        parts = line.split()
        if not parts:
            continue
        if len(parts) != 2:
            raise BadInput(f"{path}:{n}: expected 'x y', got {line.strip()!r}")
        pts.append((number(parts[0], f"{path}:{n}", True), number(parts[1], f"{path}:{n}", True)))
        lines.append(n)
    extra = len(pts) % 4
    hint = (
        (f" (the file has {len(pts)} points, not a multiple of 4: a line is missing or extra at or before this group)")
        if extra
        else ""
    )
    quads, skipped = [], 0
    for g in range(len(pts) // 4):
        q = np.asarray(pts[4 * g : 4 * g + 4])
        ln = lines[4 * g : 4 * g + 4]
        if np.isnan(q).any():
            skipped += 1
            continue
        why = rectangle_defect(q, side_tol, angle_tol_deg, abs_tol_px)
        if why:
            raise BadInput(f"{path}:{ln[0]}: lines {ln[0]}-{ln[3]} are not a rectangle: {why}{hint}")
        quads.append(q)
    if extra:
        raise BadInput(
            f"{path}:{lines[-extra]}: {len(pts)} points is not a multiple of 4 "
            f"(the last {extra} point(s), from line {lines[-extra]}, make no rectangle)"
        )
    if skipped:
        warnings.warn(f"{path}: skipped {skipped} rectangle(s) with NaN coordinates", stacklevel=2)
    return R.from_corners(np.asarray(quads)) if quads else np.zeros((0, 5))


def format_cornell(rects) -> str:
    """Rectangles (N, 5) -> Cornell text, 4 lines ``x y`` (3 decimals) per rectangle."""
    q = R.to_corners(finite_rects(rects, "Cornell writer"))
    lines = [f"{x:.3f} {y:.3f}" for quad in q for x, y in quad]
    return "\n".join(lines) + ("\n" if lines else "")


def write_cornell(path, rects) -> None:
    """Write rectangles (N, 5) as a Cornell file, atomically (temp file + ``os.replace``)."""
    write_text_atomic(path, format_cornell(rects))


class Cornell(PerFrameFormat):
    name = "cornell"
    summary = "Cornell 4-corner text, one file per frame (our labels_manual format)"
    suffix = ".txt"

    def format_rects(self, rects) -> str:
        return format_cornell(rects)

    def read(self, path) -> np.ndarray:
        return read_cornell(path)


FORMAT = Cornell()
