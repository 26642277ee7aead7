"""Geometry core: grasp rectangles, frame keys, seeded generators, exact arithmetic, the view transforms."""
