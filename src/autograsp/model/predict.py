"""Inference: ``Detector.load(path).predict(rgb, depth=None, camera=None)`` -> grasps for a robot."""

from __future__ import annotations

import dataclasses
import json
import logging
import pickle
import warnings
from pathlib import Path

import numpy as np
import torch

from autograsp.core import rect as R
from autograsp.core.views import centre_transform, unwarp_rects, warp_image
from autograsp.config.core import ParamsError
from autograsp.config.inference import CHECKPOINT_KEY, LEGACY, ONNX_KEY, InferenceParams, settings_from
from autograsp.scene.covered import covered
from autograsp.scene.height import height_map, units_of_height
from autograsp.io.camera import Camera
from autograsp.io.images import BadInput
from autograsp.model.data import image_tensor
from autograsp.model import tiles as T
from autograsp.model.detector import DetectorConfig, build_detector
from autograsp.scene.grasp3d import grasp_3d
from autograsp.scene.workspace import footprint_of_height, inside

log = logging.getLogger("autograsp.predict")


INFERENCE_PAD = 16
"""px: a loaded Faster R-CNN pads its view to a multiple of this, the C4 backbone's stride, where torchvision
pads to 32 for feature pyramids (training keeps 32): a 227 px view becomes 240 px, not 256, 12 % fewer pixels
for the backbone. The padding lies outside the view, so only the features at its right and bottom edges see
another border: 96.6 % valid against 96.4 % at seed 0 (``tools/reevaluate.py``, docs/results.md)."""


def _weights_only_reason(e: Exception) -> str:
    """The line of torch's weights-only refusal that says what was refused."""
    lines = [ln.strip() for ln in str(e).splitlines() if ln.strip()]
    for ln in lines:
        if "GLOBAL" in ln or "Unsupported" in ln:
            return ln
    return lines[-1] if lines else type(e).__name__


def read_checkpoint(path) -> dict:
    """Load a checkpoint written by ``model.train.save_checkpoint`` without running any code in it.

    ``torch.load(weights_only=True)``: tensors, numbers, strings and plain containers only; a pickled model
    or a crafted payload is refused before anything in it is called.

    Returns
    -------
    dict
        At least ``config`` (dict, DetectorConfig fields, optionally ``depth_scale_m``) and ``state_dict``.

    Raises
    ------
    BadInput
        Missing file, not a torch file, a file holding other Python objects, or one without ``config`` /
        ``state_dict``; the message names the file and the reason.
    """
    path = Path(path)
    if not path.is_file():
        raise BadInput(f"{path}: missing model file")
    with open(path, "rb") as f:
        head = f.read(4)
    # torch.save writes a zip archive; torch's legacy format is a pickle (protocol byte 0x80 first)
    if not (head.startswith(b"PK\x03\x04") or head[:1] == b"\x80"):
        raise BadInput(f"{path}: not a torch checkpoint ({'empty file' if not head else 'not a zip or pickle'})")
    try:
        with warnings.catch_warnings():  # torch's note on a pickle protocol it did not write: the refusal says it
            warnings.filterwarnings("ignore", message="Detected pickle protocol", category=UserWarning)
            ck = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as e:
        raise BadInput(
            f"{path}: refused, not a plain autograsp checkpoint: it holds something other than "
            f"tensors and plain data, which is never unpickled ({_weights_only_reason(e)})"
        ) from e
    except Exception as e:  # torch raises EOFError, KeyError, RuntimeError ... on files that are not its own
        raise BadInput(f"{path}: not a torch checkpoint ({type(e).__name__}: {str(e)[:200] or 'empty file'})") from e
    if not isinstance(ck, dict):
        raise BadInput(f"{path}: not an autograsp checkpoint (holds a {type(ck).__name__}, expected a dict)")
    missing = [k for k in ("config", "state_dict") if k not in ck]
    if missing:
        raise BadInput(
            f"{path}: not an autograsp checkpoint, missing key(s) {', '.join(missing)} "
            "(expected the dict written by model.train.save_checkpoint)"
        )
    if not isinstance(ck["config"], dict) or not isinstance(ck["state_dict"], dict):
        raise BadInput(f"{path}: 'config' and 'state_dict' must be dicts")
    return ck


