"""ONNX export of the grasp detector and an ONNX Runtime network that ``Detector`` runs like the torch one.

What is exported: the network on one fixed ``size`` x ``size`` view, from the (1, 3, size, size) float32
tensor in [0, 1] that :func:`autograsp.model.data.image_tensor` makes (RGB or RG-D) to the detections
``boxes`` (K, 4) float32 ``x1, y1, x2, y2`` px, ``labels`` (K,) int64 (angle class + 1) and ``scores`` (K,)
float32: the same outputs as the torchvision model, so ``Detector.predict_resized`` and ``predict`` keep
their pre- and post-processing (warps, depth conversion, candidate selection) unchanged.

Known export problems, and what is done about them:

- torch's dynamo exporter fails on torchvision detection: the legacy TorchScript exporter is used
  (``dynamo=False``), opset :data:`OPSET` (>= 16: RoIAlign with ``aligned``).
- torchvision's ``GeneralizedRCNNTransform`` traced on a size x size input does not export to the identity
  it is in torch (its resize became an ONNX Resize that changed the normalised image by up to 4.2, and the
  boxes by up to 200 px, on a random-init ResNet-18 here): the graph holds the normalisation and the padding
  to a multiple of 32 that the transform does, and no resize (the input is already ``size``, and the export
  refuses any other).
- ONNX Runtime fails on an NMS with no boxes left (pytorch/vision#2380): the graph keeps every RoI score
  (threshold 0) and :class:`OrtNet` applies the model's own score threshold (0.01) afterwards; the result is
  the same set (NMS is per class, a lower score never suppresses a higher one, the top 100 come first).

The checkpoint's config (``DetectorConfig`` as JSON) is stored in the file's metadata
(:data:`META_KEY`), and its inference settings beside it (:data:`autograsp.config.inference.ONNX_KEY`), so
``Detector.load("x.onnx")`` needs nothing else and runs as the checkpoint was evaluated.

8-bit convolutions (``autograsp export model --int8``, :func:`quantize_int8`): ONNX Runtime's static
quantisation, QDQ format, the convolutions only (per-channel int8 weights, uint8 activations whose ranges are
the min and max seen on a few training images); RoIAlign, the box head, NMS and the grasp maps' heads stay
float. The file says so in :data:`INT8_KEY` (the calibration images' count).
"""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F
from torchvision.models.detection.image_list import ImageList

from autograsp.io.atomic import atomic_path
from autograsp.io.images import BadInput

OPSET = 17
META_KEY = "autograsp.detector_config"
INT8_KEY = "autograsp.int8_calibration_images"


class _Core(nn.Module):
    """The torchvision detector without its resize: normalise, pad, backbone, RPN, RoI heads."""

    def __init__(self, model, size: int):
        super().__init__()
        self.model, self.size = model, size
        t = model.transform
        self.register_buffer("mean", torch.tensor(t.image_mean, dtype=torch.float32)[:, None, None])
        self.register_buffer("std", torch.tensor(t.image_std, dtype=torch.float32)[:, None, None])
        self.pad = int(math.ceil(size / t.size_divisible) * t.size_divisible) - size

    def forward(self, x):
        x = F.pad((x - self.mean) / self.std, (0, self.pad, 0, self.pad))
        feats = {"0": self.model.backbone(x)}
        sizes = [(self.size, self.size)]
        proposals, _ = self.model.rpn(ImageList(x, sizes), feats)
        det, _ = self.model.roi_heads(feats, proposals, sizes)
        return det[0]["boxes"], det[0]["labels"], det[0]["scores"]


