"""Streaming training data (autograsp.model.stream): ranks and DataLoader workers split every epoch exactly,
the order is fixed by seed and world size, a resumed stream gives the batches of an uninterrupted one, and
the rows decode to the in-memory dataset's tensors."""

from __future__ import annotations

import itertools

import cv2
import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from autograsp.augment import read_shards
from autograsp.io.images import encode_png
from autograsp.io.schemas import SHARD

from group_norm import use_group_norm
from lazy import lazy

torch = lazy("torch")
pytestmark = pytest.mark.torch  # its tests share the one xdist worker that imports torch (conftest.py)
mdata = lazy("autograsp.model.data")
mstream = lazy("autograsp.model.stream")
mtrain = lazy("autograsp.model.train")

SIZE = 24


def _row(k: int, rng, with_depth=True, rects=True) -> dict:
    img = rng.integers(0, 255, (SIZE, SIZE, 3), dtype=np.uint8)
    dep = rng.integers(900, 1100, (SIZE, SIZE)).astype(np.uint16)
    r = [[12.0 + k % 5, 10.0, float(k % 180 - 90), 6.0, 9.0]] if rects else []
    return dict(
        image_id=f"train/s/{k:04d}#000",
        split="train",
        frame_key=f"train/s/{k:04d}",
        source_pair="p",
        variant=0,
        rgb_png=encode_png(cv2.cvtColor(img, cv2.COLOR_RGB2BGR)),
        depth_png=encode_png(dep) if with_depth else b"",
        auto_rects=r,
        manual_rects=[],
        transform=[1.0, 0, 0, 0, 1.0, 0],
        angle_deg=0.0,
        scale=1.0,
    )


def write_shards(folder, sizes=(10, 7, 5), row_group=4, with_depth=True):
    """Shards of ``sizes`` rows in row groups of ``row_group``; every fourth row has no auto rectangle."""
    rng = np.random.default_rng(0)
    folder.mkdir(parents=True, exist_ok=True)
    k = 0
    for i, n in enumerate(sizes):
        rows = []
        for _ in range(n):
            rows.append(_row(k, rng, with_depth, rects=k % 4 != 3))
            k += 1
        pq.write_table(
            pa.Table.from_pylist(rows, schema=SHARD),
            folder / f"shard-{i:05d}.parquet",
            row_group_size=row_group,
            compression="none",
        )
    return folder


@pytest.fixture(scope="module")
def shards(tmp_path_factory):
    return write_shards(tmp_path_factory.mktemp("stream") / "train")


def _stream(shards, **kw):
    args = dict(batch_size=3, seed=0, bins=19, mode="rgd", shuffle_buffer=5)
    args.update(kw)
    return mstream.ShardStream(mstream.ShardIndex.build(shards, "auto"), **args)


def _as_is(b):
    return b


def _loader(ds, workers):
    return torch.utils.data.DataLoader(ds, batch_size=None, num_workers=workers, collate_fn=_as_is)


def test_index_numbers_the_rows_with_rectangles_as_the_memory_dataset_does(shards):
    index = mstream.ShardIndex.build(shards, "auto")
    table = read_shards(shards)
    assert index.n == 22 - 5 == len(mdata.ShardDataset(table, "auto", 19, "rgd"))
    assert len(index.keep) == 3 + 2 + 2  # row groups of 4 rows: 10 -> 3, 7 -> 2, 5 -> 2
    assert mstream.stream_fingerprint(index) == mtrain.data_fingerprint(
        mdata.ShardDataset(table, "auto", 19).t, "auto_rects"
    )


@pytest.mark.parametrize("world,workers", [(1, 0), (2, 2), (3, 1), (4, 2)])
def test_ranks_and_workers_take_every_row_once_per_epoch(shards, world, workers):
    ids, counts = [], []
    for rank in range(world):
        got = [i for _, _, b in _loader(_stream(shards, world=world, rank=rank, epochs=1), workers) for i in b]
        ids += got
        counts.append(len(got))
    assert sorted(ids) == list(range(17))  # none twice, none lost
    assert max(counts) - min(counts) <= 1  # each rank's share: floor or ceil(17 / world)


