"""model/anchors.py: anchors fitted to the training boxes (model.anchors: fitted), kept in the checkpoint."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from lazy import lazy

from autograsp.model.anchors import fit_anchors, shard_rects, with_fitted_anchors

torch = lazy("torch")
mdet = lazy("autograsp.model.detector")
mpred = lazy("autograsp.model.predict")


def _shards(folder, boxes_per_image):
    """Two shards of images whose auto rectangles have the given (w, h) each; manual ones are 2x larger."""
    folder.mkdir(parents=True, exist_ok=True)
    half = len(boxes_per_image) // 2
    for i, part in enumerate((boxes_per_image[:half], boxes_per_image[half:])):
        auto = [[[50.0, 60.0, 30.0, w, h] for w, h in img] for img in part]
        manual = [[[50.0, 60.0, 30.0, 2 * w, 2 * h] for w, h in img] for img in part]
        pq.write_table(pa.table({"auto_rects": auto, "manual_rects": manual}), folder / f"shard-{i:05d}.parquet")


def test_fit_anchors_are_the_box_quantiles():
    rng = np.random.default_rng(0)
    w, h = rng.uniform(10, 16, 1000), rng.uniform(20, 30, 1000)
    r = np.stack([np.zeros(1000), np.zeros(1000), np.zeros(1000), w, h], axis=1)
    sizes, ratios = fit_anchors(r)
    expect = np.percentile(np.sqrt(w * h), [10, 50, 90])
    assert np.allclose(sizes, expect, atol=0.25) and sizes == sorted(sizes)
    assert np.allclose(ratios, np.percentile(w / h, [10, 50, 90]), atol=0.005)
    assert fit_anchors(np.array([[0, 0, 0, 12.0, 24.0]] * 5)) == ([17.0], [0.5])  # equal quantiles: one anchor
    with pytest.raises(ValueError, match="no label rectangle"):
        fit_anchors(np.zeros((0, 5)))


def test_shard_rects_reads_every_image_of_every_shard(tmp_path):
    boxes = [[(10.0, 20.0)], [], [(12.0, 24.0), (11.0, 22.0)], [(9.0, 18.0)]]
    _shards(tmp_path, boxes)
    r = shard_rects(tmp_path, "auto")
    assert r.shape == (4, 5) and sorted(r[:, 3]) == [9.0, 10.0, 11.0, 12.0]
    assert sorted(shard_rects(tmp_path, "manual")[:, 3]) == [18.0, 20.0, 22.0, 24.0]


@pytest.mark.torch
def test_fitted_anchors_go_into_the_config_and_the_checkpoint(tmp_path):
    boxes = [[(10.0 + i % 5, 24.0 + i % 7)] for i in range(40)]
    _shards(tmp_path / "train", boxes)
    cfg = mdet.DetectorConfig(backbone="resnet18", size=96, crop_px=96, anchors="fitted")
    fitted = with_fitted_anchors(cfg, tmp_path / "train", "auto", log=lambda *_: None)
    sizes, ratios = fit_anchors(shard_rects(tmp_path / "train", "auto"))
    assert fitted.anchor_sizes == sizes and fitted.aspect_ratios == ratios and sizes != list(cfg.anchor_sizes)
    # the manual boxes are twice as large: so are their anchors
    man = with_fitted_anchors(cfg, tmp_path / "train", "manual", log=lambda *_: None)
    assert np.allclose(man.anchor_sizes, [2 * s for s in sizes], atol=0.5)
    # fixed anchors and the pixel-wise family are left as they are
    fixed = mdet.DetectorConfig(anchors="fixed")
    assert with_fitted_anchors(fixed, tmp_path / "train", "auto") is fixed
    grconv = mdet.DetectorConfig(family="grconv", anchors="fitted")
    assert with_fitted_anchors(grconv, tmp_path / "train", "auto") is grconv
    # the network has one anchor per size and ratio, and a checkpoint reloads with the fitted ones
    net = mdet.build_detector(fitted)
    assert net.rpn.head.cls_logits.out_channels == len(sizes) * len(ratios)
    ck = tmp_path / "d.pt"
    torch.save({"config": fitted.to_dict(), "state_dict": net.state_dict()}, ck)
    back = mpred.Detector.load(ck)
    assert back.cfg.anchor_sizes == sizes and back.cfg.anchors == "fitted"
    # a checkpoint from before model.anchors (no key) had fixed anchors
    d = fitted.to_dict()
    d.pop("anchors")
    assert mdet.DetectorConfig.from_dict(d).anchors == "fixed"
