"""Height above the support: the third input channel of ``model.input: rgh`` detectors.

An RG-D detector (Chu et al.) sees depth min-max normalised over each view, so what it learns is tied to the
camera: a tilted camera adds a ramp across the view that dwarfs a 2 cm object, and a nearer camera shifts
every value. Height above the support (the dominant plane of the frame: the ground, a table, a bin's floor;
:func:`autograsp.scene.plane.fit_plane`) is the same for an object wherever the camera stands, which is what
a detector trained in simulation needs to meet a real camera (Zeng et al.'s ARC picking nets read
heightmaps above the bin for the same reason).

Encoding (uint16, one value per pixel, stored where the depth PNG would be): 0 = no reading (or no plane
found); else ``1 + round(min(max(h, 0), HEIGHT_MAX_M) / HEIGHT_UNIT_M)`` with ``h`` the height above the plane,
metres (below the plane counts as on it). The network input is then
``NETWORK_FLOOR + (1 - NETWORK_FLOOR) * min(h / HEIGHT_SCALE_M, 1)`` for a reading and 0 without one, so that
the support (about ``NETWORK_FLOOR``) and a hole (0) stay apart.

Conventions: camera frame x right, y down, z forward (m); depth arrays (H, W) float, metres, 0 or NaN = no
reading; intrinsics in px.
"""

from __future__ import annotations

import numpy as np

from autograsp.scene.plane import fit_plane

#: metres per stored unit (0.1 mm, as the depth of most RGB-D datasets)
HEIGHT_UNIT_M = 1e-4
#: heights are stored up to this (m): far above any object a parallel-jaw gripper takes from a pile
HEIGHT_MAX_M = 1.0
#: the network channel reaches 1 at this height (m): the tallest objects of the simulated piles (a cup 9 cm,
#: a log 8.4 cm across) stay below it
HEIGHT_SCALE_M = 0.15
#: network value of a reading on the support (a hole is 0)
NETWORK_FLOOR = 0.05


def height_map(depth_m: np.ndarray, fx: float, fy: float, cx: float, cy: float) -> np.ndarray | None:
    """Height of every pixel's reading above the frame's support plane.

    Parameters
    ----------
    depth_m : (H, W) float ndarray
        Depth, metres (0 or NaN = no reading).
    fx, fy, cx, cy : float
        Pinhole intrinsics of the depth image, px.

    Returns
    -------
    (H, W) float32 ndarray, metres along the plane's normal toward the camera (negative below it), NaN where
    there is no reading; None where no plane can be fitted (fewer than 100 readings).

    A floor 1 m below a camera looking straight down, with a 5 cm block on it:

    >>> z = np.full((120, 160), 1.0, np.float32); z[40:80, 50:100] = 0.95; z[0, 0] = 0
    >>> h = height_map(z, 100.0, 100.0, 80.0, 60.0)
    >>> round(float(h[60, 75]), 3), round(float(h[10, 10]), 3), bool(np.isnan(h[0, 0]))
    (0.05, 0.0, True)
    """
    z = np.nan_to_num(np.asarray(depth_m, np.float32), nan=0.0, posinf=0.0, neginf=0.0)
    plane = fit_plane(z, fx, fy, cx, cy)
    if plane is None:
        return None
    n, d = plane
    H, W = z.shape
    u = (np.arange(W, dtype=np.float64) - cx) / fx
    v = (np.arange(H, dtype=np.float64) - cy) / fy
    # h = n . X + d with X = z (u, v, 1): per pixel, z times the ray's component along n
    along = n[0] * u[None, :] + n[1] * v[:, None] + n[2]
    h = (z * along + d).astype(np.float32)
    h[z <= 0] = np.nan
    return h


def height_units(depth_m: np.ndarray, fx: float, fy: float, cx: float, cy: float) -> np.ndarray:
    """The stored encoding (module docstring) of :func:`height_map`: (H, W) uint16, 0 = no reading.

    >>> z = np.full((120, 160), 1.0, np.float32); z[40:80, 50:100] = 0.95; z[0, 0] = 0
    >>> u = height_units(z, 100.0, 100.0, 80.0, 60.0)
    >>> int(u[60, 75]), int(u[10, 10]), int(u[0, 0])
    (501, 1, 0)
    """
    return units_of_height(height_map(depth_m, fx, fy, cx, cy), np.shape(depth_m))


def units_of_height(h: np.ndarray | None, shape: tuple[int, ...]) -> np.ndarray:
    """:func:`height_units` of a height map already computed (:func:`height_map`'s result; None = no plane:
    all 0, of ``shape``), so that a caller that needs the heights too fits the plane once.

    >>> units_of_height(np.array([[0.0, 0.05, np.nan]], np.float32), (1, 3)).tolist(), units_of_height(None, (1, 2)).tolist()
    ([[1, 501, 0]], [[0, 0]])
    """
    if h is None:
        return np.zeros(shape, np.uint16)
    out = 1 + np.round(np.clip(np.nan_to_num(h, nan=0.0), 0.0, HEIGHT_MAX_M) / HEIGHT_UNIT_M)
    return np.where(np.isnan(h), 0, out).astype(np.uint16)


def network_channel(units: np.ndarray) -> np.ndarray:
    """Stored height units -> the network's third channel, float32 in [0, 1] (module docstring).

    >>> network_channel(np.array([0, 1, 751, 1501, 3001], np.uint16)).round(3).tolist()
    [0.0, 0.05, 0.525, 1.0, 1.0]
    """
    u = np.asarray(units)
    h = (u.astype(np.float32) - 1) * np.float32(HEIGHT_UNIT_M)
    val = np.float32(NETWORK_FLOOR) + np.float32(1 - NETWORK_FLOOR) * np.clip(h / np.float32(HEIGHT_SCALE_M), 0, 1)
    return np.where(u > 0, val, np.float32(0)).astype(np.float32)