@pytest.mark.slow  # about a second (CLI, the whole chain, or many frames): make test runs it, make test-fast does not
def test_order_is_set_by_seed_and_world_not_by_the_workers(shards):
    def first(workers, seed=0, rank=1):
        it = _loader(_stream(shards, seed=seed, world=2, rank=rank), workers)
        return [b for _, _, b in itertools.islice(it, 12)]  # 12 batches of 3: four epochs of this rank's 8-9 rows

    a = first(0)
    assert a == first(1) == first(2)
    assert all(len(b) == 3 for b in a)  # the stream never runs dry: every rank gives full batches forever
    assert a != first(0, seed=1) and a != first(0, rank=0)
    assert list(itertools.islice(_stream(shards, world=2, rank=1).order(), 36)) == sum(a, [])


def test_a_resumed_stream_gives_the_batches_of_an_uninterrupted_one(shards):
    full = list(itertools.islice(iter(_stream(shards)), 14))
    for start in (1, 5, 9):  # within the first epoch and well past it (rows of two epochs in the buffer)
        tail = list(itertools.islice(iter(_stream(shards, start_batch=start)), 14 - start))
        assert [b for _, _, b in tail] == [b for _, _, b in full[start:]]
        for (ia, ta, _), (ib, tb, _) in zip(full[start:], tail):
            assert all(torch.equal(x, y) for x, y in zip(ia, ib))
            assert all(torch.equal(x["boxes"], y["boxes"]) for x, y in zip(ta, tb))


def test_rows_decode_to_the_memory_datasets_tensors(shards):
    ds = mdata.ShardDataset(read_shards(shards), "auto", 19, "rgd")
    images, tg, ids = next(iter(_stream(shards, batch_size=8)))
    for im, t, i in zip(images, tg, ids):
        ref_im, ref_t = ds[i]
        assert torch.equal(im, ref_im) and torch.equal(t["boxes"], ref_t["boxes"])
        assert torch.equal(t["labels"], ref_t["labels"])


def test_shuffle_buffer_bounds_how_far_a_row_moves(shards):
    read_order = [
        i
        for p in (mstream.rank_pieces(mstream.ShardIndex.build(shards, "auto"), 0, 1, 0, e) for e in range(3))
        for g, a, b in p
        for i in (mstream.ShardIndex.build(shards, "auto").first[g] + np.arange(a, b)).tolist()
    ]
    assert list(itertools.islice(_stream(shards, shuffle_buffer=0).order(), 51)) == read_order
    for size in (3, 8):
        out = list(itertools.islice(_stream(shards, shuffle_buffer=size).order(), 51 - size))
        assert out != read_order[: len(out)]
        # the p-th row out was read among the first p + size rows, and each epoch's rows all come out
        seen = [read_order.index(i) for i in out[: 17 - size]]
        assert all(s < p + size for p, s in enumerate(seen))


def test_rgd_on_shards_without_depth_names_augment_with_depth(tmp_path):
    folder = write_shards(tmp_path / "train", sizes=(4,), with_depth=False)
    with pytest.raises(ValueError, match="augment.with_depth"):
        next(iter(_stream(folder)))
    assert len(next(iter(_stream(folder, mode="rgb")))[0]) == 3


def test_no_rows_with_rectangles_is_refused(shards):
    with pytest.raises(ValueError, match="manual"):
        mstream.ShardStream(mstream.ShardIndex.build(shards, "manual"), 2, 0, 19)


