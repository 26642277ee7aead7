"""Dense labels, order kept: a removed log's label goes back to the frames where it was provably free."""

import numpy as np
import pandas as pd
import pytest

from autograsp.core import rect as R
from autograsp.config import DiffParams, Params
from autograsp.label.motion import Motion
from autograsp.label.propagate import (
    change_mask,
    earliest_free_frame,
    guarded_region,
    labels_per_frame,
    pair_motions,
    propagate_labels,
    propagate_sequence,
)
from conftest import capsule_mask

# the labeller's default threshold and the fixed metric one: propagation must work with either
METHODS = sorted({"metric", DiffParams().method})
SHAPE = (120, 200)
GROUND = 1.0  # m
FX = 600.0  # px


def _pile(noise_m: float = 0.003, seed: int = 0, d_height: float = 0.06):
    """Five frames of a scene seen from above (depth in m, Gaussian noise of ``noise_m`` per frame) and the
    masks of the four removals.

    Log A (on the ground, y 30) is taken at pair 3. Log B rests across A and is taken at pair 1, so A is
    free from frame 2 on. Log C (far away, y 95) is taken at pair 0, log D (3 px beside A's end) at pair 2.
    D's top lies ``d_height`` above the ground (A's: 0.06 m).
    """
    a = capsule_mask(SHAPE, (20, 30), (120, 30), 8)
    b = capsule_mask(SHAPE, (60, 10), (70, 60), 6)
    c = capsule_mask(SHAPE, (20, 95), (110, 95), 7)
    d = capsule_mask(SHAPE, (139, 30), (180, 30), 8)  # A ends at x 128, D starts at x 131
    order = [c, b, d, a]  # removal order
    rng = np.random.default_rng(seed)
    depths = []
    for i in range(5):
        z = np.full(SHAPE, GROUND, np.float32)
        for m, h in [(a, 0.06), (c, 0.06), (d, d_height), (b, 0.12)]:  # drawn lowest first; B lies on top of A
            if any(m is lm for lm in order[i:]):
                z[m > 0] = GROUND - h
        depths.append(z + rng.normal(0, noise_m, SHAPE).astype(np.float32))
    # the mask of each pair is what its removal uncovered
    return depths, {f"train/s/{k:04d}": m for k, m in enumerate(order)}


def _rects(k: int, n: int = 3) -> pd.DataFrame:
    r = np.array([[40.0 + 30 * i, 30.0, 90.0, 10.0, 20.0] for i in range(n)])
    return R.to_frame(
        r,
        pair_id=f"train/s/{k:04d}",
        split="train",
        sequence="s",
        frame=k,
        removal_index=k + 1,
        rgb_path=f"rgb/{k:04d}.png",
    ).assign(source="auto", removal_rank=0)


def _frames():
    return [dict(frame=i, rgb_path=f"rgb/{i:04d}.png", fx=FX) for i in range(5)]


@pytest.mark.parametrize("method", METHODS)
def test_change_mask_drops_noise_keeps_an_object(method):
    diff = DiffParams(method=method)
    depths, masks = _pile()
    ch = change_mask(depths[0], depths[1], diff, 4)  # C removed
    c = masks["train/s/0000"] > 0
    assert ch[c].mean() > 0.9 and not ch[~guarded_region(c, 3)].any()
    if method == "metric":  # 8 mm at 1 m is 1.9 sigma of a 3 mm noise difference: without an opening,
        raw = change_mask(depths[0], depths[1], diff, 1)  # noise is everywhere
        assert raw[~guarded_region(c, 3)].sum() > 100


def test_earliest_free_frame_stops_at_the_last_change():
    r = np.zeros((4, 4), bool)
    r[1, 1] = True
    hit, calm = r.copy(), np.zeros((4, 4), bool)
    assert earliest_free_frame(r, [calm, calm, calm], 3) == 0
    assert earliest_free_frame(r, [calm, hit, calm], 3) == 2
    assert earliest_free_frame(r, [calm, calm, hit], 3) == 3  # changed right before: no propagation
    assert earliest_free_frame(r, [calm, None, calm], 3) == 2  # unknown depth proves nothing


