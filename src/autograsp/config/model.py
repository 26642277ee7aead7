"""Blocks ``model``, ``train`` and ``profiles``: the detector and its training (``model/``; stages train,
finetune, evaluate and trials load the detector)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from autograsp.config.core import Block

#: ``model.input`` modes whose third channel comes from the shards' depth column: ``rgd`` (depth, Chu et al.)
#: and ``rgh`` (height above the support, :mod:`autograsp.scene.height`)
DEPTH_INPUTS = ("rgd", "rgh")


@dataclass(frozen=True)
class ModelParams(Block):
    BLOCK = "model"
    family: Literal["frcnn", "grconv"] = "frcnn"  # Faster R-CNN (Chu et al.) | pixel-wise (GR-ConvNet style)
    backbone: Literal["resnet18", "resnet50"] = "resnet18"
    backbone_weights: str = ""
    angle_bins: int = 19
    input: Literal["rgb", "rgd", "rgh"] = "rgd"  # rgh: blue = height above the support (autograsp.scene.height)
    anchors: Literal["fixed", "fitted"] = "fitted"  # fitted: sizes, ratios from the training boxes (model/anchors.py)
    anchor_sizes: tuple[float, ...] = (8, 16, 24, 28)  # fixed: these (Chu et al.'s)
    aspect_ratios: tuple[float, ...] = (0.5, 1.0, 2.0)
    rpn_pre_nms_train: int = 300
    rpn_post_nms_train: int = 150
    rpn_pre_nms_test: int = 300
    rpn_post_nms_test: int = 50
    roi_batch: int = 64
    roi_sampling: int = 1
    head_width: int = 256
    grconv_width: int = 16  # grconv: channels of its first layer (GR-ConvNet: 32)
    grconv_blocks: int = 5  # grconv: residual blocks at 1/8 of the input (GR-ConvNet: 5)

    def validate(self) -> None:
        if self.grconv_width < 1 or self.grconv_blocks < 0:
            raise ValueError("grconv_width must be >= 1 and grconv_blocks >= 0")


@dataclass(frozen=True)
class TrainParams(Block):
    BLOCK = "train"
    profile: str = "cpu"
    labels: Literal["auto", "manual"] = "auto"
    iterations: int = 1500
    batch_size: int = 4
    lr: float = 3e-4
    schedule: Literal["constant", "cosine"] = "cosine"
    warmup_steps: int = 100
    device: Literal["auto", "cpu", "cuda"] = "auto"
    checkpoint_every: int = 250
    threads: int = 2
    seed: int = 0  # added to `seed` for this run only (init, sampling, image order): repeats
    data: Literal["memory", "stream"] = "memory"  # memory: the shards held whole | stream: read row group by row group
    shuffle_buffer: int = 1000  # stream: images in the shuffle buffer (memory flat in the dataset size)
    loader_workers: int = 0  # DataLoader worker processes decoding the PNGs (0: the training process)
    processes: int = 1  # > 1: the stage restarts itself under torchrun, data-parallel (GPUs or CPU)

    def validate(self) -> None:
        if self.shuffle_buffer < 0 or self.loader_workers < 0:
            raise ValueError("shuffle_buffer, loader_workers: must be >= 0")
        if self.processes < 1 or self.batch_size % self.processes:
            raise ValueError(f"processes: must be >= 1 and divide batch_size ({self.batch_size}, the global batch)")


def default_profiles() -> dict:
    """Block ``profiles``: named overlays of model.* and train.* keys (``train.profile`` picks one)."""
    return {
        "cpu": {},
        "paper": {
            "backbone": "resnet50",
            "iterations": 50000,
            "batch_size": 8,
            "device": "cuda",
            "roi_batch": 128,
            "roi_sampling": 2,
            "rpn_pre_nms_train": 600,
            "rpn_post_nms_train": 300,
            "lr": 0.0001,
            "schedule": "constant",
            "warmup_steps": 0,
        },
    }