def depth_units(depth_m: np.ndarray, depth_scale_m: float) -> np.ndarray:
    """Metres -> the uint16 units the network was trained on (value = round(metres / depth_scale_m)).

    Parameters
    ----------
    depth_m : (H, W) float array
        Depth in metres; 0, NaN and infinity mean no reading (-> 0).
    depth_scale_m : float
        Metres per unit of the training data's depth (the recordings' camera.json ``depth_scale_m``).

    Returns
    -------
    (H, W) uint16, 0 = no reading, clipped to 65535.
    """
    d = np.asarray(depth_m, dtype=np.float64)
    d = np.where(np.isfinite(d), d, 0.0)
    if (d < 0).any():
        raise BadInput(f"depth has negative values (min {d.min():.3g} m); expected metres, 0 = no reading")
    return np.clip(np.round(d / depth_scale_m), 0, 65535).astype(np.uint16)


def check_frame(
    rgb: np.ndarray,
    depth: np.ndarray | None = None,
    camera: Camera | None = None,
    names: tuple[str, str, str] = ("the RGB image", "the depth image", "the camera"),
) -> None:
    """Refuse an RGB / depth / camera triple that do not describe the same pixels.

    ``rgb`` must be (H, W, 3) uint8; ``depth`` (H, W) (registered to it); ``camera`` W x H. ``names`` (RGB,
    depth, camera: file names where known) go into the BadInput message with the sizes found.
    """
    n_rgb, n_depth, n_cam = names
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise BadInput(f"{n_rgb}: expected (H, W, 3) uint8 RGB, got {rgb.dtype} {rgb.shape}")
    H, W = rgb.shape[:2]
    if depth is not None:
        depth = np.asarray(depth)
        if depth.ndim != 2 or depth.shape != (H, W):
            size = f"{depth.shape[1]}x{depth.shape[0]}" if depth.ndim == 2 else f"shape {depth.shape}"
            raise BadInput(
                f"{n_depth}: depth is {size} but {n_rgb} is {W}x{H} (depth must be registered to "
                "the RGB image, same size)"
            )
    if camera is not None and (camera.width, camera.height) != (W, H):
        raise BadInput(f"{n_cam}: camera is {camera.width}x{camera.height} but {n_rgb} is {W}x{H}")


def _config(path: Path, conf: dict) -> DetectorConfig:
    """A file's stored config dict -> DetectorConfig; ``depth_scale_m`` None where the file does not record
    it (older files: rgd prediction is then refused rather than guessed). Raises BadInput naming the file."""
    if "depth_scale_m" in conf:
        scale = conf["depth_scale_m"]
        if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not np.isfinite(scale) or scale <= 0:
            raise BadInput(f"{path}: config depth_scale_m must be a positive number, found {scale!r}")
    mpp = conf.get("input_m_per_px")
    if mpp is not None and (
        isinstance(mpp, bool) or not isinstance(mpp, (int, float)) or not np.isfinite(mpp) or mpp <= 0
    ):
        raise BadInput(f"{path}: config input_m_per_px must be a positive number or null, found {mpp!r}")
    try:
        cfg = DetectorConfig.from_dict(conf)
    except (TypeError, ValueError, KeyError) as e:
        raise BadInput(f"{path}: config does not describe a detector ({type(e).__name__}: {e})") from e
    if "depth_scale_m" not in conf:  # unknown, not DetectorConfig's default
        cfg = dataclasses.replace(cfg, depth_scale_m=None)
    return cfg


class _Frame:
    """One frame being predicted on: its arrays and its height above the support plane, fitted once (one
    RANSAC fit, whoever asks first)."""

    def __init__(self, rgb: np.ndarray, depth: np.ndarray | None, camera: Camera | None):
        self.rgb, self.depth, self.camera = rgb, depth, camera
        self._heights: list = []

    def heights(self):
        if not self._heights:
            c = self.camera
            self._heights.append(height_map(self.depth, c.fx, c.fy, c.cx, c.cy))
        return self._heights[0]


