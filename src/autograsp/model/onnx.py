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
(:data:`META_KEY`), so ``Detector.load("x.onnx")`` needs nothing else.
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


def export_onnx(det, out_path, opset: int = OPSET) -> Path:
    """Write ``det`` (a torch :class:`autograsp.model.predict.Detector`) as an ONNX file.

    Parameters
    ----------
    det : Detector
        A loaded torch detector (``Detector.load("models/detector.pt")``).
    out_path : str or Path
        The ``.onnx`` file; written next to it and renamed (:func:`autograsp.io.atomic.atomic_path`).
    opset : int
        ONNX opset, at least 16 (aligned RoIAlign).

    Returns
    -------
    Path of the written file. Tracing is deterministic: the same checkpoint gives the same graph.
    """
    if opset < 16:
        raise ValueError(f"opset {opset}: the detector's RoIAlign (aligned=True) needs opset >= 16")
    import onnx

    out_path = Path(out_path)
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
                torch.onnx.export(core, (x,), str(tmp), opset_version=opset, dynamo=False, input_names=["image"],
                                  output_names=["boxes", "labels", "scores"], do_constant_folding=True)
        finally:
            model.roi_heads.score_thresh = keep
            model.to(det.device)
        m = onnx.load(str(tmp))
        cfg = {**det.cfg.to_dict(), "box_score_thresh": float(keep)}
        m.metadata_props.add(key=META_KEY, value=json.dumps(cfg, sort_keys=True))
        onnx.save(m, str(tmp))
    return out_path


def _export_maps(det, out_path: Path, opset: int) -> Path:
    """:func:`export_onnx` of the pixel-wise family: the eval-mode network, image -> maps."""
    import onnx

    model = det.model.eval().cpu()
    with atomic_path(out_path) as tmp:
        try:
            x = torch.rand(1, 3, det.cfg.size, det.cfg.size, generator=torch.Generator().manual_seed(0))
            with warnings.catch_warnings(), torch.no_grad():
                warnings.simplefilter("ignore")
                torch.onnx.export(model, (x,), str(tmp), opset_version=opset, dynamo=False, input_names=["image"],
                                  output_names=["maps"], do_constant_folding=True)
        finally:
            model.to(det.device)
        m = onnx.load(str(tmp))
        m.metadata_props.add(key=META_KEY, value=json.dumps(det.cfg.to_dict(), sort_keys=True))
        onnx.save(m, str(tmp))
    return out_path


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
            raise ValueError(f"{self.source}: the ONNX detector takes one (3, {self.size}, {self.size}) image, "
                             f"got {[tuple(i.shape) for i in images]}")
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
        return [{"boxes": torch.from_numpy(boxes[keep]), "labels": torch.from_numpy(labels[keep]),
                 "scores": torch.from_numpy(scores[keep])}]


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
        raise BadInput(f"{path}: an ONNX model without autograsp's detector config (metadata {META_KEY}): "
                       "write it with `autograsp export model --format onnx`")
    conf = json.loads(meta[META_KEY])
    if conf.get("family") == "grconv":
        return OrtMaps(sess, int(conf["size"]), str(path)), conf
    thresh = float(conf.pop("box_score_thresh", 0.01))
    return OrtNet(sess, int(conf["size"]), thresh, str(path)), conf
