"""The pixel-wise detector family (``model.family: grconv``): a GR-ConvNet-style network that maps an image to
grasp maps, its training targets drawn from the same oriented rectangles, and the maps decoded to rectangles.

Taken from GR-ConvNet (Kumra et al., IROS 2020) and GG-CNN (Morrison et al., RSS 2018): a convolutional encoder
to 1/8 of the input, residual blocks there, a decoder of stride-2 transposed convolutions, per-pixel heads for
the grasp quality and the angle as (cos 2θ, sin 2θ) (2θ: a parallel-jaw grasp is the same at θ and θ + 180°)
and the opening; the targets fill the centre third of each rectangle along its closing axis; candidates at the
local maxima of the smoothed quality map.

Changed here, by measurement (``bench/model.py``, 2 threads): GR-ConvNet's 9x9 full-resolution stem and last
layer and its 32 channels (1.9 M parameters) take 310 ms per 227 px view on this CPU; a 5x5 stride-2 stem, a 3x3
last layer at half resolution with the maps upsampled bilinearly and ``model.grconv_width`` 16 take 13 ms
through ONNX Runtime with 3 residual blocks (0.31 M parameters) and 15.5 ms with GR-ConvNet's 5 (0.46 M, the
default: 83.8 % valid against 77.2 % with 3 at seed 0, docs/results.md). A fifth map for the jaw extent
``w`` (our labels carry it, converted from metres at each grasp's depth) beside the opening ``h``. The quality
map is learnt as a probability (binary cross-entropy) and the other maps only where a grasp is drawn
(GR-ConvNet regresses zeros everywhere else with smooth L1). The input is the shards' 227 px RG-D (or RGB).

Conventions: maps are (5, S, S) for an S x S input: quality in [0, 1], cos 2θ, sin 2θ, h / :data:`SCALE_PX` and
w / :data:`SCALE_PX` (network px); θ in degrees as :mod:`autograsp.core.rect` (the closing axis, image x right, y
down).
"""

from __future__ import annotations

import cv2
import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from autograsp.core import rect as R

SCALE_PX = 100.0  # network px per unit of the opening and jaw maps
MAPS = ("quality", "cos2t", "sin2t", "opening", "jaw")
CENTRE_SHARE = 1 / 3  # the share of each rectangle's opening its quality target fills (GG-CNN)
QUALITY_SIGMA = 2.0  # px: the Gaussian smoothing of the quality map before its maxima are taken (GR-ConvNet)
PEAK_DISTANCE = 4  # px: the least distance between two candidates' centres


class _Residual(nn.Module):
    def __init__(self, ch: int):
        super().__init__()
        self.a = nn.Sequential(nn.Conv2d(ch, ch, 3, padding=1, bias=False), nn.BatchNorm2d(ch), nn.ReLU(inplace=True))
        self.b = nn.Sequential(nn.Conv2d(ch, ch, 3, padding=1, bias=False), nn.BatchNorm2d(ch))

    def forward(self, x):
        return F.relu(x + self.b(self.a(x)))


def _conv(cin: int, cout: int, k: int, stride: int = 1, pad: int = 0) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, k, stride, pad, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True))


def _up(cin: int, cout: int) -> nn.Sequential:
    return nn.Sequential(
        nn.ConvTranspose2d(cin, cout, 4, 2, 1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True)
    )


class GRConv(nn.Module):
    """The pixel-wise grasp network.

    Training mode: ``net(images, targets)`` (lists as the Faster R-CNN family: (C, S, S) float32 images in
    [0, 1], target dicts with ``maps``, (5, S, S) float32 of :func:`target_maps`) -> dict of losses per map.
    Eval mode: ``net(images)`` -> (N, 5, S, S) maps (quality through a sigmoid, the rest as regressed).

    Layers: a 5x5 stride-2 stem and two 4x4 stride-2 convolutions (1/8 of the input), ``blocks`` residual blocks
    of 4 ``width`` channels, two 4x4 stride-2 transposed convolutions and a 3x3 convolution (1/2), 1x1 heads,
    the maps upsampled bilinearly to the input. The input is padded to a multiple of 8 and the maps cropped back.
    """

    def __init__(
        self, in_ch: int = 3, width: int = 16, blocks: int = 5, mean=(0.485, 0.456, 0.5), std=(0.229, 0.224, 0.25)
    ):
        super().__init__()
        w = width
        self.register_buffer("mean", torch.tensor(mean, dtype=torch.float32).view(1, -1, 1, 1))
        self.register_buffer("std", torch.tensor(std, dtype=torch.float32).view(1, -1, 1, 1))
        self.encoder = nn.Sequential(_conv(in_ch, w, 5, 2, 2), _conv(w, 2 * w, 4, 2, 1), _conv(2 * w, 4 * w, 4, 2, 1))
        self.blocks = nn.Sequential(*[_Residual(4 * w) for _ in range(blocks)])
        self.decoder = nn.Sequential(_up(4 * w, 2 * w), _up(2 * w, w), _conv(w, w, 3, pad=1))
        self.heads = nn.Conv2d(w, len(MAPS), 1)

    def maps(self, x: torch.Tensor) -> torch.Tensor:
        """(N, C, S, S) images in [0, 1] -> (N, 5, S, S) raw maps (quality as a logit)."""
        s = x.shape[-1]
        pad = (-s) % 8
        x = F.pad((x - self.mean) / self.std, (0, pad, 0, pad))
        y = self.heads(self.decoder(self.blocks(self.encoder(x))))
        y = F.interpolate(y, scale_factor=2.0, mode="bilinear", align_corners=False)
        return y[..., :s, :s]

    def forward(self, images, targets=None):
        x = torch.stack(list(images)) if isinstance(images, (list, tuple)) else images
        raw = self.maps(x)
        if not self.training:
            return torch.cat([torch.sigmoid(raw[:, :1]), raw[:, 1:]], dim=1)
        if targets is None:
            raise ValueError("GRConv in training mode needs targets (dicts with maps)")
        t = torch.stack([tg["maps"] for tg in targets])
        q = t[:, :1]
        losses = {"loss_quality": F.binary_cross_entropy_with_logits(raw[:, :1], q)}
        # angle and widths where a grasp is drawn, as GR-ConvNet (its targets are zero elsewhere)
        n = q.sum().clamp(min=1.0)
        for i, name in enumerate(MAPS[1:], start=1):
            err = F.smooth_l1_loss(raw[:, i : i + 1], t[:, i : i + 1], reduction="none")
            losses[f"loss_{name}"] = (err * q).sum() / n
        return losses


