import filecmp

import cv2
import numpy as np
import pytest

from autograsp.core import rect as R
from autograsp.augment import write_shards
from autograsp.core.views import (
    centre_transform,
    make_transform,
    random_transform,
    unwarp_rects,
    warp_image,
    warp_rects,
)


def _drawn(rect, shape=(480, 640)):
    img = np.zeros((*shape, 3), np.uint8)
    cv2.fillPoly(img, [np.round(R.to_corners([rect])[0] * 16).astype(np.int32)], (255, 255, 255), cv2.LINE_8, 4)
    return img


def _measured(img):
    g = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY) > 127
    cnts, _ = cv2.findContours(g.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    (cx, cy), (a, b), ang = cv2.minAreaRect(max(cnts, key=cv2.contourArea))
    return np.array([cx, cy]), sorted([a, b]), cv2.boxPoints(((cx, cy), (a, b), ang))


@pytest.mark.parametrize("seed", range(6))
def test_rectangles_move_exactly_with_the_image(seed):
    rng = np.random.default_rng(seed)
    rect = np.array([rng.uniform(250, 390), rng.uniform(180, 300), rng.uniform(-90, 90), 30.0, 90.0])
    img = _drawn(rect)
    tf = random_transform(rng, 640, 480, 227, 480, 60)
    warped = warp_image(img, tf, 227)
    r = warp_rects([rect], tf, 227)
    assert len(r) == 1
    c, (short, long), box = _measured(warped)
    assert np.allclose(c, r[0, :2], atol=0.7)
    assert short == pytest.approx(r[0, 3] + 1 * tf.scale, abs=1.2)  # the raster adds about a pixel
    assert long == pytest.approx(r[0, 4] + 1 * tf.scale, abs=1.2)
    # the long side (h, the closing axis) lies along theta: the drawn rectangle's long side angle
    corners = R.to_corners(r)[0]
    assert r[0, 4] > r[0, 3]
    assert R.angle_diff(r[0, 2], np.degrees(np.arctan2(*(corners[1] - corners[0])[::-1]))) < 1e-6
    e = [box[(i + 1) % 4] - box[i] for i in range(4)]
    long_edge = max(e, key=np.linalg.norm)
    assert R.angle_diff(np.degrees(np.arctan2(long_edge[1], long_edge[0])), r[0, 2]) < 1.5


@pytest.mark.parametrize("seed", range(4))
def test_a_zoomed_view_moves_rectangles_exactly_at_its_own_scale(seed):
    """augment.zoom below 1: a finer view (objects larger), rectangles still exact, scale in the drawn range."""
    rng = np.random.default_rng(seed)
    rect = np.array([rng.uniform(300, 340), rng.uniform(220, 260), rng.uniform(-90, 90), 30.0, 90.0])
    tf = random_transform(rng, 640, 480, 227, 480, 20, zoom=(0.6, 0.8))
    assert 227 / 480 / 0.8 <= tf.scale <= 227 / 480 / 0.6
    r = warp_rects([rect], tf, 227)
    c, (short, long), _ = _measured(warp_image(_drawn(rect), tf, 227))
    assert len(r) == 1 and np.allclose(c, r[0, :2], atol=0.7)
    assert short == pytest.approx(r[0, 3] + tf.scale, abs=1.2) and long == pytest.approx(r[0, 4] + tf.scale, abs=1.2)
    assert r[0, 4] == pytest.approx(90.0 * tf.scale)


def test_zoom_spreads_the_views_scales_log_uniformly_and_validates():
    s = np.array(
        [random_transform(np.random.default_rng(i), 640, 480, 227, 480, 60, (0.5, 1.0)).scale for i in range(400)]
    )
    f = np.log(227 / 480 / s)  # log of the crop factor: uniform in [log 0.5, 0]
    assert f.min() >= np.log(0.5) - 1e-12 and f.max() <= 1e-12
    # log-uniform: median and halves at the log-midpoint (a uniform draw of the factor gives about -0.29 and 0.41)
    assert np.median(f) == pytest.approx(np.log(0.5) / 2, abs=0.03)
    assert abs(np.mean(f < np.log(0.5) / 2) - 0.5) < 0.05
    from autograsp.config import AugmentParams

    with pytest.raises(ValueError, match="zoom"):
        AugmentParams(zoom=(1.0, 0.5)).validate()
    with pytest.raises(ValueError, match="zoom"):
        AugmentParams(zoom=(0.0, 1.0)).validate()


def test_rect_leaving_the_image_is_dropped_alone():
    tf = make_transform(640, 480, 227, 480, angle_deg=0, shift_px=(0, 0))
    rects = [[320, 240, 0, 10, 30], [20, 20, 0, 10, 30]]  # the second is outside the centre crop
    out = warp_rects(rects, tf, 227)
    assert len(out) == 1 and np.allclose(out[0, :2], 113 + 0.5 * 227 / 480)  # pixel (319.5, 239.5) -> 113


def test_unwarp_inverts_warp():
    rng = np.random.default_rng(3)
    tf = random_transform(rng, 640, 480, 227, 480, 60)
    r = np.array([[300, 200, 10, 12, 40], [350, 260, -80, 8, 30]])
    back = unwarp_rects(warp_rects(r, tf), tf)
    assert np.allclose(back[:, [0, 1, 3, 4]], r[:, [0, 1, 3, 4]])
    assert np.all(R.angle_diff(back[:, 2], r[:, 2]) < 1e-9)
    assert centre_transform(640, 480, 227, 480).angle_deg == 0


def test_shards_deterministic_whatever_the_workers(tmp_path):
    from autograsp.io.images import write_depth, write_rgb

    rng = np.random.default_rng(0)
    jobs = []
    for i in range(3):
        rgb = (rng.random((480, 640, 3)) * 255).astype(np.uint8)
        write_rgb(tmp_path / f"rgb{i}.png", rgb)
        write_depth(tmp_path / f"d{i}.png", np.full((480, 640), 1.0, np.float32), 0.001)
        jobs.append(
            dict(
                split="train",
                frame_key=f"train/s/{i:04d}",
                source_pair=f"train/s/{i:04d}",
                random=True,
                factor=4,
                rgb_path=str(tmp_path / f"rgb{i}.png"),
                depth_path=str(tmp_path / f"d{i}.png"),
                auto=np.array([[320, 240, 0, 10, 30.0]]),
                manual=np.zeros((0, 5)),
            )
        )
    from autograsp.config import AugmentParams

    cfg = AugmentParams(size=64, crop_px=480, max_shift_px=60, shard_size=5, with_depth=True)
    c1 = write_shards(jobs, cfg, 0, tmp_path / "a", workers=1)
    c2 = write_shards(jobs, cfg, 0, tmp_path / "b", workers=2)
    assert c1 == c2 == {"train": 12}
    files = sorted(p.name for p in (tmp_path / "a/train").iterdir())
    assert files == ["shard-00000.parquet", "shard-00001.parquet", "shard-00002.parquet"]
    for f in files:
        assert filecmp.cmp(tmp_path / "a/train" / f, tmp_path / "b/train" / f, shallow=False)


def test_workspace_share_blanks_a_box_around_the_labels_and_leaves_the_draws_as_they_were(tmp_path):
    from autograsp.augment import augment_image
    from autograsp.config import AugmentParams
    from autograsp.io.images import decode_png, write_depth, write_rgb

    rng = np.random.default_rng(3)
    write_rgb(tmp_path / "rgb.png", (rng.integers(1, 256, (480, 640, 3))).astype(np.uint8))
    write_depth(tmp_path / "d.png", np.full((480, 640), 1.0, np.float32), 0.001)
    labels = np.array([[300.0, 220, 0, 10, 30], [350.0, 260, 40, 10, 30]])
    job = dict(
        split="train",
        frame_key="train/s/0000",
        source_pair="train/s/0000",
        random=True,
        factor=40,
        rgb_path=str(tmp_path / "rgb.png"),
        depth_path=str(tmp_path / "d.png"),
        auto=labels,
        manual=np.zeros((0, 5)),
    )
    base = augment_image((job, AugmentParams(size=64, crop_px=200, max_shift_px=20), 0))
    half = augment_image((job, AugmentParams(size=64, crop_px=200, max_shift_px=20, workspace_share=0.5), 0))
    blanked = 0
    for a, b in zip(base, half):
        assert a["transform"] == b["transform"] and a["auto_rects"] == b["auto_rects"]  # the same draws
        ia, ib = decode_png(a["rgb_png"]), decode_png(b["rgb_png"])
        da, db = decode_png(a["depth_png"]), decode_png(b["depth_png"])
        if np.array_equal(ia, ib):
            continue
        blanked += 1
        kept = (ib > 0).any(axis=2)
        ys, xs = np.nonzero(kept)
        # what is left is the view itself inside one box; black and no depth reading outside it
        assert np.array_equal(ib[kept], ia[kept]) and kept[ys.min() : ys.max() + 1, xs.min() : xs.max() + 1].all()
        assert (db[~kept] == 0).all() and np.array_equal(db[kept], da[kept])
        for x, y, *_ in b["auto_rects"]:  # every label's centre inside the box
            assert xs.min() <= x <= xs.max() and ys.min() <= y <= ys.max()
    assert 10 <= blanked <= 30  # about half of the 40 views
    from autograsp.config.core import ParamsError

    with pytest.raises(ParamsError, match="workspace_share"):
        AugmentParams.from_dict({**AugmentParams().to_dict(), "workspace_share": 1.5})


def test_cleared_frames_give_background_views_with_no_rectangle(tmp_path):
    """``augment.cleared_views``: each train sequence's last frame, unless its truth still shows an object; views
    drawn as a train frame's, split ``background``, no rectangle; test sequences give none."""
    import pandas as pd

    from autograsp.augment import augment_image, cleared_jobs
    from autograsp.config import AugmentParams
    from autograsp.io.images import decode_png, write_depth, write_rgb

    rng = np.random.default_rng(0)
    rows = []
    for split, seq, left in (("train", "a", 0), ("train", "b", 7), ("test", "c", 0)):
        for fno in range(3):
            base = f"{split}/{seq}/{fno}"
            write_rgb(tmp_path / f"{base}.png", rng.integers(1, 256, (120, 160, 3)).astype(np.uint8))
            write_depth(tmp_path / f"{base}.d.png", np.full((120, 160), 1.0, np.float32), 0.001)
            seg = np.zeros((120, 160), np.uint16)
            if fno < 2 or left:
                seg[40:60, 50:90] = left or 3
            cv2.imwrite(str(tmp_path / f"{base}.seg.png"), seg)
            rows.append(
                dict(
                    split=split,
                    sequence=seq,
                    frame=fno,
                    rgb_path=f"{base}.png",
                    depth_path=f"{base}.d.png",
                    seg_path=f"{base}.seg.png",
                )
            )
    frames = pd.DataFrame(rows)
    said = []
    jobs = cleared_jobs(frames, tmp_path, 20, log=said.append)
    assert [(j["split"], j["frame_key"], j["factor"]) for j in jobs] == [("background", "train/a/0002", 20)]
    assert len(said) == 1 and "train/b/2.seg.png" in said[0] and "[7]" in said[0]  # b's last frame: not cleared
    assert cleared_jobs(frames, tmp_path, 0) == []
    said = []  # a real recording (no truth): kept, and the log says it was not checked
    real = cleared_jobs(frames.assign(seg_path=None), tmp_path, 5, log=said.append)
    assert [j["frame_key"] for j in real] == ["train/a/0002", "train/b/0002"]
    assert len(said) == 2 and "train/b/2.d.png" in said[1] and "no truth segmentation" in said[1]
    cfg = AugmentParams(size=64, crop_px=100, max_shift_px=10, workspace_share=0.5)
    views = augment_image((jobs[0], cfg, 0))
    assert len(views) == 20 and {v["split"] for v in views} == {"background"}
    assert all(v["auto_rects"] == [] and v["manual_rects"] == [] for v in views)
    plain = augment_image((jobs[0], AugmentParams(size=64, crop_px=100, max_shift_px=10), 0))
    blanked = 0
    for v, p in zip(views, plain):  # the same draws; a blanked view keeps a box around its centre
        a, b = decode_png(p["rgb_png"]), decode_png(v["rgb_png"])
        assert v["transform"] == p["transform"]
        if np.array_equal(a, b):
            continue
        blanked += 1
        assert np.array_equal(a[31:33, 31:33], b[31:33, 31:33]) and (b[31:33, 31:33] > 0).all()
    assert 4 <= blanked <= 16
    with pytest.raises(Exception, match="cleared_views"):
        AugmentParams.from_dict({**AugmentParams().to_dict(), "cleared_views": -1})