@pytest.mark.parametrize("method", METHODS)
def test_a_label_goes_back_until_something_rested_on_it(method):
    depths, masks = _pile()
    rects = pd.concat([_rects(k) for k in range(4)], ignore_index=True)
    out = propagate_sequence(rects, masks, depths, _frames(), DiffParams(method=method), margin_m=0.0, noise_px=4)
    got = {(p, f): r for (p, f), r in out.groupby(["pair_id", "frame"])["removal_rank"].first().items()}
    # A (pair 3): free since B went at pair 1 -> frame 2 (rank 1); D beside it does not count without margin
    # B (pair 1): nothing on it -> frame 0 (rank 1); D (pair 2): -> frames 0, 1; C (pair 0): first frame
    assert got == {("train/s/0003", 2): 1, ("train/s/0001", 0): 1, ("train/s/0002", 0): 2, ("train/s/0002", 1): 1}
    # rows are the source's rectangles, on the labelled frame's image, source pair and removal kept
    a = out[(out["pair_id"] == "train/s/0003")]
    assert np.array_equal(R.from_frame(a), R.from_frame(_rects(3)))
    assert set(a["rgb_path"]) == {"rgb/0002.png"} and set(a["removal_index"]) == {4}


@pytest.mark.parametrize("method", METHODS)
def test_the_margin_guards_the_neighbourhood(method):
    depths, masks = _pile()
    rects = pd.concat([_rects(k) for k in range(4)], ignore_index=True)
    wide = propagate_sequence(
        rects, masks, depths, _frames(), DiffParams(method=method), margin_m=8 * (GROUND - 0.06) / FX, noise_px=4
    )
    # D (taken at pair 2) lay 3 px beside A: with an 8 px guard A gets no earlier frame
    assert "train/s/0003" not in set(wide["pair_id"])
    assert ("train/s/0002", 0) in set(zip(wide["pair_id"], wide["frame"]))  # D itself still goes back


@pytest.mark.parametrize("method", METHODS)
def test_a_moved_camera_stops_propagation(method):
    diff = DiffParams(method=method)
    a = capsule_mask(SHAPE, (20, 30), (120, 30), 8)
    base = np.full(SHAPE, GROUND, np.float32)
    base[a > 0] = GROUND - 0.06
    moved = np.roll(base, (6, 6), axis=(0, 1))  # the camera was bumped after frame 0: the view moved 6 px
    rng = np.random.default_rng(0)
    depths = [
        z + rng.normal(0, 0.003, SHAPE).astype(np.float32)
        for z in (base, moved, moved, moved, np.full(SHAPE, GROUND, np.float32))
    ]
    mask = {"train/s/0003": np.roll(a, (6, 6), axis=(0, 1))}
    out = propagate_sequence(_rects(3), mask, depths, _frames(), diff, margin_m=0.0, noise_px=4)
    assert sorted(set(zip(out["frame"], out["removal_rank"]))) == [(1, 2), (2, 1)]  # not frame 0
    depths[2] = None  # an unreadable frame: nothing before it is proven
    assert len(propagate_sequence(_rects(3), mask, depths, _frames(), diff, margin_m=0.0, noise_px=4)) == 0


@pytest.mark.parametrize("method", METHODS)
def test_a_neighbour_taken_away_beside_the_log_does_not_stop_it(method):
    """With ``above_m`` the guard band tells a neighbour taken away beside the log (level with it) from one
    that lay higher than the log's edge, as one resting on it does; a change on the mask still stops it."""
    diff = DiffParams(method=method)
    rects = pd.concat([_rects(k) for k in range(4)], ignore_index=True)
    guard = dict(margin_m=8 * (GROUND - 0.06) / FX, noise_px=4)
    for d_height, a_frames in [(0.06, {2}), (0.04, {2}), (0.09, set())]:
        depths, masks = _pile(d_height=d_height)
        out = propagate_sequence(rects, masks, depths, _frames(), diff, above_m=0.005, **guard)
        assert set(out.loc[out["pair_id"] == "train/s/0003", "frame"]) == a_frames, d_height
        # B rested across A (a change on A's mask at pair 1): A never goes back to frames 0 or 1
        anyway = propagate_sequence(rects, masks, depths, _frames(), diff, **guard)
        assert "train/s/0003" not in set(anyway["pair_id"])  # without above_m any change on the band stops it


