"""Grasp label files of other tools: export our kept auto labels, import a person's labels back.

Our rectangles (``rect.COLUMNS``) are ``x, y, theta, w, h``: centre in pixels (x right, y down, origin
at the top-left pixel's centre); ``theta`` the gripper's closing axis in degrees from +x toward +y,
wrapped to [-90, 90); ``h`` the opening along the closing axis; ``w`` the jaw extent, both pixels.

One module per format, each documenting that format's conventions and how they map to ours:

================  ==========================================  ===================  ======
name              file                                        module               import
================  ==========================================  ===================  ======
``cornell``       ``<split>/<seq>/NNNN.txt``, 4 corners       :mod:`.cornell`      yes
``jacquard``      ``<split>/<seq>/NNNN_grasps.txt``           :mod:`.jacquard`     yes
``coco``          ``annotations.json``, rotated boxes         :mod:`.coco`         no
``cvat``          ``annotations.xml``, CVAT for images 1.1    :mod:`.cvat`         yes
``labelstudio``   ``tasks.json``, Label Studio tasks          :mod:`.labelstudio`  yes
================  ==========================================  ===================  ======

:func:`export_labels` writes the rectangles of the pairs QA kept (CVAT and Label Studio take them as
pre-annotations); :func:`import_labels` turns a tool's file into ``labels_manual/NNNN.txt`` of one
recording, our manual labels. A new format is one module here holding ``FORMAT`` (a
:class:`PerFrameFormat` or :class:`DatasetFormat`) plus its test: the registry finds it
(:mod:`._registry`) and the CLI lists it.
"""

from autograsp.io.labelformats._base import (
    DatasetFormat,
    FrameLabels,
    ImageLabels,
    LabelFormat,
    PerFrameFormat,
    from_tool_boxes,
    to_tool_boxes,
)
from autograsp.io.labelformats._exchange import (
    GRASP_COLUMNS,
    QA_COLUMNS,
    check_columns,
    export_labels,
    frame_number,
    import_labels,
    in_recording,
    kept_frames,
    read_labels,
)
from autograsp.io.labelformats._registry import formats, get, names
from autograsp.io.labelformats.coco import coco_dataset
from autograsp.io.labelformats.cornell import (
    ABS_TOL_PX,
    ANGLE_TOL_DEG,
    SIDE_TOL,
    format_cornell,
    read_cornell,
    rectangle_defect,
    write_cornell,
)
from autograsp.io.labelformats.jacquard import (
    format_jacquard,
    from_jacquard,
    read_jacquard,
    to_jacquard,
    write_jacquard,
)

#: every format ``export labels`` writes, and those ``import labels`` reads (sorted names)
FORMATS = names()
IMPORT_FORMATS = names(importable=True)

__all__ = [
    "ABS_TOL_PX",
    "ANGLE_TOL_DEG",
    "FORMATS",
    "GRASP_COLUMNS",
    "IMPORT_FORMATS",
    "QA_COLUMNS",
    "SIDE_TOL",
    "DatasetFormat",
    "FrameLabels",
    "ImageLabels",
    "LabelFormat",
    "PerFrameFormat",
    "check_columns",
    "coco_dataset",
    "export_labels",
    "format_cornell",
    "format_jacquard",
    "formats",
    "frame_number",
    "from_jacquard",
    "from_tool_boxes",
    "get",
    "import_labels",
    "in_recording",
    "kept_frames",
    "names",
    "read_cornell",
    "read_jacquard",
    "read_labels",
    "rectangle_defect",
    "to_jacquard",
    "to_tool_boxes",
    "write_cornell",
    "write_jacquard",
]
