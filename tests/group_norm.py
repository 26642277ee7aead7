"""GroupNorm in the backbone, for the training tests whose per-image computation must not depend on the batch.

``model.norm: group`` was removed (measured no gain, docs/results.md's archive); the detector builds its
ResNet with BatchNorm. :func:`use_group_norm` swaps the resnet18 constructor of
:data:`autograsp.model.detector.BACKBONES` for one with GroupNorm (32 groups), so that 2 data-parallel
processes follow 1 (``tests/test_ddp.py``) and a resumed training on tiny images ends as an uninterrupted one
(``tests/test_stream.py``).
"""

from __future__ import annotations


def use_group_norm() -> None:
    import torch
    import torchvision

    from autograsp.model import detector

    _, weights, channels = detector.BACKBONES["resnet18"]

    def resnet18(weights=None, norm_layer=None):
        return torchvision.models.resnet18(weights=weights, norm_layer=lambda c: torch.nn.GroupNorm(32, c))

    detector.BACKBONES["resnet18"] = (resnet18, weights, channels)
