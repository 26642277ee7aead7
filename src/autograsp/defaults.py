"""Library defaults of the labelling blocks, for use without params.yaml (the CLI, tests).

The values match params.yaml; params.yaml wins where given.
"""

DEFAULTS = {
    "diff": dict(method="metric", min_m=0.004, a=0.004, b=0.0, c=0.0, paper_threshold=8),
    "refine": dict(open_px=5, close_px=7, sigma=1.0, large_component_px=1500),
    "grasps": dict(per_object=10, spread=0.2, end_margin=0.1, open_margin=0.3, jaw_width_m=0.04, jaw_width_px=12,
                   skeleton_scale=0.5),
    "qa": dict(min_area_px=500, max_area_px=20000, max_large_components=1, max_outside_change=0.1,
               max_shrunk_share=0.004, min_skeleton_px=25, min_elongation=1.3, max_opening_dev=0.6,
               min_largest_share=0.75),
}