@pytest.mark.parametrize("method", METHODS)
def test_a_bump_is_crossed_with_its_registered_motion(method):
    """With the pair's motion, the change is measured on the registered depth and the label carried into
    the earlier frame's pixels; a wrong motion leaves the change and still stops propagation."""
    diff = DiffParams(method=method)
    a = capsule_mask(SHAPE, (20, 30), (120, 30), 8)
    base = np.full(SHAPE, GROUND, np.float32)
    base[a > 0] = GROUND - 0.06
    moved = np.roll(base, (4, 6), axis=(0, 1))  # bumped after frame 0: the view moved 6 px in x, 4 in y
    rng = np.random.default_rng(0)
    depths = [
        z + rng.normal(0, 0.003, SHAPE).astype(np.float32)
        for z in (base, moved, moved, moved, np.full(SHAPE, GROUND, np.float32))
    ]
    mask = {"train/s/0003": np.roll(a, (4, 6), axis=(0, 1))}
    rects = _rects(3).assign(y=34.0)  # on the log in frame 3
    still = [None] * 4
    out = propagate_sequence(
        rects, mask, depths, _frames(), diff, margin_m=0.0, noise_px=4, motions=[Motion(6.0, 4.0, 0.0, 1.0)] + still[1:]
    )
    assert sorted(set(zip(out["frame"], out["removal_rank"]))) == [(0, 3), (1, 2), (2, 1)]
    f0 = out[out["frame"] == 0]
    assert np.allclose(f0["x"], rects["x"] - 6) and np.allclose(f0["y"], rects["y"] - 4)
    assert np.allclose(f0["theta"], (rects["theta"].to_numpy() + 90) % 180 - 90)  # no rotation: the same axis
    assert a[f0["y"].round().astype(int), f0["x"].round().astype(int)].all()  # on the log where frame 0 shows it
    assert np.array_equal(R.from_frame(out[out["frame"] > 0]).round(6), np.tile(R.from_frame(rects), (2, 1)).round(6))
    wrong = propagate_sequence(
        rects,
        mask,
        depths,
        _frames(),
        diff,
        margin_m=0.0,
        noise_px=4,
        motions=[Motion(-6.0, 4.0, 0.0, 1.0)] + still[1:],
    )
    assert sorted(set(wrong["frame"])) == [1, 2]
    assert (
        out[out["frame"] > 0]
        .reset_index(drop=True)
        .equals(
            propagate_sequence(rects, mask, depths, _frames(), diff, margin_m=0.0, noise_px=4).reset_index(drop=True)
        )
    )


def test_pair_motions_take_the_verified_motion_only():
    pairs = pd.DataFrame(
        dict(
            frame_before=[0, 1, 2],
            motion_px=[0.0, 7.5, 0.0],
            motion_dx_px=[0.4, 5.0, 0.0],
            motion_dy_px=[0.1, -3.0, 0.0],
            motion_rot_deg=[0.0, 0.5, 0.0],
        )
    )
    m = pair_motions(pairs, [0, 1, 2, 3])
    assert m[0] is None and m[2] is None and (m[1].dx_px, m[1].dy_px, m[1].rot_deg) == (5.0, -3.0, 0.5)
    assert pair_motions(pairs.drop(columns="motion_px"), [0, 1, 2, 3]) == [None] * 3


def _sim_tables(sim_raw, tmp_path):
    from autograsp.io.recording import scan_recordings
    from autograsp.label.batch import compute_grasps, compute_masks

    p = Params()
    frames = scan_recordings(sim_raw, root=sim_raw).frames
    pairs = compute_masks(frames, sim_raw, p.diff, p.refine, tmp_path / "masks", workers=1)
    rects, _ = compute_grasps(pairs, frames, sim_raw, p.grasps, workers=1)
    return p, frames, pairs, rects


