"""The dominant plane of a depth frame (the support: the ground, a table, a bin's floor), by RANSAC.

Used by the detector's height channel (:mod:`autograsp.scene.height`). Conventions: camera frame x right, y down,
z forward (m); a plane is ``(n, d)``
with unit normal ``n`` towards the camera and height ``h(X) = n . X + d`` (m, positive on the camera's side).
Depth arrays are (H, W) float32 in metres, 0 = no reading.
"""

from __future__ import annotations

import numpy as np

from autograsp.io.camera import Camera


def backproject(depth: np.ndarray, mask: np.ndarray, fx: float, fy: float, cx: float, cy: float) -> np.ndarray:
    """Camera-frame points (N, 3), m, of the pixels of ``mask`` with a reading, in row-major pixel order
    (:meth:`autograsp.io.camera.Camera.backproject`)."""
    v, u = np.nonzero(mask & (depth > 0))
    cam = Camera(depth.shape[1], depth.shape[0], fx, fy, cx, cy)
    return cam.backproject(u, v, depth[v, u].astype(np.float64)).reshape(-1, 3)


def fit_plane(
    depth: np.ndarray,
    fx: float,
    fy: float,
    cx: float,
    cy: float,
    inlier_m: float = 0.006,
    iterations: int = 200,
    stride: int = 4,
    seed: int = 0,
) -> tuple[np.ndarray, float] | None:
    """The dominant plane of a depth frame (the support: the ground, a table, a bin's floor), by RANSAC.

    Parameters
    ----------
    depth : (H, W) float32
        Depth, m (0 = no reading).
    fx, fy, cx, cy : float
        Pinhole intrinsics, px.
    inlier_m : float
        A point within this distance of a candidate plane supports it, m.
    iterations : int
        RANSAC draws of three points (a fixed seed: the same frame gives the same plane).
    stride : int
        Every ``stride``-th pixel in each direction is used.
    seed : int
        Seed of the draws.

    Returns
    -------
    (n, d): unit normal (3,) towards the camera and offset (m), refined by least squares on the inliers;
    None where fewer than 100 pixels have a reading.

    Examples
    --------
    A floor 1 m below a camera looking straight down, with a 5 cm block on it:

    >>> z = np.full((120, 160), 1.0, np.float32); z[40:80, 50:100] = 0.95
    >>> n, d = fit_plane(z, 100.0, 100.0, 80.0, 60.0)
    >>> [round(float(v), 3) + 0.0 for v in n], round(d, 3)
    ([0.0, 0.0, -1.0], 1.0)
    """
    sub = np.zeros(depth.shape, bool)
    sub[::stride, ::stride] = True
    X = backproject(depth, sub, fx, fy, cx, cy)
    if len(X) < 100:
        return None
    rng = np.random.default_rng(seed)
    best, best_n = None, -1
    for _ in range(iterations):
        a, b, c = X[rng.choice(len(X), 3, replace=False)]
        n = np.cross(b - a, c - a)
        norm = np.linalg.norm(n)
        if norm < 1e-12:
            continue
        n = n / norm
        inl = np.abs((X - a) @ n) < inlier_m
        k = int(np.count_nonzero(inl))
        if k > best_n:
            best, best_n = inl, k
    if best is None:
        return None
    P = X[best]
    c = P.mean(axis=0)
    n = np.linalg.svd(P - c, full_matrices=False)[2][-1]
    d = -float(n @ c)
    if d < 0:  # the camera (the origin) lies on the positive side
        n, d = -n, -d
    return n, d
