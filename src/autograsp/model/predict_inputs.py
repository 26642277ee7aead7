"""What ``autograsp predict`` checks before it works: output paths, image sizes, depth encoding, intrinsics,
the number of views. Each check raises :class:`~autograsp.io.errors.BadInput` ``<file>: <reason>``, which the
CLI turns into ``error: ...`` and exit status 2 with nothing written.

Kept apart from :mod:`autograsp.model.predict` (the detector and its settings): these are checks of files
and flags, the same whatever the detector.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from autograsp.io.errors import BadInput

#: px per image at most (RGB or depth). A 40 MP frame is above every depth camera's and an 8K (33 MP)
#: colour frame; decoded with its float depth and working copies it takes ~1 GB. A 20000 x 20000 PNG
#: (400 MP) took 3.4 GB before this cap.
MAX_PIXELS = 40_000_000
#: views one ``--view frame`` prediction may plan (all view scales together). A network view takes
#: 0.1-0.5 s on a CPU, so 400 views are a minute or more; a frame at the trained metric scale needs
#: a few to a few dozen. Normalised intrinsics (fx = 0.9) planned 757,770 views.
MAX_VIEWS = 400
#: fx and fy must lie within these multiples of the image's larger side (px). A 150 degree wide-angle lens
#: has f = 0.13 x its width, a 5 degree telephoto 11 x; intrinsics outside are normalised (fx ~ 1) or in
#: other units, and give views of absurd size.
FOCAL_RANGE = (0.1, 20.0)
#: what ``--overlay`` can write (the image format follows the suffix)
OVERLAY_SUFFIXES = (".png", ".jpg", ".jpeg")


def check_output_paths(out: Path, overlay: Path | None) -> None:
    """``--out`` must be a file path (not a folder), ``--overlay`` a .png/.jpg path other than OUT."""
    for p, what in ((out, "--out"), (overlay, "--overlay")):
        if p is None:
            continue
        if p.is_dir():
            raise BadInput(f"{p}: {what} is a folder; give a file name")
        if any(q.exists() and not q.is_dir() for q in p.parents):
            raise BadInput(f"{p}: {what} lies below a file, not a folder")
    if overlay is not None:
        if overlay.suffix.lower() not in OVERLAY_SUFFIXES:
            raise BadInput(
                f"{overlay}: --overlay must end in {', '.join(OVERLAY_SUFFIXES)} (the image format), "
                f"got {overlay.suffix or 'no suffix'!r}"
            )
        if Path(overlay).resolve() == Path(out).resolve():
            raise BadInput(f"{overlay}: --overlay and --out name the same file")


def image_size(path: Path, what: str) -> tuple[int, int] | None:
    """(width, height) px from the file's header, without decoding (PNG's IHDR, else Pillow's header); None
    for a missing file (the reader then says what is wrong with it)."""
    from autograsp.io.images import png_header

    path = Path(path)
    if not path.is_file():
        return None
    with open(path, "rb") as f:
        head = f.read(8)
    if head == b"\x89PNG\r\n\x1a\n":
        h = png_header(path, what)
        return h.width, h.height
    from PIL import Image, UnidentifiedImageError

    Image.MAX_IMAGE_PIXELS = None  # our own cap below, with a message naming the file
    try:
        with Image.open(path) as im:
            return im.size
    except (UnidentifiedImageError, OSError):
        return None  # not an image Pillow knows: the reader (OpenCV) says what is wrong with it


def check_pixels(image: Path, depth: Path | None) -> None:
    """Refuse an RGB or depth image of more than :data:`MAX_PIXELS` px, from its header."""
    for p, what in ((image, "RGB image"), (depth, "depth image")):
        if p is None:
            continue
        size = image_size(p, what)
        if size is None:
            continue
        w, h = size
        if w * h > MAX_PIXELS:
            raise BadInput(
                f"{p}: {what} of {w}x{h} = {w * h / 1e6:.0f} MP, more than the {MAX_PIXELS / 1e6:.0f} MP "
                "predict reads (autograsp.model.predict_inputs.MAX_PIXELS); scale it down"
            )


def check_camera(cam, camera: Path, depth: Path | None) -> None:
    """Plausible intrinsics (:data:`FOCAL_RANGE`) and a depth PNG whose bit depth camera.json explains.

    8-bit depth needs camera.json's ``depth_encoding`` ``linear8`` (as ingest requires): read as 16-bit
    units it would put a 0.343 m scene at 0.085 m.
    """
    lo, hi = FOCAL_RANGE
    side = max(cam.width, cam.height)
    for k in ("fx", "fy"):
        f = getattr(cam, k)
        if not (lo * side <= f <= hi * side):
            raise BadInput(
                f"{camera}: {k} = {f:g} px is not within {lo:g}-{hi:g} x the image's {side} px side "
                f"({lo * side:g}-{hi * side:g} px); intrinsics must be in pixels, not normalised"
            )
    if depth is None or not Path(depth).is_file():
        return
    from autograsp.io.images import png_header

    with open(depth, "rb") as f:
        is_png = f.read(8) == b"\x89PNG\r\n\x1a\n"
    linear8 = (cam.depth_encoding or {}).get("depth_encoding") == "linear8"
    if is_png and png_header(depth, "depth image").bit_depth == 8 and not linear8:
        raise BadInput(
            f"{depth}: 8-bit depth, but {camera} has no depth_encoding linear8 (8-bit depth needs "
            "camera.json's depth_encoding linear8, io/depthcodec.py, as ingest requires)"
        )


def _tiles(length: int, side: float, overlap: float = 0.25) -> int:
    """How many tiles :func:`autograsp.model.tiles.tile_centres` puts along an axis (without building them)."""
    if side >= length:
        return 1
    return math.ceil((length - side) / (side * (1 - overlap))) + 1


def check_view_count(det, width: int, height: int, depth_m: np.ndarray | None, cam, view: str, scales) -> None:
    """Refuse a ``view="frame"`` prediction that would plan more than :data:`MAX_VIEWS` views.

    Counted as :meth:`autograsp.model.predict.Detector.views` tiles the whole frame, for every view scale
    (the workspace's region is a part of the frame, so this is an upper bound of what would run).
    """
    if view != "frame":
        return
    from autograsp.model import tiles as T

    z = T.scene_depth_m(depth_m) if cam is not None else None
    trained = det.cfg.input_m_per_px
    base = (
        T.view_side_px(det.cfg.size, trained, z, cam.fx)
        if z is not None and trained is not None
        else float(det.cfg.crop_px)
    )
    n = 0
    for s in scales:
        side = base * float(s)
        if not side > 0:
            raise BadInput(f"view side {side:g} px: expected > 0 (view scale {s:g})")
        n += _tiles(width, side) * _tiles(height, side)
    if n > MAX_VIEWS:
        raise BadInput(
            f"--view frame: {n} views of {base * min(scales):.3g} px on a {width}x{height} image, more "
            f"than the {MAX_VIEWS} predict runs (autograsp.model.predict_inputs.MAX_VIEWS); check the "
            "camera's fx and --view-scales"
        )
