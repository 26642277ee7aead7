"""Scene geometry from depth: the support plane, heights above it, the workspace, the covered check, 3-D grasps."""
