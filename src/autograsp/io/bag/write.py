"""A bag -> one recording folder (``camera.json``, ``rgb/NNNN.png``, ``depth/NNNN.png``), all or nothing."""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np

from autograsp.io.atomic import check_out_dir, staged_dir
from autograsp.io.bag.pairing import MAX_PAIR_DT_S
from autograsp.io.bag.streams import read_bag_streams
from autograsp.io.camera import write_camera
from autograsp.io.errors import BadInput
from autograsp.io.images import write_depth, write_rgb
from autograsp.io.outguard import check_out
from autograsp.io.keyframes import CHANGE_THRESH_M, MIN_CHANGED_SHARE, NOISE_K, KeyframeSelector


def import_bag(
    bag_path,
    out_seq_dir,
    settle_s: float | None,
    rgb_topic: str | None = None,
    depth_topic: str | None = None,
    info_topic: str | None = None,
    depth_scale_m: float = 0.001,
    force: bool = False,
    *,
    change_thresh_m: float = CHANGE_THRESH_M,
    min_changed_share: float = MIN_CHANGED_SHARE,
    noise_k: float = NOISE_K,
    max_pair_dt_s: float = MAX_PAIR_DT_S,
) -> int:
    """Convert a bag into ``out_seq_dir/{camera.json, rgb/NNNN.png, depth/NNNN.png}``.

    With ``settle_s`` only the keyframes are written (one per stable state of the pile, see
    :mod:`autograsp.io.keyframes`); with ``settle_s=None`` every colour/depth pair is. The sequence
    is written into a temporary sibling folder and renamed into place at the end
    (:func:`autograsp.io.atomic.staged_dir`), so a failure leaves nothing half-written; an existing
    non-empty ``out_seq_dir`` is refused unless ``force`` (then it is replaced).

    Parameters
    ----------
    bag_path : path
        ROS 1 ``.bag`` file (RealSense included) or ROS 2 bag folder.
    out_seq_dir : path
        The sequence folder to write, e.g. ``data/mine/train/seq01``.
    settle_s : float or None
        Seconds the depth must stay unchanged for a state to count as stable; None = all frames.
    rgb_topic, depth_topic, info_topic : str, optional
        As in :func:`~autograsp.io.bag.streams.read_bag_streams`.
    depth_scale_m : float
        Metres per unit of the written uint16 depth PNGs (> 0).
    force : bool
        Replace a non-empty ``out_seq_dir``.
    change_thresh_m, min_changed_share, noise_k
        Keyframe rule, see :class:`~autograsp.io.keyframes.KeyframeSelector`.
    max_pair_dt_s : float
        Colour/depth pairing tolerance, seconds.

    Returns
    -------
    int
        Number of frames written.
    """
    if not depth_scale_m > 0:
        raise BadInput(f"depth_scale_m must be positive, got {depth_scale_m}")
    check_out_dir(out_seq_dir, force)
    check_out(out_seq_dir, inputs=[bag_path], may_be_recording=True)
    try:
        sel = KeyframeSelector(settle_s, change_thresh_m, min_changed_share, noise_k) if settle_s is not None else None
    except ValueError as e:
        raise BadInput(str(e)) from e
    streams = read_bag_streams(bag_path, rgb_topic, depth_topic, info_topic, max_pair_dt_s)
    lost = DepthLoss(depth_scale_m)
    with staged_dir(out_seq_dir, force) as tmp:
        n = 0
        for t, rgb, depth in streams.frames():
            if sel is not None and not sel.update(t, depth):
                continue
            write_rgb(tmp / "rgb" / f"{n:04d}.png", rgb)
            write_depth(tmp / "depth" / f"{n:04d}.png", depth, depth_scale_m)
            lost.add(depth)
            n += 1
        if n == 0:
            raise BadInput(
                f"{streams.path}: the depth never stayed unchanged for {settle_s} s; "
                f"no keyframe (try a shorter --settle)"
            )
        write_camera(tmp / "camera.json", replace(streams.camera, depth_scale_m=float(depth_scale_m)))
    lost.warn(out_seq_dir)
    return n


#: share of a bag's depth readings that, written as 0 (nearer than half a unit) or 65535 (beyond the
#: uint16 range), makes import warn: more than half of them means --depth-scale does not fit the sensor
LOST_DEPTH_WARN_SHARE = 0.5


class DepthLoss:
    """Counts the valid depth readings (finite, > 0 m) that ``write_depth`` at ``scale_m`` metres per unit
    turns into 0 (no reading) or clips to 65535, and warns (``UserWarning``) when they are most of them."""

    def __init__(self, scale_m: float):
        self.scale_m, self.valid, self.zero, self.saturated = float(scale_m), 0, 0, 0

    def add(self, depth_m) -> None:
        """One frame's depth, metres (0 or NaN: no reading)."""
        d = np.asarray(depth_m, dtype=np.float64)
        v = d[np.isfinite(d) & (d > 0)] / self.scale_m
        self.valid += v.size
        self.zero += int((np.round(v) == 0).sum())
        self.saturated += int((v > 65535).sum())

    def warn(self, where) -> None:
        """Warn naming ``where`` when more than :data:`LOST_DEPTH_WARN_SHARE` of the readings were lost."""
        if not self.valid:
            return
        for n, what in (
            (self.zero, "written as 0 (no reading): the scale is too coarse"),
            (self.saturated, "clipped to 65535 (saturated): the scale is too fine"),
        ):
            if n / self.valid > LOST_DEPTH_WARN_SHARE:
                warnings.warn(
                    f"{where}: --depth-scale {self.scale_m:g} m per unit: {100 * n / self.valid:.0f} % "
                    f"of the depth readings {what}",
                    UserWarning,
                    stacklevel=3,
                )
