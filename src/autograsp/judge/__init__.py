"""Judging against the simulation's truth: object shapes, reference rectangles, grasp validity, label quality."""
