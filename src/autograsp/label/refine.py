"""Refinement of a raw change mask: opening, closing, Gaussian, re-threshold, largest component."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass
class RefinedMask:
    """The kept component of a refined change and the counts QA reads (areas in px)."""

    mask: np.ndarray  # uint8 (H, W), 1 = the removed object (largest component)
    area_px: int
    bbox: tuple[int, int, int, int]  # x0, y0, x1, y1 inclusive pixel indices; (-1,)*4 when empty
    n_components: int  # components after refinement
    n_large_components: int  # components of at least large_component_px, the kept one included
    largest_share: float  # share of the refined change in the kept component (1 = one blob)
    refined: np.ndarray | None = None  # uint8 (H, W), every component after refinement


def _ellipse(k: int):
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k)) if k > 1 else None


def join_through_unread(pieces: np.ndarray, unread: np.ndarray) -> np.ndarray:
    """Components of ``pieces`` that touch one another only through pixels without a reading, made one.

    A surface nearer than the sensor's minimum range, a dark or shiny one, or the occlusion band beside it
    gives no reading: the change of an object taken away is then cut into pieces along those pixels, and the
    pieces would count as several objects. Each group of pieces joined (8-connected) through ``unread``
    pixels gets the unread pixels of its joining region that lie inside the group's convex hull (a box top
    too near to read, between its read sides), so that it is one component. The caller chooses which
    pixels count: :func:`autograsp.label.pair.mask_pair` takes those without a reading before the removal
    and with one after it (what the object hid or blocked); pixels unread in both frames, such as a
    neighbour's occlusion band, would join a neighbour that settled to the removed object.

    Parameters
    ----------
    pieces : (H, W) uint8 or bool
        The refined change (non-zero = changed).
    unread : (H, W) bool
        The pixels to join through (e.g. no reading before the removal, a reading after it).

    Returns
    -------
    (H, W) uint8: ``pieces`` (as 0/1) with the joining pixels added; unchanged where no two pieces are
    joined through unread pixels.

    Examples
    --------
    Two pieces 4 px apart with unread pixels between them are one; the third, apart, stays apart.

    >>> p = np.zeros((12, 30), np.uint8); p[2:10, 2:8] = 1; p[2:10, 12:18] = 1; p[2:10, 24:28] = 1
    >>> u = np.zeros((12, 30), bool); u[3:9, 8:12] = True
    >>> n, _ = cv2.connectedComponents(join_through_unread(p, u), connectivity=8); n - 1
    2
    """
    m = (np.asarray(pieces) > 0).astype(np.uint8)
    n_p, lab_p = cv2.connectedComponents(m, connectivity=8)
    if n_p <= 2 or not unread.any():
        return m
    n_u, lab_u = cv2.connectedComponents((m | unread).astype(np.uint8), connectivity=8)
    group = np.zeros(n_p, np.int64)  # piece -> its joined region
    group[lab_p[m > 0]] = lab_u[m > 0]
    out = m.copy()
    for g in np.unique(group[1:]):
        members = np.flatnonzero(group == g)
        members = members[members > 0]
        if len(members) < 2:
            continue
        pts = cv2.findNonZero(np.isin(lab_p, members).astype(np.uint8))
        hull = np.zeros_like(m)
        cv2.fillConvexPoly(hull, cv2.convexHull(pts), 1)
        out[(hull > 0) & (lab_u == g) & unread] = 1
    return out


def refine_mask(
    changed: np.ndarray,
    open_px: int,
    close_px: int,
    sigma: float,
    large_component_px: int,
    unread: np.ndarray | None = None,
) -> RefinedMask:
    """Binary opening then closing (elliptical kernels, pixels), a Gaussian of ``sigma`` px and a
    re-threshold at 0.5; keep the largest 8-connected component and count the other large ones.

    Parameters
    ----------
    changed : (H, W) bool ndarray
        The raw change (depth grew), :attr:`autograsp.label.diff.Change.grew`.
    open_px, close_px : int
        Kernel sizes (px) of the opening and closing (``refine.open_px``, ``refine.close_px``); 1 or less
        skips the step.
    sigma : float
        Gaussian sigma (px, ``refine.sigma``); 0 skips it.
    large_component_px : int
        A component of at least this area (px) counts as large: a second object
        (``refine.large_component_cm2`` in px at the pair's depth, ``label.pair.mask_pair``).
    unread : (H, W) bool ndarray, optional
        Pixels without a reading to join through: components joined through them are one
        (:func:`join_through_unread`, after the Gaussian; ``refine.join_unread``). None: not joined.

    Returns
    -------
    RefinedMask
        ``mask``: (H, W) uint8, 1 on the largest 8-connected component; ``area_px`` (int); ``bbox``
        (x0, y0, x1, y1) inclusive px, (-1, -1, -1, -1) when nothing survived; ``n_components`` and
        ``n_large_components`` (int, the kept one included); ``largest_share`` (float in [0, 1], 0 when
        empty); ``refined``: (H, W) uint8, every component.

    Examples
    --------
    With the morphology and the Gaussian off only the component choice is left: the 150 px block is kept,
    the 32 px one counts as large (>= 20 px), the single pixel does not.

    >>> changed = np.zeros((30, 30), bool)
    >>> changed[5:15, 5:20] = True; changed[20:28, 2:6] = True; changed[25, 25] = True
    >>> r = refine_mask(changed, open_px=1, close_px=1, sigma=0.0, large_component_px=20)
    >>> r.area_px, r.bbox, r.n_components, r.n_large_components, round(r.largest_share, 4)
    (150, (5, 5, 19, 14), 3, 2, 0.8197)

    After the opening (whole frame), the rest runs on the bounding box of what survived, padded so the
    closing and the Gaussian see the same neighbourhood as on the whole frame: same result, less work.
    """
    m = changed.astype(np.uint8)
    k = _ellipse(open_px)
    if k is not None:
        m = cv2.morphologyEx(m, cv2.MORPH_OPEN, k)
    H, W = m.shape
    pts = cv2.findNonZero(m)
    refined = np.zeros_like(m)
    if pts is None:
        return RefinedMask(refined.copy(), 0, (-1, -1, -1, -1), 0, 0, 0.0, refined)
    bx, by, bw, bh = cv2.boundingRect(pts)
    pad = close_px + int(np.ceil(4 * sigma)) + 2
    x0, y0, x1, y1 = max(bx - pad, 0), max(by - pad, 0), min(bx + bw + pad, W), min(by + bh + pad, H)
    c = m[y0:y1, x0:x1]
    k = _ellipse(close_px)
    if k is not None:
        c = cv2.morphologyEx(c, cv2.MORPH_CLOSE, k)
    if sigma > 0:
        g = cv2.GaussianBlur(c.astype(np.float32), (0, 0), sigma)
        c = (g > 0.5).astype(np.uint8)
    if unread is not None:
        c = join_through_unread(c, unread[y0:y1, x0:x1])
    refined[y0:y1, x0:x1] = c
    n, labels, stats, _ = cv2.connectedComponentsWithStats(c, connectivity=8)
    if n <= 1:
        return RefinedMask(np.zeros_like(m), 0, (-1, -1, -1, -1), 0, 0, 0.0, refined)
    areas = stats[1:, cv2.CC_STAT_AREA]
    i = int(np.argmax(areas))
    x, y, w, h = (int(v) for v in stats[1 + i, :4])
    mask = np.zeros_like(m)
    mask[y0:y1, x0:x1] = labels == 1 + i
    return RefinedMask(
        mask,
        int(areas[i]),
        (x0 + x, y0 + y, x0 + x + w - 1, y0 + y + h - 1),
        n - 1,
        int((areas >= large_component_px).sum()),
        float(areas[i] / areas.sum()),
        refined,
    )
