"""Incremental labelling (label/memo.py): a recording added to N is the only one labelled, and the tables and
masks equal those of a full run byte for byte."""

from __future__ import annotations

import filecmp
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from autograsp.config import Params
from autograsp.io.camera import Camera, write_camera
from autograsp.io.images import write_depth, write_rgb
from autograsp.io.recording import scan_recordings
from autograsp.io.tables import write_table
from autograsp.label import batch, memo
from autograsp.label.chain import label_recording

H, W = 120, 160


def _recording(seq: Path, seed: int) -> None:
    """A noisy table at 0.8 m (1 mm steps) with three boxes 6 cm high on a textured cloth; frame k has the
    first k boxes removed (3 pairs)."""
    rng = np.random.default_rng(seed)
    boxes = [(20 + 3 * seed % 7, 30, 70, 45), (90, 60, 140, 76), (30, 88, 80, 102)]
    cloth = rng.integers(40, 200, (H, W, 3), dtype=np.uint8)
    for k in range(len(boxes) + 1):
        d = np.full((H, W), 0.8, np.float32)
        rgb = cloth.copy()
        for x0, y0, x1, y1 in boxes[k:]:
            d[y0:y1, x0:x1] = 0.74
            rgb[y0:y1, x0:x1] = (200, 120, 40)
        d += rng.normal(0, 0.0015, d.shape).astype(np.float32)
        write_depth(seq / "depth" / f"{k:04d}.png", d, 0.001)
        write_rgb(seq / "rgb" / f"{k:04d}.png", rgb)
    write_camera(seq / "camera.json", Camera(W, H, 150.0, 150.0, 79.5, 59.5, 0.001))


@pytest.fixture()
def raw(tmp_path) -> Path:
    raw = tmp_path / "raw"
    for i in range(4):
        _recording(raw / "train" / f"rec{i:02d}", seed=i)
    _recording(raw / "test" / "rec00", seed=9)
    return raw


def _run(frames, root, out: Path, params=None):
    """The chain as the stages run it: masks always into the same folder (the tables hold their paths), then
    the tables and a copy of the masks kept in ``out``."""
    masks = Path(root).parent / "masks"
    shutil.rmtree(masks, ignore_errors=True)
    labels = label_recording(frames, root, params or Params(), masks, workers=1)
    for name in ("pairs", "grasps", "spines", "qa"):
        write_table(out / f"{name}.parquet", getattr(labels, name))
    shutil.copytree(masks, out / "masks")
    return labels


def _count_label_pair(monkeypatch) -> list:
    """Calls of the per-pair work of each step: 'mask' (masks), 'grasp' (grasps), 'propagate' (per sequence)."""
    from autograsp.label import propagate

    calls = []

    def counting(module, name, tag):
        real = getattr(module, name)

        def counted(*a, **k):
            calls.append(tag)
            return real(*a, **k)

        monkeypatch.setattr(module, name, counted)

    counting(batch, "label_pair", "mask")
    counting(batch, "grasp_pair", "grasp")
    counting(propagate, "propagate_sequence", "propagate")
    return calls


def _same_outputs(a: Path, b: Path) -> None:
    for name in ("pairs", "grasps", "spines", "qa"):
        assert filecmp.cmp(a / f"{name}.parquet", b / f"{name}.parquet", shallow=False), name
    pngs = sorted(p.relative_to(a / "masks") for p in (a / "masks").rglob("*.png"))
    assert pngs == sorted(p.relative_to(b / "masks") for p in (b / "masks").rglob("*.png"))
    for p in pngs:
        assert filecmp.cmp(a / "masks" / p, b / "masks" / p, shallow=False), p


@pytest.mark.slow  # labels 5 recordings 3-4 times (seconds)
def test_adding_one_recording_labels_only_it_and_equals_a_full_run(raw, tmp_path, monkeypatch):
    frames = scan_recordings(raw).frames
    new = (frames["split"] == "train") & (frames["sequence"] == "rec03")
    # the reference: every recording labelled from nothing, no memo
    monkeypatch.setenv(memo.ENV, "off")
    full = _run(frames, raw, tmp_path / "full")
    assert len(full.pairs) == 15 and full.qa["keep"].sum() >= 12 and len(full.grasps) > 0
    # a memo that has seen all but one recording
    monkeypatch.setenv(memo.ENV, str(tmp_path / "memo"))
    _run(frames[~new], raw, tmp_path / "before")
    calls = _count_label_pair(monkeypatch)
    _run(frames, raw, tmp_path / "incremental")
    # the new recording's three pairs are masked and grasped and its sequence propagated, nothing else
    assert sorted(calls) == ["grasp"] * 3 + ["mask"] * 3 + ["propagate"]
    _same_outputs(tmp_path / "full", tmp_path / "incremental")
    # and a second run labels nothing
    calls.clear()
    _run(frames, raw, tmp_path / "again")
    assert calls == []
    _same_outputs(tmp_path / "full", tmp_path / "again")