def _covered_scan(fr: _Frame, st: InferenceParams, info: dict):
    """What the check that something lies on a candidate's object needs: (depth with NaN as 0 (m), the scan's
    length (px), heights above the support with ``covered_end="support"`` else None), or None when the check
    is off (``covered_rise_m`` 0, or no depth). The scan runs ``covered_scan_m`` at the frame's median reading
    (the views' scene depth unless some readings are inf), half the frame's longer side without a camera."""
    if not (st.covered_rise_m > 0 and fr.depth is not None):
        return None
    H, W = fr.rgb.shape[:2]
    z = np.nan_to_num(np.asarray(fr.depth, float), nan=0.0)
    above = fr.heights() if st.covered_end == "support" and fr.camera is not None else None
    scan_px = max(H, W) / 2
    if fr.camera is not None:
        zmed = info["scene_depth_m"]
        if zmed is None or np.isinf(fr.depth).any():
            zmed = float(np.median(z[z > 0])) if np.any(z > 0) else 0.0
        if zmed > 0:
            scan_px = st.covered_scan_m * fr.camera.fx / zmed
    return z, scan_px, above


def _grasp_dict(g: np.ndarray, score, cls, depth, camera) -> dict:
    """One grasp as :meth:`Detector.predict` returns it (px and degrees; with depth and camera the 3-D fields
    of :func:`autograsp.scene.grasp3d.grasp_3d`)."""
    d = dict(
        x=float(g[0]),
        y=float(g[1]),
        theta=float(g[2]),
        w=float(g[3]),
        h=float(g[4]),
        score=float(score),
        angle_class=int(cls),
    )
    if depth is not None and camera is not None:
        d.update(grasp_3d(g, depth, camera) or {})
    return d


_SAID_LEGACY: set[str] = set()  # model files already said to carry no settings (said once per process)


def _settings(path: Path, stored) -> InferenceParams:
    """A model file's stored inference settings (dict or None) -> InferenceParams, :data:`LEGACY` where it
    has none (said once per file). BadInput naming the file for settings that are not a valid block."""
    try:
        settings = settings_from(stored, str(path))
    except ParamsError as e:
        raise BadInput(str(e)) from e
    if stored is None and str(path) not in _SAID_LEGACY:
        _SAID_LEGACY.add(str(path))
        log.warning(
            "%s carries no inference settings (written before they travelled with the model, or the "
            "training stage's weights): the defaults (view %s, covered_end %s, workspace %s, "
            "view_scales %s, threshold %g)",
            path,
            LEGACY.view,
            LEGACY.covered_end,
            LEGACY.workspace,
            list(LEGACY.view_scales),
            LEGACY.score_threshold,
        )
    return settings


def onnx_settings(session) -> dict | None:
    """The inference settings stored in an ONNX Runtime session's model metadata (:data:`ONNX_KEY`), None
    without them. Raises ParamsError for metadata that is not a JSON mapping."""
    raw = session.get_modelmeta().custom_metadata_map.get(ONNX_KEY)
    if raw is None:
        return None
    try:
        value = json.loads(raw)
    except (ValueError, RecursionError) as e:
        raise ParamsError(f"metadata {ONNX_KEY} is not JSON ({type(e).__name__})") from e
    return value


