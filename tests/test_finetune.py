"""Stage finetune: it starts from the pre-trained weights, learns only the drawn frames' manual labels."""

import pytest

from test_model import SMALL, _tiny_table

from lazy import lazy

torch = lazy("torch")
pytestmark = pytest.mark.torch  # its tests share the one xdist worker that imports torch (conftest.py)
mfinetune = lazy("autograsp.model.finetune")
mdet = lazy("autograsp.model.detector")
mtrain = lazy("autograsp.model.train")


def _table():
    t = _tiny_table(n=8)
    t["frame_key"] = [f"train/p/{i // 2:04d}" for i in range(len(t))]  # 4 frames, 2 variants each
    # manual labels on frames 0..2 only: the same bars, a slightly different opening
    t["manual_rects"] = [[[r[0][0], r[0][1], -90.0, 8.0, 22.0]] if i < 6 else [] for i, r in enumerate(t["auto_rects"])]
    return t


def test_pick_frames_nested_and_only_labelled():
    t = _table()
    assert mfinetune.pick_frames(t, -1, 0) == mfinetune.pick_frames(t, 3, 0)
    assert set(mfinetune.pick_frames(t, -1, 0)) == {"train/p/0000", "train/p/0001", "train/p/0002"}
    assert mfinetune.pick_frames(t, 1, 0) == mfinetune.pick_frames(t, 2, 0)[:1]
    # the draw depends on the seed and the labelled frames only, not on the table's row order
    assert mfinetune.pick_frames(t.sample(frac=1.0, random_state=3), -1, 0) == mfinetune.pick_frames(t, -1, 0)
    assert len({tuple(mfinetune.pick_frames(t, -1, s)) for s in range(8)}) > 1


@pytest.mark.slow
def test_finetune_starts_from_the_pretrained_weights(tmp_path):
    torch.set_num_threads(2)
    cfg = mdet.DetectorConfig(**SMALL)
    from autograsp.config import TrainParams

    run = TrainParams(labels="auto", iterations=10, batch_size=2, lr=1e-4, schedule="constant", warmup_steps=0)
    mtrain.train(_table(), cfg, run, 0, out_path=tmp_path / "pre.pt", progress=False, log=lambda *_: None)
    pre = torch.load(tmp_path / "pre.pt", weights_only=True)
    # a vanishing learning rate: the fine-tuned weights are the pre-trained ones (not a random init)
    s = mfinetune.finetune(
        _table(),
        tmp_path / "pre.pt",
        1,
        1,
        2,
        1e-12,
        0,
        schedule="constant",
        warmup_steps=0,
        device="cpu",
        out_path=tmp_path / "ft.pt",
        log=lambda *_: None,
    )
    ft = torch.load(tmp_path / "ft.pt", weights_only=True)
    assert s["frames"] == 1 and s["images"] == 2 and ft["train"]["labels"] == "manual"
    assert ft["config"] == pre["config"]
    # (weights only: batch-norm running statistics move in training mode whatever the learning rate)
    diff = max(
        float((ft["state_dict"][k].float() - v.float()).abs().max())
        for k, v in pre["state_dict"].items()
        if v.dtype.is_floating_point and "running_" not in k
    )
    assert diff < 1e-6
    # a real learning rate moves the weights the optimiser updates (trainable parameters only: batch-norm
    # running statistics would move without any optimiser step, and frozen layers must not move at all)
    mfinetune.finetune(
        _table(),
        tmp_path / "pre.pt",
        2,
        3,
        2,
        1e-3,
        0,
        schedule="constant",
        warmup_steps=0,
        device="cpu",
        out_path=tmp_path / "ft2.pt",
        log=lambda *_: None,
    )
    ft2 = torch.load(tmp_path / "ft2.pt", weights_only=True)
    trainable = {n for n, q in mdet.build_detector(cfg, pretrained=False).named_parameters() if q.requires_grad}
    step = {
        k: float((ft2["state_dict"][k].float() - v.float()).abs().max())
        for k, v in pre["state_dict"].items()
        if v.dtype.is_floating_point and "running_" not in k
    }
    assert trainable and trainable <= set(step)
    moved = sorted(k for k in trainable if step[k] > 1e-5)
    assert len(moved) > 0.8 * len(trainable), f"only {len(moved)} of {len(trainable)} trainable tensors moved"
    assert all(step[k] == 0.0 for k in set(step) - trainable)  # frozen tensors stay as pre-trained
    with pytest.raises(ValueError, match="0"):
        mfinetune.finetune(
            _table(),
            tmp_path / "pre.pt",
            0,
            1,
            2,
            1e-4,
            0,
            schedule="constant",
            warmup_steps=0,
            device="cpu",
            out_path=tmp_path / "x.pt",
        )