@pytest.mark.slow  # labels 5 recordings 3-4 times (seconds)
def test_a_changed_frame_or_param_relabels(raw, tmp_path, monkeypatch):
    frames = scan_recordings(raw).frames
    monkeypatch.setenv(memo.ENV, str(tmp_path / "memo"))
    _run(frames, raw, tmp_path / "a")
    calls = _count_label_pair(monkeypatch)
    # one depth PNG of one recording rewritten (a box moved): that recording only, its 3 pairs
    seq = raw / "train" / "rec01"
    _recording(seq, seed=11)
    out = _run(frames, raw, tmp_path / "b")
    assert calls.count("mask") == 3
    monkeypatch.setenv(memo.ENV, "off")
    _run(frames, raw, tmp_path / "ref")
    _same_outputs(tmp_path / "ref", tmp_path / "b")
    assert len(out.pairs) == 15
    # a labelling param changes every key
    monkeypatch.setenv(memo.ENV, str(tmp_path / "memo"))
    calls.clear()
    p = Params()
    _run(frames, raw, tmp_path / "c", replace(p, refine=replace(p.refine, sigma=1.5)))
    assert calls.count("mask") == 15


def test_the_masks_folder_may_move(raw, tmp_path, monkeypatch):
    # grasps and propagation count a mask by its bytes, not its path: labelled into another folder, only
    # the masks are written again (from the memo), nothing is recomputed
    frames = scan_recordings(raw).frames
    monkeypatch.setenv(memo.ENV, str(tmp_path / "memo"))
    p = Params()
    label_recording(frames, raw, p, tmp_path / "m1", workers=1)
    calls = _count_label_pair(monkeypatch)
    b = label_recording(frames, raw, p, tmp_path / "m2", workers=1)
    assert calls == []
    assert (tmp_path / "m2" / "train" / "rec00" / "0000.png").is_file() and len(b.grasps) > 0


@pytest.mark.slow  # labels 5 recordings 3-4 times (seconds)
def test_a_damaged_entry_is_computed_anew(raw, tmp_path, monkeypatch):
    frames = scan_recordings(raw).frames
    monkeypatch.setenv(memo.ENV, str(tmp_path / "memo"))
    _run(frames, raw, tmp_path / "a")
    for f in (tmp_path / "memo").rglob("*.pkl"):
        f.write_bytes(b"not a pickle")
    calls = _count_label_pair(monkeypatch)
    _run(frames, raw, tmp_path / "b")
    assert calls.count("mask") == 15
    _same_outputs(tmp_path / "a", tmp_path / "b")


_HITS = {1: "hit-1", 3: "hit-3", 4: "hit-4"}


def _job(j, cached_only=False):
    """A memo-aware job: jobs in _HITS are memo hits, the others are computed (and say in which process)."""
    import os

    if j in _HITS:
        return (_HITS[j], os.getpid())
    return None if cached_only else (f"computed-{j}", os.getpid())


def test_map_cached_takes_hits_here_and_starts_a_pool_only_for_two_misses(monkeypatch, tmp_path):
    """After one recording is added every other one is a hit: they are read in this process, and the one miss
    is computed here too, not in a pool whose start costs more than the hits (bench/scale.py, add one)."""
    import os

    from autograsp.label import memo

    monkeypatch.setenv(memo.ENV, str(tmp_path))
    me = os.getpid()
    one_miss = memo.map_cached(_job, [1, 2, 3], workers=2)
    assert [r for r, _ in one_miss] == ["hit-1", "computed-2", "hit-3"]
    assert all(pid == me for _, pid in one_miss)  # no pool for one miss
    two = memo.map_cached(_job, [0, 1, 2, 3, 4, 5], workers=2)
    assert [r for r, _ in two] == ["computed-0", "hit-1", "computed-2", "hit-3", "hit-4", "computed-5"]
    assert {pid for (r, pid) in two if r.startswith("hit")} == {me}
    assert all(pid != me for (r, pid) in two if r.startswith("computed"))  # the misses went to the pool
    # without a memo every job is computed, in the pool as before
    monkeypatch.setenv(memo.ENV, "off")
    off = memo.map_cached(_job, [0, 2], workers=2)
    assert [r for r, _ in off] == ["computed-0", "computed-2"] and all(pid != me for _, pid in off)
    assert [r for r, _ in memo.map_cached(_job, [0, 2], workers=1)] == ["computed-0", "computed-2"]


def test_file_digest_follows_a_rewritten_file(tmp_path):
    """The per-process digest cache is keyed by size and modification time: a rewritten file is hashed anew."""
    import os

    from autograsp.label import memo

    f = tmp_path / "d.png"
    f.write_bytes(b"one")
    a = memo.file_digest(f)
    assert memo.file_digest(f) == a
    f.write_bytes(b"two")  # same size, another content
    os.utime(f, ns=(os.stat(f).st_atime_ns, os.stat(f).st_mtime_ns + 1_000_000))
    assert memo.file_digest(f) != a
    assert memo.file_digest(tmp_path / "none.png").startswith(b"missing:")
