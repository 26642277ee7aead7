"""Automatic grasp labels from two consecutive depth frames: difference, refinement, spine, rectangles."""

from autograsp.label.diff import Change, depth_change_metric, depth_change_paper
from autograsp.label.proposals import grasp_rects
from autograsp.label.refine import RefinedMask, refine_mask
from autograsp.label.spine import Spine, fit_spine

__all__ = [
    "Change",
    "depth_change_metric",
    "depth_change_paper",
    "refine_mask",
    "RefinedMask",
    "fit_spine",
    "Spine",
    "grasp_rects",
]