def build_grconv(width: int, blocks: int, mean, std) -> GRConv:
    """The network on a 3-channel input normalised with ``mean`` and ``std``
    (:func:`autograsp.model.detector.input_norm` of ``model.input``)."""
    return GRConv(3, width, blocks, mean=mean, std=std)


def target_maps(rects, size: int) -> np.ndarray:
    """The (5, size, size) float32 training maps of rectangles (x, y, theta, w, h in the image's px, degrees).

    Each rectangle fills the centre :data:`CENTRE_SHARE` of its opening (its full jaw extent w) with quality 1,
    cos 2θ, sin 2θ, h / :data:`SCALE_PX` and w / :data:`SCALE_PX`; where rectangles overlap, the later one's
    values stand (GG-CNN). Pixels outside every rectangle are 0.

    >>> m = target_maps([[50, 40, 0.0, 6.0, 30.0]], 96)
    >>> int(m[0].sum()), [round(float(v), 2) for v in m[:, 40, 50]]   # about 10 x 6 px; cos 0 = 1, h = 30 px
    (77, [1.0, 1.0, 0.0, 0.3, 0.06])
    """
    r = R.as_rects(rects)
    out = np.zeros((len(MAPS), size, size), np.float32)
    if len(r) == 0:
        return out
    inner = r.copy()
    inner[:, 4] *= CENTRE_SHARE
    corners = R.to_corners(inner)
    t2 = np.deg2rad(2 * r[:, 2])
    values = np.stack([np.ones(len(r)), np.cos(t2), np.sin(t2), r[:, 4] / SCALE_PX, r[:, 3] / SCALE_PX], 1)
    mask = np.zeros((size, size), np.uint8)
    for c, v in zip(corners, values):
        mask[:] = 0
        # corners as px centres: OpenCV fills the polygon on the integer grid (shift 4: 1/16 px precision)
        cv2.fillPoly(mask, [np.round(c * 16).astype(np.int32)], 1, lineType=cv2.LINE_8, shift=4)
        on = mask.astype(bool)
        out[:, on] = v[:, None].astype(np.float32)
    return out


def decode_maps(
    maps: np.ndarray, bins: int, max_candidates: int = 100, min_quality: float = 0.01
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eval-mode maps (5, S, S) -> candidates (rects (N, 5) in the map's px, scores, angle classes).

    Candidates sit at the local maxima of the quality map smoothed with a Gaussian of :data:`QUALITY_SIGMA` px,
    at least :data:`PEAK_DISTANCE` px apart, quality at least ``min_quality``, the ``max_candidates`` best; θ is
    half the angle of (cos 2θ, sin 2θ) there, h and w the opening and jaw maps times :data:`SCALE_PX`. The angle
    class (:func:`autograsp.core.rect.angle_class`) is reported as the Faster R-CNN family's.
    """
    q = cv2.GaussianBlur(maps[0].astype(np.float32), (0, 0), QUALITY_SIGMA)
    # a local maximum: the largest value of its (2 d + 1)^2 window (a max filter by dilation). A ramp far below
    # float32's resolution, earlier pixels higher, breaks exact ties, so a plateau gives one maximum and two
    # maxima are always more than d px apart (what skimage's peak_local_max does, at a tenth of its cost here)
    H, W = q.shape
    ramp = q.astype(np.float64) - np.arange(H * W, dtype=np.float64).reshape(H, W) * (1e-9 / (H * W))
    k = 2 * PEAK_DISTANCE + 1
    top = cv2.dilate(ramp, np.ones((k, k), np.uint8), borderType=cv2.BORDER_CONSTANT, borderValue=-1.0)
    yy, xx = np.nonzero((ramp >= top) & (q >= min_quality))
    order = np.lexsort((xx, yy, -q[yy, xx]))[:max_candidates]  # best first; ties in raster order
    if len(order) == 0:
        return np.zeros((0, 5)), np.zeros(0, np.float32), np.zeros(0, np.int64)
    yy, xx = yy[order], xx[order]
    theta = R.wrap_angle(np.rad2deg(0.5 * np.arctan2(maps[2, yy, xx], maps[1, yy, xx])))
    h = np.clip(maps[3, yy, xx], 0, None) * SCALE_PX
    w = np.clip(maps[4, yy, xx], 0, None) * SCALE_PX
    rects = np.stack([xx.astype(np.float64), yy.astype(np.float64), theta, w, h], 1)
    return rects, q[yy, xx].astype(np.float32), R.angle_class(theta, bins)
