"""Detector construction. Never downloads: ImageNet weights come from a local file or torchvision's cache.

Grasp encoding (docs/design.md section 4): a rectangle (x, y, theta, w, h) becomes the axis-aligned box with
x extent h and y extent w around (x, y), labelled with its angle class + 1 (0 is torchvision's background).
In torchvision's words the box width (x2 - x1) is our h and its height (y2 - y1) our w, so
``model.aspect_ratios`` (torchvision: height / width) are ratios w / h (:func:`autograsp.core.rect.to_axis_boxes`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path

import torch
import torchvision
from torch import nn
from torchvision.models.detection import FasterRCNN
from torchvision.models.detection.anchor_utils import AnchorGenerator
from torchvision.models.detection.faster_rcnn import FastRCNNPredictor, TwoMLPHead
from torchvision.ops import MultiScaleRoIAlign

from autograsp.config import AugmentParams, ModelParams

BACKBONES = {
    # name: (constructor, weights enum, C4 channels)
    "resnet18": (torchvision.models.resnet18, torchvision.models.ResNet18_Weights.IMAGENET1K_V1, 256),
    "resnet50": (torchvision.models.resnet50, torchvision.models.ResNet50_Weights.IMAGENET1K_V1, 1024),
}


_M, _A = ModelParams(), AugmentParams()
GRCONV_KEYS = ("family", "grconv_width", "grconv_blocks")  # absent from a Faster R-CNN checkpoint's config


@dataclass
class DetectorConfig:
    """Everything needed to rebuild the network (stored in each checkpoint).

    The defaults are those of :class:`autograsp.config.ModelParams` and ``AugmentParams`` (the one source);
    build it from params with :meth:`from_params`. ``depth_scale_m``: metres per unit of the depth the network
    was trained on (the recordings' raw depth units), so :meth:`autograsp.model.predict.Detector.predict` can
    take depth in metres. ``input_m_per_px``: metres one input pixel spans at the training scenes' depth
    (:func:`autograsp.model.tiles.training_input_m_per_px`), so ``predict(view="frame")`` can cut views of a
    frame at the trained metric scale; None (older checkpoints, RGB-only data) falls back to ``crop_px``.
    """

    family: str = _M.family  # frcnn | grconv (autograsp.model.grconv)
    backbone: str = _M.backbone
    backbone_weights: str = _M.backbone_weights
    angle_bins: int = _M.angle_bins
    input: str = _M.input  # rgb | rgd
    norm: str = "batch"  # the backbone's BatchNorm (a key of every checkpoint's config; model.norm: group is gone)
    size: int = _A.size
    crop_px: int = _A.crop_px
    anchors: str = (
        "fixed"  # fixed | fitted (anchor_sizes, aspect_ratios fitted to the training boxes); older checkpoints: fixed
    )
    anchor_sizes: list = field(default_factory=lambda: list(_M.anchor_sizes))
    aspect_ratios: list = field(default_factory=lambda: list(_M.aspect_ratios))
    rpn_pre_nms_train: int = _M.rpn_pre_nms_train
    rpn_post_nms_train: int = _M.rpn_post_nms_train
    rpn_pre_nms_test: int = _M.rpn_pre_nms_test
    rpn_post_nms_test: int = _M.rpn_post_nms_test
    roi_batch: int = _M.roi_batch
    roi_sampling: int = _M.roi_sampling  # RoIAlign samples per bin side; its backward pass dominates a CPU step
    head_width: int = _M.head_width
    depth_scale_m: float = 0.001
    input_m_per_px: float | None = None  # metres per input pixel at the training scenes' depth; None: unknown
    grconv_width: int = _M.grconv_width
    grconv_blocks: int = _M.grconv_blocks

    def to_dict(self) -> dict:
        """The checkpoint's ``config``. A Faster R-CNN config leaves out the keys of the pixel-wise family (and
        ``family``): its checkpoints are those written before the family existed, byte for byte."""
        d = asdict(self)
        if self.family == "frcnn":
            for k in GRCONV_KEYS:
                d.pop(k)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "DetectorConfig":
        """From a checkpoint's ``config``; unknown keys are an error naming them (a file of another version)."""
        known = set(cls.__dataclass_fields__)
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"detector config: unknown key(s) {', '.join(unknown)}")
        return cls(**d)

    @classmethod
    def from_params(
        cls, model: ModelParams, augment: AugmentParams, depth_scale_m: float, input_m_per_px: float | None = None
    ) -> "DetectorConfig":
        m = model.to_dict()
        return cls(
            **m,
            size=augment.size,
            crop_px=augment.crop_px,
            depth_scale_m=float(depth_scale_m),
            input_m_per_px=None if input_m_per_px is None else float(input_m_per_px),
        )


def imagenet_state_dict(name: str, weights_path: str = "", log=print):
    """ImageNet weights of ``name`` from ``weights_path`` or torchvision's cache, else None (with a note).

    Parameters
    ----------
    name : str
        A key of :data:`BACKBONES` (``model.backbone``: ``resnet18`` | ``resnet50``).
    weights_path : str
        A local ``.pth`` state_dict file (``model.backbone_weights``); '' looks only in torchvision's cache
        (``$TORCH_HOME/hub/checkpoints/<file of the weights enum>``).
    log : callable
        Receives one line saying where the weights came from, or that there were none.

    Returns
    -------
    dict of str to torch.Tensor, or None
        The ResNet's state_dict, loaded with ``weights_only=True`` on the CPU; None when no file exists
        (the caller then keeps the random initialisation). Never downloads.
    """
    _, enum, _ = BACKBONES[name]
    candidates = [Path(weights_path)] if weights_path else []
    candidates.append(Path(torch.hub.get_dir()) / "checkpoints" / Path(enum.url).name)
    for p in candidates:
        if p.is_file():
            log(f"backbone {name}: ImageNet weights from {p}")
            return torch.load(p, map_location="cpu", weights_only=True)
    log(f"backbone {name}: no local ImageNet weights ({', '.join(map(str, candidates))}); random initialisation")
    return None