def export_onnx(det, out_path, opset: int = OPSET, calibration=None) -> Path:
    """Write ``det`` (a torch :class:`autograsp.model.predict.Detector`) as an ONNX file.

    Parameters
    ----------
    det : Detector
        A loaded torch detector (``Detector.load("models/detector.pt")``).
    out_path : str or Path
        The ``.onnx`` file; written next to it and renamed (:func:`autograsp.io.atomic.atomic_path`).
    opset : int
        ONNX opset, at least 16 (aligned RoIAlign).
    calibration : sequence of (3, size, size) float32 ndarray, optional
        Network inputs (:func:`autograsp.model.data.image_tensor`, e.g. :func:`calibration_images`): with
        them the convolutions are quantised to 8 bits (:func:`quantize_int8`).

    Returns
    -------
    Path of the written file. Tracing and the calibration are deterministic: the same checkpoint (and
    images) give the same graph.
    """
    out_path = Path(out_path)
    if calibration is not None:
        with atomic_path(out_path) as tmp:
            fp32 = Path(str(tmp) + ".fp32.onnx")
            try:
                export_onnx(det, fp32, opset)
                quantize_int8(fp32, tmp, calibration)
            finally:
                fp32.unlink(missing_ok=True)
        return out_path
    if opset < 16:
        raise ValueError(f"opset {opset}: the detector's RoIAlign (aligned=True) needs opset >= 16")
    import onnx

    model = det.model
    if not isinstance(model, nn.Module):
        raise BadInput(f"{det.source}: already an ONNX detector; export the torch checkpoint")
    if det.cfg.family == "grconv":
        return _export_maps(det, out_path, opset)
    keep = model.roi_heads.score_thresh
    model.roi_heads.score_thresh = 0.0
    with atomic_path(out_path) as tmp:
        try:
            core = _Core(model, det.cfg.size).eval().cpu()
            x = torch.rand(1, 3, det.cfg.size, det.cfg.size, generator=torch.Generator().manual_seed(0))
            with warnings.catch_warnings(), torch.no_grad():
                warnings.simplefilter("ignore")  # the tracer's notes on shapes it records as constants: size is fixed
                torch.onnx.export(
                    core,
                    (x,),
                    str(tmp),
                    opset_version=opset,
                    dynamo=False,
                    input_names=["image"],
                    output_names=["boxes", "labels", "scores"],
                    do_constant_folding=True,
                )
        finally:
            model.roi_heads.score_thresh = keep
            model.to(det.device)
        m = onnx.load(str(tmp))
        cfg = {**det.cfg.to_dict(), "box_score_thresh": float(keep)}
        m.metadata_props.add(key=META_KEY, value=json.dumps(cfg, sort_keys=True))
        _add_settings(m, det)
        onnx.save(m, str(tmp))
    return out_path


def _add_settings(m, det) -> None:
    """The detector's inference settings into the ONNX model's metadata (:data:`autograsp.config.inference.
    ONNX_KEY`, JSON), where its file carried them: an ONNX file runs as its checkpoint was evaluated."""
    from autograsp.config.inference import ONNX_KEY

    if det.settings_from_file:
        m.metadata_props.add(key=ONNX_KEY, value=json.dumps(det.settings.to_dict(), sort_keys=True))


def _export_maps(det, out_path: Path, opset: int) -> Path:
    """:func:`export_onnx` of the pixel-wise family: the eval-mode network, image -> maps."""
    import onnx

    model = det.model.eval().cpu()
    with atomic_path(out_path) as tmp:
        try:
            x = torch.rand(1, 3, det.cfg.size, det.cfg.size, generator=torch.Generator().manual_seed(0))
            with warnings.catch_warnings(), torch.no_grad():
                warnings.simplefilter("ignore")
                torch.onnx.export(
                    model,
                    (x,),
                    str(tmp),
                    opset_version=opset,
                    dynamo=False,
                    input_names=["image"],
                    output_names=["maps"],
                    do_constant_folding=True,
                )
        finally:
            model.to(det.device)
        m = onnx.load(str(tmp))
        m.metadata_props.add(key=META_KEY, value=json.dumps(det.cfg.to_dict(), sort_keys=True))
        _add_settings(m, det)
        onnx.save(m, str(tmp))
    return out_path


