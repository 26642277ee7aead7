"""autograsp: grasp-detection training data from RGB-D recordings of a pile being cleared.

Conventions (docs/design.md section 4): pixels with x right, y down; depth in metres; a grasp is
``x, y, theta, w, h`` with ``theta`` the closing axis in degrees from +x toward +y, wrapped to [-90, 90),
``h`` the opening along the closing axis and ``w`` the extent along the jaws, both in pixels.
"""

__version__ = "0.1.0"