class C4Backbone(nn.Sequential):
    """ResNet up to layer3 (stride 16), as Chu et al.'s C4 detector."""

    def __init__(self, resnet: nn.Module, out_channels: int):
        super().__init__(
            resnet.conv1, resnet.bn1, resnet.relu, resnet.maxpool, resnet.layer1, resnet.layer2, resnet.layer3
        )
        self.out_channels = out_channels


def input_norm(mode: str) -> tuple[list, list]:
    """The per-channel mean and std both families normalise their input with: ImageNet's for ``rgb``; for
    ``rgd`` the third channel (depth min-max normalised to [0, 1]) centred on 0.5 with std 0.25; for ``rgh``
    (height above the support, mostly near the support's 0.05, :mod:`autograsp.scene.height`) on 0.15 with std 0.2."""
    if mode == "rgd":
        return [0.485, 0.456, 0.5], [0.229, 0.224, 0.25]
    if mode == "rgh":
        return [0.485, 0.456, 0.15], [0.229, 0.224, 0.2]
    return [0.485, 0.456, 0.406], [0.229, 0.224, 0.225]


def build_detector(cfg: DetectorConfig, pretrained: bool = True, log=print) -> nn.Module:
    """The grasp detector: torchvision Faster R-CNN on a ResNet C4 backbone, one class per angle bin; or, with
    ``cfg.family == "grconv"``, the pixel-wise network of :mod:`autograsp.model.grconv` (what follows is
    the Faster R-CNN's; the other's inputs, targets and outputs are in its docstring).

    Parameters
    ----------
    cfg : DetectorConfig
        Backbone, ``angle_bins``, ``input`` (``rgb`` | ``rgd`` | ``rgh``), ``size`` (px, the square input side),
        anchor sizes (px) and aspect ratios (torchvision's height / width, i.e. our w / h), RPN proposal
        counts, RoI batch and sampling, head width.
    pretrained : bool
        Load ImageNet weights into the backbone when a local file has them
        (:func:`imagenet_state_dict`); False leaves a random initialisation (tests, checkpoint loading).
    log : callable
        Receives the weights note.

    Returns
    -------
    torchvision.models.detection.FasterRCNN
        In training mode. Input: a list of (3, size, size) float32 tensors in [0, 1] (RGB, or RGD with
        depth as the third channel, normalised with the matching mean and std). Targets and outputs:
        ``boxes`` (K, 4) float32 ``x1, y1, x2, y2`` px (x extent = our h, y extent = our w) and ``labels``
        (K,) int64 = angle class + 1 in ``1..angle_bins``; outputs also ``scores`` (K,) float32. Decode
        with :func:`autograsp.core.rect.from_axis_boxes` (labels - 1).
    """
    if cfg.family == "grconv":
        from autograsp.model.grconv import build_grconv

        if pretrained:
            log("model.family grconv: no ImageNet weights for its layers; random initialisation")
        return build_grconv(cfg.grconv_width, cfg.grconv_blocks, *input_norm(cfg.input))
    if cfg.family != "frcnn":
        raise ValueError(f"model.family {cfg.family!r}: unknown (frcnn | grconv)")
    ctor, _, channels = BACKBONES[cfg.backbone]
    if cfg.norm != "batch":
        raise ValueError(f"detector config: norm {cfg.norm!r}: only batch (model.norm: group was removed)")
    resnet = ctor(weights=None, norm_layer=nn.BatchNorm2d)
    if pretrained:
        sd = imagenet_state_dict(cfg.backbone, cfg.backbone_weights, log)
        if sd is not None:
            resnet.load_state_dict(sd)
    backbone = C4Backbone(resnet, channels)
    anchors = AnchorGenerator(sizes=(tuple(cfg.anchor_sizes),), aspect_ratios=(tuple(cfg.aspect_ratios),))
    roi = MultiScaleRoIAlign(featmap_names=["0"], output_size=7, sampling_ratio=cfg.roi_sampling)
    head = TwoMLPHead(channels * 7 * 7, cfg.head_width)
    predictor = FastRCNNPredictor(cfg.head_width, cfg.angle_bins + 1)
    mean, std = input_norm(cfg.input)
    return FasterRCNN(
        backbone,
        num_classes=None,
        min_size=cfg.size,
        max_size=cfg.size,
        image_mean=mean,
        image_std=std,
        rpn_anchor_generator=anchors,
        rpn_pre_nms_top_n_train=cfg.rpn_pre_nms_train,
        rpn_post_nms_top_n_train=cfg.rpn_post_nms_train,
        rpn_pre_nms_top_n_test=cfg.rpn_pre_nms_test,
        rpn_post_nms_top_n_test=cfg.rpn_post_nms_test,
        box_roi_pool=roi,
        box_head=head,
        box_predictor=predictor,
        box_batch_size_per_image=cfg.roi_batch,
        box_score_thresh=0.01,
        box_detections_per_img=100,
    )