def quantize_int8(fp32_path, out_path, images) -> Path:
    """An ONNX file of :func:`export_onnx` with its convolutions in 8 bits (module docstring).

    Parameters
    ----------
    fp32_path, out_path : str or Path
        The float file, and the file to write (may not be the same).
    images : sequence of (3, size, size) float32 ndarray
        Calibration inputs: each activation's range is the min and max over them (at least one).

    Returns
    -------
    ``out_path``; its metadata keep the float file's config and add :data:`INT8_KEY`.
    """
    import onnx
    from onnxruntime.quantization import CalibrationDataReader, QuantFormat, QuantType, quantize_static
    from onnxruntime.quantization.shape_inference import quant_pre_process

    images = [np.asarray(x, np.float32)[None] for x in images]
    if not images:
        raise ValueError("quantize_int8: no calibration image")

    class _Reader(CalibrationDataReader):
        def __init__(self):
            self.it = iter(images)

        def get_next(self):
            x = next(self.it, None)
            return None if x is None else {"image": x}

    out_path = Path(out_path)
    pre = out_path.with_name(out_path.name + ".pre.onnx")
    try:
        # constant folding and shape inference first, as onnxruntime advises; the detection graph's
        # data-dependent shapes (NMS) leave the symbolic pass nothing to do
        quant_pre_process(str(fp32_path), str(pre), skip_symbolic_shape=True)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            quantize_static(
                str(pre),
                str(out_path),
                _Reader(),
                quant_format=QuantFormat.QDQ,
                op_types_to_quantize=["Conv"],
                per_channel=True,
                activation_type=QuantType.QUInt8,
                weight_type=QuantType.QInt8,
                nodes_to_exclude=head_convs(onnx.load(str(pre))),
            )
    finally:
        pre.unlink(missing_ok=True)
    meta = {p.key: p.value for p in onnx.load(str(fp32_path)).metadata_props}
    m = onnx.load(str(out_path))
    del m.metadata_props[:]
    for k, v in sorted({**meta, INT8_KEY: str(len(images))}.items()):
        m.metadata_props.add(key=k, value=v)
    onnx.save(m, str(out_path))
    return out_path


def head_convs(model) -> list[str]:
    """Names of the convolutions of an ONNX model whose output reaches no other convolution: the heads (the
    pixel-wise maps' 1x1 layer; the RPN's objectness and box layers). :func:`quantize_int8` keeps them float:
    in 8 bits the grasp-quality map's maxima tie and move (grconv seed 0: 87.9 % valid against 89.4 %)."""
    consumers: dict[str, list] = {}
    for n in model.graph.node:
        for i in n.input:
            consumers.setdefault(i, []).append(n)
    heads = []
    for n in model.graph.node:
        if n.op_type != "Conv":
            continue
        todo, seen, reaches = list(n.output), set(), False
        while todo and not reaches:
            t = todo.pop()
            for c in consumers.get(t, []):
                if c.op_type in ("Conv", "ConvTranspose"):
                    reaches = True
                    break
                if c.name not in seen:
                    seen.add(c.name)
                    todo += list(c.output)
        if not reaches:
            heads.append(n.name)
    return heads


def calibration_images(folder, n: int, mode: str, seed: int = 0) -> list[np.ndarray]:
    """``n`` network inputs for :func:`quantize_int8`: a seeded draw from the first shard of ``folder``
    (``data/augmented/train``), decoded as training decodes them (``mode``: ``model.input``)."""
    import cv2
    import pyarrow.parquet as pq

    from autograsp.io.images import decode_png
    from autograsp.model.data import DEPTH_INPUTS, image_tensor

    files = sorted(Path(folder).glob("shard-*.parquet"))
    if not files:
        raise BadInput(f"{folder}: no shard-*.parquet to calibrate the 8-bit model on (run `dvc repro augment`)")
    cols = ["rgb_png", "depth_png"] if mode in DEPTH_INPUTS else ["rgb_png"]
    t = pq.read_table(files[0], columns=cols).to_pandas()
    rows = np.sort(np.random.default_rng(seed).choice(len(t), min(n, len(t)), replace=False))
    return [
        image_tensor(
            cv2.cvtColor(decode_png(t["rgb_png"][i]), cv2.COLOR_BGR2RGB),
            decode_png(t["depth_png"][i]) if mode in DEPTH_INPUTS else None,
            mode,
        ).numpy()
        for i in rows
    ]