def test_propagated_labels_on_a_simulated_pile_are_valid(sim_raw, tmp_path):
    from autograsp.judge.label_quality import label_validity

    p, frames, pairs, rects = _sim_tables(sim_raw, tmp_path)
    g = p.grasps
    out = propagate_labels(rects, pairs, frames, sim_raw, p.diff, g.propagate_margin_m, g.propagate_noise_px, workers=1)
    assert (out["removal_rank"] == 0).sum() == len(rects)
    prop = out[out["removal_rank"] > 0]
    assert len(prop) >= len(rects) // 2  # 5 logs, most of them free before they are taken
    assert (prop["removal_index"] - 1 - prop["frame"] == prop["removal_rank"]).all()  # frames are consecutive
    v = label_validity(out, frames, sim_raw, p.validity)
    v0, vp = v[v["removal_rank"] == 0], v[v["removal_rank"] > 0]
    assert vp["valid"].mean() >= v0["valid"].mean() - 0.05 and vp["valid"].mean() > 0.85
    assert (vp["fail"] != "log_covered").mean() > 0.97  # a label goes back only to frames where its log was free
    per = labels_per_frame(out)
    assert per["logs"].max() >= 2 and (per["logs"] >= per["logs_rank0"]).all()
    # deterministic and independent of the workers; a propagated table is not propagated twice
    out2 = propagate_labels(
        rects, pairs, frames, sim_raw, p.diff, g.propagate_margin_m, g.propagate_noise_px, workers=2
    )
    pd.testing.assert_frame_equal(out, out2)
    from autograsp.io import schemas
    from autograsp.io.tables import write_table

    write_table(tmp_path / "a.parquet", out, schemas.GRASPS)
    write_table(tmp_path / "b.parquet", out2, schemas.GRASPS)
    assert (tmp_path / "a.parquet").read_bytes() == (tmp_path / "b.parquet").read_bytes()
    with pytest.raises(ValueError, match="propagated rows already"):
        propagate_labels(out, pairs, frames, sim_raw, p.diff, 8, 4, workers=1)


def test_augment_groups_labels_by_frame_and_keeps_qa_kept_sources():
    from autograsp.augment import augment_jobs

    frames = pd.DataFrame(
        dict(
            split="train",
            sequence="s",
            frame=range(3),
            rgb_path=[f"rgb/{i}.png" for i in range(3)],
            depth_path=[f"depth/{i}.png" for i in range(3)],
        )
    )
    pairs = pd.DataFrame(
        dict(pair_id=[f"train/s/{k:04d}" for k in range(3)], split="train", sequence="s", frame_before=range(3))
    )
    prop = _rects(2).assign(frame=0, removal_rank=2, rgb_path="rgb/0.png")  # pair 2's label on frame 0
    grasps = pd.concat([_rects(0, 2), _rects(1, 1), _rects(2, 3), prop], ignore_index=True)
    qa = pd.DataFrame(dict(pair_id=pairs["pair_id"], keep=[False, True, True], reasons=["nothing_removed", "", ""]))
    jobs = augment_jobs(
        frames, pairs, qa, grasps, grasps.iloc[:0][["split", "sequence", "frame", *R.COLUMNS]], "/r", factor=4
    )
    by = {j["frame_key"]: j for j in jobs}
    assert list(by) == ["train/s/0000", "train/s/0001", "train/s/0002"]
    # frame 0: its own pair was rejected, the label propagated from the kept pair 2 trains
    assert np.array_equal(by["train/s/0000"]["auto"], R.from_frame(_rects(2)))
    assert len(by["train/s/0002"]["auto"]) == 3 and by["train/s/0001"]["source_pair"] == "train/s/0001"
    # pair 2 rejected too: frame 0 has no kept label and no image
    qa2 = qa.assign(keep=[False, True, False])
    keys = [j["frame_key"] for j in augment_jobs(frames, pairs, qa2, grasps, grasps.iloc[:0], "/r", factor=4)]
    assert keys == ["train/s/0001"]