@pytest.mark.slow  # three short trainings: about 30 s of CPU
def test_training_on_the_stream_resumes_as_an_uninterrupted_run(shards, tmp_path, monkeypatch):
    """Stopped after its step-3 working checkpoint and run again, a streamed training ends with the losses
    and weights of an uninterrupted one (the stream skips 3 batches; the generators come back)."""
    import autograsp.model.train as T
    from autograsp.model.detector import BACKBONES, DetectorConfig

    torch.set_num_threads(2)
    monkeypatch.setitem(BACKBONES, "resnet18", BACKBONES["resnet18"])  # undone after the test
    use_group_norm()
    cfg = DetectorConfig(
        size=SIZE,
        crop_px=SIZE,
        head_width=16,
        roi_batch=16,
        rpn_pre_nms_train=20,
        rpn_post_nms_train=8,
        rpn_pre_nms_test=20,
        rpn_post_nms_test=8,
    )
    from autograsp.config import TrainParams

    run = TrainParams(
        labels="auto",
        iterations=6,
        batch_size=2,
        lr=1e-3,
        schedule="constant",
        warmup_steps=0,
        checkpoint_every=3,
        data="stream",
        shuffle_buffer=4,
    )
    kw = dict(progress=False, log=lambda *_: None)
    full = T.train(shards, cfg, run, 0, out_path=tmp_path / "full.pt", resume_path=tmp_path / "full_last.pt", **kw)
    real_save = T.save_checkpoint

    def save_then_stop(path, model, optimizer, step, *a):
        real_save(path, model, optimizer, step, *a)
        if step == 3:
            raise KeyboardInterrupt

    monkeypatch.setattr(T, "save_checkpoint", save_then_stop)
    with pytest.raises(KeyboardInterrupt):
        T.train(shards, cfg, run, 0, out_path=tmp_path / "d.pt", resume_path=tmp_path / "last.pt", **kw)
    monkeypatch.setattr(T, "save_checkpoint", real_save)
    s = T.train(shards, cfg, run, 0, out_path=tmp_path / "d.pt", resume_path=tmp_path / "last.pt", **kw)
    a, b = (torch.load(tmp_path / n, weights_only=True) for n in ("full.pt", "d.pt"))
    assert (full["steps"], s["steps"], s["timing"]["steps_run"], full["images"]) == (6, 6, 3, 17)
    assert b["train"]["stream"] == {"shuffle_buffer": 4, "world": 1} and b["losses"] == a["losses"]
    assert all(torch.equal(v, b["state_dict"][k]) for k, v in a["state_dict"].items())
    with pytest.raises(ValueError, match="shard folder"):
        T.train(read_shards(shards), cfg, run, 0, out_path=tmp_path / "x.pt", **kw)


def _background_shards(folder, n=5):
    """``n`` rows of split ``background`` (a cleared frame's views): no rectangle of either set."""
    rng = np.random.default_rng(1)
    folder.mkdir(parents=True, exist_ok=True)
    rows = [
        {**_row(100 + k, rng, rects=False), "split": "background", "image_id": f"train/s/9999#{k:03d}"}
        for k in range(n)
    ]
    pq.write_table(
        pa.Table.from_pylist(rows, schema=SHARD), folder / "shard-00000.parquet", row_group_size=4, compression="none"
    )
    return folder


def test_background_rows_are_all_kept_with_no_rectangle_in_memory_and_streamed(tmp_path):
    fg = write_shards(tmp_path / "train")
    bg = _background_shards(tmp_path / "background")
    index = mstream.ShardIndex.build(fg, "auto", bg)
    table = pd.concat([read_shards(fg), read_shards(bg)], ignore_index=True)
    ds = mdata.ShardDataset(table, "auto", 19, "rgd")
    # 17 rows with a rectangle (every fourth train row has none and stays out), then all 5 background rows
    assert index.n == 17 + 5 == len(ds) == mstream.ShardIndex.build(fg, "manual", bg).n + 17
    assert mstream.stream_fingerprint(index) == mtrain.data_fingerprint(ds.t, "auto_rects")
    assert mstream.ShardIndex.build(fg, "auto").n == 17  # without the folder: as before
    _, target = ds[len(ds) - 1]
    assert target["boxes"].shape == (0, 4) and target["labels"].shape == (0,)
    streamed = [tg for _, tgs, _ in _stream_with(index) for tg in tgs]
    assert len(streamed) == 22 and sum(len(t["boxes"]) == 0 for t in streamed) == 5


def _stream_with(index):
    return mstream.ShardStream(index, batch_size=3, seed=0, bins=19, mode="rgd", shuffle_buffer=5, epochs=1)