class _OrtSession:
    """An ONNX Runtime session in the place of a torch network: one (3, size, size) image per call."""

    def __init__(self, session, size: int, source: str):
        self.session, self.size, self.source = session, size, source

    def eval(self):
        return self

    def to(self, device):
        return self

    def _run(self, images) -> list[np.ndarray]:
        if len(images) != 1 or tuple(images[0].shape[1:]) != (self.size, self.size):
            raise ValueError(
                f"{self.source}: the ONNX detector takes one (3, {self.size}, {self.size}) image, "
                f"got {[tuple(i.shape) for i in images]}"
            )
        x = images[0].detach().cpu().numpy()[None].astype(np.float32)
        return self.session.run(None, {"image": x})


class OrtMaps(_OrtSession):
    """Answers like :class:`autograsp.model.grconv.GRConv` in eval mode: ``net([x])`` -> (1, 5, size, size) maps
    (a torch tensor)."""

    def __call__(self, images):
        return torch.from_numpy(self._run(images)[0])


class OrtNet(_OrtSession):
    """Answers like the torchvision detector in eval mode: ``net([x])`` -> ``[{"boxes", "labels", "scores"}]``
    (torch tensors)."""

    def __init__(self, session, size: int, score_thresh: float, source: str):
        super().__init__(session, size, source)
        self.score_thresh = score_thresh

    def __call__(self, images):
        boxes, labels, scores = self._run(images)
        keep = scores > self.score_thresh  # torchvision's RoI score threshold (kept out of the graph)
        return [
            {
                "boxes": torch.from_numpy(boxes[keep]),
                "labels": torch.from_numpy(labels[keep]),
                "scores": torch.from_numpy(scores[keep]),
            }
        ]


def load_onnx(path, threads: int | None = None) -> tuple[OrtNet | OrtMaps, dict]:
    """Open an ONNX file of :func:`export_onnx`: (the network, its config dict).

    ``threads``: ONNX Runtime intra-op threads (default torch's ``get_num_threads()``, as the torch model
    runs). Raises BadInput naming the file: missing, not ONNX, or without autograsp's config metadata.
    """
    import onnxruntime as ort

    path = Path(path)
    if not path.is_file():
        raise BadInput(f"{path}: missing model file")
    so = ort.SessionOptions()
    so.intra_op_num_threads = threads or torch.get_num_threads()
    so.inter_op_num_threads = 1
    so.log_severity_level = 3
    try:
        sess = ort.InferenceSession(str(path), so, providers=["CPUExecutionProvider"])
    except Exception as e:  # onnxruntime raises its own Fail / InvalidProtobuf / RuntimeException
        raise BadInput(f"{path}: not an ONNX model ({type(e).__name__}: {str(e)[:200]})") from e
    meta = sess.get_modelmeta().custom_metadata_map
    if META_KEY not in meta:
        raise BadInput(
            f"{path}: an ONNX model without autograsp's detector config (metadata {META_KEY}): "
            "write it with `autograsp export model --format onnx`"
        )
    conf, size = _meta_config(path, meta[META_KEY])
    if conf.get("family") == "grconv":
        return OrtMaps(sess, size, str(path)), conf
    thresh = conf.pop("box_score_thresh", 0.01)
    if isinstance(thresh, bool) or not isinstance(thresh, (int, float)) or not 0 <= thresh <= 1:
        raise BadInput(f"{path}: metadata {META_KEY}: box_score_thresh must be a number in [0, 1], got {thresh!r}")
    return OrtNet(sess, size, float(thresh), str(path)), conf


def _meta_config(path: Path, text: str) -> tuple[dict, int]:
    """The ONNX file's config metadata as a dict and its input side (px); BadInput naming the file when it
    is not what :func:`export_onnx` writes (not JSON, not an object, no positive whole ``size``)."""
    from autograsp.io.jsonsafe import loads

    conf = loads(text, f"{path}: metadata {META_KEY}")
    if not isinstance(conf, dict):
        raise BadInput(
            f"{path}: metadata {META_KEY} is not a JSON object; write the file with "
            "`autograsp export model --format onnx`"
        )
    size = conf.get("size")
    if isinstance(size, bool) or not isinstance(size, int) or size <= 0:
        raise BadInput(f"{path}: metadata {META_KEY}: size must be a positive whole number of px, got {size!r}")
    return conf, size