class Detector:
    """A trained detector. ``cfg.depth_scale_m``: metres per unit of the depth it was trained on; rgd models
    need it to convert the metres ``predict`` takes. ``load`` sets it to None for a checkpoint that does not
    record it (older files), and rgd prediction is then refused rather than guessed.

    ``settings``: how it runs (:class:`autograsp.config.inference.InferenceParams`), the model file's own
    (the ``inference`` block it was evaluated with) or, for a file without them, :data:`~autograsp.config.
    inference.LEGACY`; ``settings_from_file`` says which."""

    def __init__(
        self,
        model,
        cfg: DetectorConfig,
        device="cpu",
        source: str = "this detector",
        settings: InferenceParams = LEGACY,
        settings_from_file: bool = False,
    ):
        self.model, self.cfg, self.device = model.eval(), cfg, torch.device(device)
        self.source = source  # the checkpoint file, for messages
        self.settings, self.settings_from_file = settings, settings_from_file

    @property
    def depth_scale_m(self) -> float | None:
        return self.cfg.depth_scale_m

    @classmethod
    def load(cls, path, device: str = "cpu") -> "Detector":
        """Load a checkpoint of ``model.train.save_checkpoint`` (see ``read_checkpoint``), or an ``.onnx`` file
        of ``autograsp export model`` (run by ONNX Runtime on the CPU, :mod:`autograsp.model.onnx`). Raises
        BadInput naming the file."""
        path = Path(path)
        if path.suffix.lower() == ".onnx":
            from autograsp.model.onnx import load_onnx

            net, conf = load_onnx(path)
            try:
                stored = onnx_settings(net.session)
            except ParamsError as e:
                raise BadInput(f"{path}: {e}") from e
            settings = _settings(path, stored)
            return cls(
                net,
                _config(path, conf),
                "cpu",
                source=str(path),
                settings=settings,
                settings_from_file=settings is not LEGACY,
            )
        ck = read_checkpoint(path)
        cfg = _config(path, ck["config"])
        settings = _settings(path, ck.get(CHECKPOINT_KEY))
        try:
            # built on the meta device: no random initialisation of weights the checkpoint replaces
            # (ResNet-50: 1.1 s of CPU), then the checkpoint's tensors assigned in place of the empty ones
            with torch.device("meta"):
                model = build_detector(cfg, pretrained=False, log=lambda *_: None)
        except (TypeError, ValueError, KeyError) as e:
            raise BadInput(f"{path}: config does not describe a detector ({type(e).__name__}: {e})") from e
        try:
            model.load_state_dict(ck["state_dict"], assign=True)
            left = [n for n, t in [*model.named_parameters(), *model.named_buffers()] if t.is_meta]
            if left:
                raise RuntimeError(f"no weights for {', '.join(left[:3])}")
        except (RuntimeError, TypeError, ValueError) as e:
            first = str(e).strip().splitlines()[:2]
            raise BadInput(f"{path}: weights do not fit the config it names ({' '.join(first)[:300]})") from e
        if cfg.family == "frcnn":  # see INFERENCE_PAD: the C4 features need a multiple of 16, not FPN's 32
            model.transform.size_divisible = INFERENCE_PAD
        return cls(
            model.to(device),
            cfg,
            device,
            source=str(path),
            settings=settings,
            settings_from_file=settings is not LEGACY,
        )

    @torch.no_grad()
    def predict_resized(
        self, rgb: np.ndarray, depth_raw: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Raw detections on a size x size image: (rects (N, 5) in its pixels, scores, angle classes)."""
        x = image_tensor(rgb, depth_raw, self.cfg.input).to(self.device)
        if self.cfg.family == "grconv":  # the pixel-wise family: maps -> candidates at the quality maxima
            from autograsp.model.grconv import decode_maps

            return decode_maps(self.model([x])[0].cpu().numpy(), self.cfg.angle_bins)
        out = self.model([x])[0]
        boxes = out["boxes"].cpu().numpy()
        cls = out["labels"].cpu().numpy() - 1
        return R.from_axis_boxes(boxes, cls, self.cfg.angle_bins), out["scores"].cpu().numpy(), cls

    def views(
        self,
        width: int,
        height: int,
        depth: np.ndarray | None = None,
        camera: Camera | None = None,
        view: str = "centre",
        footprint: np.ndarray | None = None,
        scale: float = 1.0,
    ) -> tuple[list, dict]:
        """The network views of a frame and the scale they were chosen at.

        ``view="centre"``: one ``crop_px`` square at the centre (evaluate's and the trained crop; the default).
        ``view="frame"``: tiles covering the whole frame (:mod:`autograsp.model.tiles`) whose side matches the
        training metres per pixel at the frame's scene depth (with ``depth``, ``camera`` and a checkpoint
        that records ``input_m_per_px``), else ``crop_px`` source pixels.

        ``footprint`` ((H, W) bool, with ``view="frame"``: the workspace, :func:`autograsp.scene.workspace.
        support_footprint`): the tiles cover its bounding box instead of the frame, and the scene depth is the
        median of its readings (where the objects lie, not the bin's walls).

        ``scale`` (``view="frame"``): the views' side times this, so that one view pixel spans ``scale`` x the
        trained metres (0.6: a finer look, as the training's nearer cameras saw; :meth:`predict_with_info`'s
        ``view_scales``).

        Returns (list of :class:`autograsp.augment.Transform`, info): ``view``, ``views`` (count), ``side_px``
        (source px per view side), ``scale_from`` (``metric`` | ``pixels``: why that side), ``scene_depth_m``,
        ``frame_m_per_px`` (metres per network pixel of these views, None without depth and camera),
        ``trained_m_per_px`` (the checkpoint's, None when not recorded) and ``region`` (``x0, y0, x1, y1`` px
        that the tiles cover, ends exclusive).
        """
        region = (0, 0, width, height)
        if footprint is not None and view == "frame" and footprint.any():
            ys, xs = np.nonzero(footprint)
            region = (int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1)
            if depth is not None:
                depth = np.where(footprint, depth, 0.0)
        z = T.scene_depth_m(depth) if camera is not None else None
        trained = self.cfg.input_m_per_px
        if view == "centre":
            side, src = float(self.cfg.crop_px), "pixels"
            tfs = [centre_transform(width, height, self.cfg.size, self.cfg.crop_px)]
        elif view == "frame":
            metric = z is not None and trained is not None
            side = T.view_side_px(self.cfg.size, trained, z, camera.fx) if metric else float(self.cfg.crop_px)
            side *= scale
            src = "metric" if metric else "pixels"
            tfs = T.frame_views(width, height, self.cfg.size, side, region=region)
        else:
            raise ValueError(f"view {view!r}: expected centre or frame")
        frame_mpp = T.input_m_per_px(tfs[0], z, camera.fx) if z is not None else None
        return tfs, dict(
            view=view,
            views=len(tfs),
            side_px=side,
            scale_from=src,
            scene_depth_m=z,
            frame_m_per_px=frame_mpp,
            trained_m_per_px=trained,
            region=region,
        )

    def _network_depth(self, depth: np.ndarray | None, camera: Camera | None = None, heights=None) -> np.ndarray | None:
        """The full frame's third channel in the training units: depth for an rgd model, height above the
        support (:func:`autograsp.scene.height.height_units`) for an rgh one; None for rgb. BadInput without what
        it needs. ``heights``: a callable that returns the frame's :func:`autograsp.scene.height.height_map` (fitted
        once per frame by :meth:`predict_with_info`); without it, fitted here."""
        if self.cfg.input == "rgh":
            if depth is None or camera is None:
                raise BadInput(
                    f"{self.source}: an rgh detector (RGB + height above the support): pass depth and "
                    "the camera (its intrinsics give the support plane)"
                )
            h = heights() if heights is not None else height_map(depth, camera.fx, camera.fy, camera.cx, camera.cy)
            return units_of_height(h, np.shape(depth))
        if self.cfg.input != "rgd":
            return None
        if depth is None:
            raise BadInput(f"{self.source}: an rgd detector (RGB + depth input): pass depth")
        if self.depth_scale_m is None:
            raise BadInput(
                f"{self.source}: an rgd detector that does not record the depth scale it was "
                "trained on (checkpoint config has no depth_scale_m): retrain it, or set "
                "cfg.depth_scale_m to the training recordings' camera.json depth_scale_m"
            )
        return depth_units(depth, self.depth_scale_m)

    def predict_with_info(
        self,
        rgb: np.ndarray,
        depth: np.ndarray | None = None,
        camera: Camera | None = None,
        score_threshold: float | None = None,
        top_k: int | None = None,
        nms_iou: float | None = None,
        view: str | None = None,
        covered_rise_m: float | None = None,
        covered_scan_m: float | None = None,
        covered_end: str | None = None,
        workspace: str | None = None,
        view_scales=None,
    ) -> tuple[list[dict], dict]:
        """:meth:`predict` and what it saw: the info of :meth:`views` (of the first of ``view_scales``; ``views``
        counts those of every scale, and with more than one ``view_scales`` lists them) plus ``candidates`` (raw
        detections over all views), ``best_score`` (their highest, None without any), ``score_threshold``, with
        ``workspace="support"`` ``workspace`` (``support``, or ``frame`` where no support plane was found) and
        ``workspace_dropped`` (candidates whose centre lies off it), and, when no grasp is returned, ``why``
        (:func:`why_empty`). A setting left None is the model's own (:attr:`settings`).

        The steps: the frame's views (:meth:`_passes`) -> each view's candidates through the filters, tile
        ownership, workspace, something lying on the object (:meth:`_view_candidates`) -> one NMS over the views
        and scales -> the grasps in the frame, in 3-D with depth and camera."""
        check_frame(rgb, depth, camera)
        if camera is not None and depth is None:
            raise BadInput("a camera without depth: the 3-D fields need both")
        st = self.settings.overridden(
            score_threshold=score_threshold,
            top_k=top_k,
            nms_iou=nms_iou,
            view=view,
            covered_rise_m=covered_rise_m,
            covered_scan_m=covered_scan_m,
            covered_end=covered_end,
            workspace=workspace,
            view_scales=view_scales,
        )
        fr = _Frame(rgb, depth, camera)
        footprint = self._workspace(fr, st)
        passes, info = self._passes(fr, st, footprint)
        net_rgb, d_units = self._network_inputs(fr, footprint, info)
        scan = _covered_scan(fr, st, info)
        found, counts = [], dict(candidates=0, best=None, off=0, covered=0)
        for tfs, cells in passes:
            for i, tf in enumerate(tfs):
                found.append(
                    self._view_candidates(
                        net_rgb, d_units, tf, None if cells is None else cells[i], footprint, scan, st, counts
                    )
                )
        full, scores, cls = (np.concatenate(a) for a in zip(*found))
        if len(passes) > 1 or passes[0][1] is not None:  # what neighbouring tiles and scales still share: one
            # grasp, the best top_k of all
            keep = R.select_candidates(full, scores, st.score_threshold, st.nms_iou, st.top_k)
            full, scores, cls = full[keep], scores[keep], cls[keep]
        out = [_grasp_dict(g, sc, c, depth, camera) for g, sc, c in zip(full, scores, cls)]
        info.update(
            candidates=counts["candidates"], best_score=counts["best"], score_threshold=float(st.score_threshold)
        )
        if st.workspace == "support":
            info.update(workspace="support" if footprint is not None else "frame", workspace_dropped=counts["off"])
        if scan is not None:
            info["covered_dropped"] = counts["covered"]
        if not out:
            info["why"] = why_empty(info)
            log.warning("%s: no grasp: %s", self.source, info["why"])
        return out, info

    def _workspace(self, fr: "_Frame", st: InferenceParams) -> np.ndarray | None:
        """The support's footprint ((H, W) bool) with ``workspace="support"``, None for the whole frame (also
        where no support plane is found: said in a warning)."""
        if st.workspace != "support":
            return None
        if fr.depth is None or fr.camera is None:
            raise BadInput("workspace support: the support's footprint needs depth and the camera")
        footprint = footprint_of_height(fr.heights())
        if footprint is not None and not footprint.any():
            footprint = None
        if footprint is None:
            log.warning("%s: no support plane in the frame: the whole frame is the workspace", self.source)
        return footprint

    def _passes(self, fr: "_Frame", st: InferenceParams, footprint) -> tuple[list, dict]:
        """Per view scale: its views and, when it has several, the part of the frame each owns; and the info
        of the first scale's views (:meth:`views`), ``views`` counting every scale's."""
        H, W = fr.rgb.shape[:2]
        scales = st.view_scales if st.view == "frame" else (1.0,)
        passes, info = [], None
        for scale in scales:
            tfs, info_k = self.views(W, H, fr.depth, fr.camera, st.view, footprint=footprint, scale=scale)
            info = info_k if info is None else info
            passes.append(
                (tfs, T.frame_cells(W, H, info_k["side_px"], region=info_k["region"]) if len(tfs) > 1 else None)
            )
        if len(scales) > 1:
            info.update(views=sum(len(t) for t, _ in passes), view_scales=list(scales))
        return passes, info

    def _network_inputs(self, fr: "_Frame", footprint, info: dict):
        """The frame's RGB and third channel in the network's units; with a workspace, black and no reading
        outside its box (what the network sees of the frame)."""
        d_units = self._network_depth(fr.depth, fr.camera, fr.heights)
        if footprint is None:
            return fr.rgb, d_units
        H, W = fr.rgb.shape[:2]
        x0, y0, x1, y1 = info["region"]
        box = np.zeros((H, W), bool)
        box[y0:y1, x0:x1] = True
        net_rgb = np.where(box[..., None], fr.rgb, 0).astype(fr.rgb.dtype)
        return net_rgb, None if d_units is None else np.where(box, d_units, 0).astype(d_units.dtype)

    def _view_candidates(self, net_rgb, d_units, tf, cell, footprint, scan, st: InferenceParams, counts: dict):
        """One view's candidates in frame px after the filters, best ``top_k`` after the view's NMS: those of
        the tile that owns their centre (``cell``), on the workspace (``footprint``), with nothing lying on
        their object (``scan``: :func:`_covered_scan`'s); ``counts`` gathers what the info reports."""
        small = warp_image(net_rgb, tf, self.cfg.size)
        d_small = None if d_units is None else warp_image(d_units, tf, self.cfg.size, nearest=True)
        rects, scores, cls = self.predict_resized(small, d_small)
        if cell is not None:  # a tile's detections whose centre another tile owns are that one's
            own = T.in_cell(unwarp_rects(rects, tf)[:, :2], cell)
            rects, scores, cls = rects[own], scores[own], cls[own]
        if footprint is not None:  # off the workspace: out before NMS, as the covered ones below
            on = inside(footprint, unwarp_rects(rects, tf)[:, :2])
            counts["off"] += int((~on).sum())
            rects, scores, cls = rects[on], scores[on], cls[on]
        # counted after the tiles' ownership: a candidate another tile owns is not this frame's twice
        counts["candidates"] += len(scores)
        if len(scores):
            counts["best"] = max(counts["best"] or 0.0, float(scores.max()))
        if scan is not None:  # something lies on the object: out before NMS, so that the next one can take its place
            z, scan_px, above = scan
            cand = np.flatnonzero(scores >= st.score_threshold)
            hit = cand[covered(z, unwarp_rects(rects[cand], tf), scan_px, st.covered_rise_m, height=above)]
            counts["covered"] += len(hit)
            keep_mask = np.ones(len(scores), bool)
            keep_mask[hit] = False
            rects, scores, cls = rects[keep_mask], scores[keep_mask], cls[keep_mask]
        keep = R.select_candidates(rects, scores, st.score_threshold, st.nms_iou, st.top_k)
        return unwarp_rects(rects[keep], tf), scores[keep], cls[keep]

    def predict(
        self,
        rgb: np.ndarray,
        depth: np.ndarray | None = None,
        camera: Camera | None = None,
        score_threshold: float | None = None,
        top_k: int | None = None,
        nms_iou: float | None = None,
        view: str | None = None,
        covered_rise_m: float | None = None,
        covered_scan_m: float | None = None,
        covered_end: str | None = None,
        workspace: str | None = None,
        view_scales=None,
    ) -> list[dict]:
        """Grasps on a full frame, run with the model's own settings (:attr:`settings`, the ``inference``
        block it was evaluated with) unless an argument overrides one (None: the model's).

        Parameters
        ----------
        rgb : (H, W, 3) uint8
            RGB image.
        depth : (H, W) float, optional
            Depth in metres registered to ``rgb`` (0 or NaN = no reading). Network input for ``rgd`` models
            (converted with the checkpoint's ``depth_scale_m``); with ``camera`` also the 3-D fields and the
            frame's metric scale.
        camera : Camera, optional
            Intrinsics of ``rgb`` (its width and height must be the image's); needs ``depth``.
        score_threshold, top_k, nms_iou
            The selection of :func:`autograsp.core.rect.select_candidates` (per view, then across views).
        view : str
            ``centre`` (the centre ``crop_px`` square, as training saw it) | ``frame`` (the whole frame in
            tiles at the trained metric scale, :meth:`views`).
        covered_rise_m, covered_scan_m : float
            With ``depth`` and ``covered_rise_m`` > 0, a candidate above the threshold whose object has
            something on it this much nearer (m), within ``covered_scan_m`` of the grasp centre along the object
            (at the frame's median depth; without a camera half the frame's longer side), is dropped before the
            NMS (:func:`autograsp.scene.covered.covered`); ``info["covered_dropped"]`` counts them. 0: off.
        covered_end : str
            Where the scan takes the object to end: ``fall`` where the depth falls back by 3 cm;
            ``support`` also where the height above the frame's support plane drops below half the centre's
            (a thin object's end, :func:`autograsp.scene.covered.ridge_rise`; needs ``camera``).
        workspace : str
            Where grasps are sought: ``frame`` the whole frame; ``support`` the support's footprint
            (:func:`autograsp.scene.workspace.support_footprint`: a bin's floor, a table top; needs depth and
            ``camera``). With ``view="frame"`` the tiles then cover its bounding box at the scale of its median
            depth, the network sees nothing of the frame outside that box (black, no depth reading, as the
            border of a training view), and a candidate whose centre lies off it (on a bin's wall or rim, beside the bin) is dropped
            before the NMS; ``info["workspace_dropped"]`` counts them. A frame without a support plane keeps
            the whole frame (a warning).
        view_scales : sequence of float
            With ``view="frame"``: the frame is looked at with views at each of these multiples of the trained
            metres per view pixel (:meth:`views`' ``scale``; ``(1.0,)``: the trained scale only), and
            rotated NMS merges their candidates. A detector trained over a range of camera heights has seen
            objects at every scale of that range, so a factor below 1 lets it see small objects as nearer
            cameras showed them (``tools/train_scales.py`` prints a run's training range).

        Returns
        -------
        list of dict
            Each grasp: x, y (px, full frame), theta (deg, closing axis from +x toward +y), w, h (px), score,
            angle_class; with depth and camera also center_m, axis (unit, camera frame) and opening_m. An
            empty list is logged (warning, logger ``autograsp.predict``) with the reason.

        Raises
        ------
        BadInput
            Sizes that differ (depth vs RGB, camera vs RGB), a camera without depth, an rgd model without
            depth or without a known depth scale.
        autograsp.config.core.ParamsError
            A setting that is not valid (named as ``inference.<key>``).
        """
        return self.predict_with_info(
            rgb,
            depth,
            camera,
            score_threshold,
            top_k,
            nms_iou,
            view,
            covered_rise_m,
            covered_scan_m,
            covered_end,
            workspace,
            view_scales,
        )[0]


def why_empty(info: dict) -> str:
    """One line on why a frame gave no grasp: the best raw score against the threshold (or every candidate
    above it dropped by the ridge scan), and the frame's metres per network pixel against the training's
    (from the info of ``Detector.predict_with_info``).

    >>> why_empty(dict(best_score=0.8, score_threshold=0.3, candidates=5, covered_dropped=2, side_px=480,
    ...                view="centre", frame_m_per_px=None, trained_m_per_px=None)).split(";")[0]
    'every candidate above the threshold 0.300 (2) has something lying on its object (the ridge scan, covered_rise_m)'
    """
    if info.get("best_score") is None and info.get("workspace_dropped"):
        parts = [f"every candidate ({info['workspace_dropped']}) lies off the workspace (the support's footprint)"]
    elif info.get("best_score") is None:
        parts = ["the network returned no candidate at all"]
    elif info.get("covered_dropped") and info["best_score"] >= info["score_threshold"]:
        parts = [
            f"every candidate above the threshold {info['score_threshold']:.3f} ({info['covered_dropped']}) has "
            "something lying on its object (the ridge scan, covered_rise_m)"
        ]
    else:
        parts = [
            f"best score {info['best_score']:.3f} < threshold {info['score_threshold']:.3f} "
            f"({info['candidates']} candidates)"
        ]
    f, t = info.get("frame_m_per_px"), info.get("trained_m_per_px")
    if f is not None and t is not None:
        parts.append(
            f"frame scale {f * 1000:.2f} mm/px vs trained {t * 1000:.2f} mm/px (x{f / t:.2f}; "
            f"{info['view']} view, {info['views']} view(s) of {info['side_px']:.0f} px)"
        )
    elif f is not None:
        parts.append(f"frame scale {f * 1000:.2f} mm/px; the checkpoint does not record its training scale")
    else:
        parts.append(
            f"frame scale unknown (no depth and camera); views of {info['side_px']:.0f} px as trained "
            f"({info['view']} view)"
        )
    return "; ".join(parts)
