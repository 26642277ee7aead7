import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from autograsp.core import rect as R
from autograsp.io.labelformats import read_cornell, write_cornell

rect_st = st.tuples(st.floats(0, 600), st.floats(0, 400), st.floats(-90, 89.999), st.floats(2, 60), st.floats(2, 120))


@given(rect_st)
def test_corners_round_trip(r):
    back = R.from_corners(R.to_corners([r]))[0]
    assert np.allclose(back[[0, 1, 3, 4]], np.array(r)[[0, 1, 3, 4]], atol=1e-6)
    assert R.angle_diff(back[2], r[2]) < 1e-6


def test_corner_order_follows_design():
    # theta = 0: the closing axis runs along +x; p0 -> p1 has length h, p1 -> p2 length w
    q = R.to_corners([[100, 50, 0, 10, 40]])[0]
    assert np.allclose(q[0], [80, 45]) and np.allclose(q[1], [120, 45])
    assert np.allclose(q[2], [120, 55]) and np.allclose(q[3], [80, 55])
    # theta = 90 wraps to -90: closing axis vertical
    q = R.to_corners([[0, 0, 90, 10, 40]])[0]
    assert np.isclose(abs(q[1, 1] - q[0, 1]), 40)


def test_wrap_angle():
    assert np.allclose(R.wrap_angle([90, -90, 180, 45, -135, 270]), [-90, -90, 0, 45, 45, -90])


def test_cornell_round_trip(tmp_path):
    rects = np.array([[100.5, 80.25, 30.0, 12.0, 44.0], [10, 20, -89.5, 8, 30]])
    write_cornell(tmp_path / "a.txt", rects)
    back = read_cornell(tmp_path / "a.txt")
    assert np.allclose(back[:, [0, 1, 3, 4]], rects[:, [0, 1, 3, 4]], atol=2e-3)
    assert np.all(R.angle_diff(back[:, 2], rects[:, 2]) < 1e-2)


def test_cornell_reader_skips_nan_and_accepts_tabs(tmp_path):
    f = tmp_path / "pcd0100cpos.txt"
    good = R.to_corners([[50, 50, 0, 10, 20]])[0]
    lines = [f"{x}\t{y}" for x, y in good] + ["NaN NaN", "1 2", "3 4", "5 6"]
    f.write_text("\n".join(lines) + "\n")
    with pytest.warns(UserWarning, match="NaN"):
        r = read_cornell(f)
    assert r.shape == (1, 5) and np.allclose(r[0, [0, 1, 3, 4]], [50, 50, 10, 20])


def test_cornell_reader_names_file_on_garbage(tmp_path):
    f = tmp_path / "bad.txt"
    f.write_text("1 2\nhello world\n")
    with pytest.raises(ValueError, match="bad.txt:2"):
        read_cornell(f)


@given(st.floats(-90, 89.999), st.sampled_from([18, 19]))
def test_angle_class_round_trip(theta, bins):
    k = R.angle_class(theta, bins)
    assert 0 <= k < bins
    assert R.angle_diff(R.class_angle(k, bins), theta) <= 180 / bins / 2 + 1e-9
    assert R.angle_class(R.class_angle(k, bins), bins) == k


def test_axis_box_round_trip():
    rects = np.array([[100, 60, 33.0, 12, 40], [5, 6, -80.0, 4, 10]])
    boxes, cls = R.to_axis_boxes(rects, 19)
    assert np.allclose(boxes[0], [80, 54, 120, 66])
    back = R.from_axis_boxes(boxes, cls, 19)
    assert np.allclose(back[:, [0, 1, 3, 4]], rects[:, [0, 1, 3, 4]])
    assert np.all(R.angle_diff(back[:, 2], rects[:, 2]) <= 180 / 19 / 2)


def _shapely_iou(a, b):
    pa, pb = shapely.Polygon(R.to_corners([a])[0]), shapely.Polygon(R.to_corners([b])[0])
    return pa.intersection(pb).area / pa.union(pb).area


@settings(max_examples=200, deadline=None)
@given(rect_st, st.floats(-30, 30), st.floats(-30, 30), st.floats(-90, 89), st.floats(0.5, 2), st.floats(0.5, 2))
def test_rotated_iou_matches_shapely(a, dx, dy, t, sw, sh):
    b = (a[0] + dx, a[1] + dy, t, a[3] * sw, a[4] * sh)
    assert R.rotated_iou(a, b) == pytest.approx(_shapely_iou(a, b), abs=1e-4)


def test_rotated_iou_known_values():
    a = [0, 0, 0, 10, 20]
    assert R.rotated_iou(a, a) == pytest.approx(1.0)
    assert R.rotated_iou(a, [10, 0, 0, 10, 20]) == pytest.approx(1 / 3)  # half overlap: 100 / 300
    assert R.rotated_iou(a, [100, 0, 0, 10, 20]) == 0.0
    assert R.rotated_iou(a, [0, 0, 0, 5, 10]) == pytest.approx(0.25)  # inside
    # a square rotated by 90 degrees is the same square
    assert R.rotated_iou([0, 0, 0, 10, 10], [0, 0, 90, 10, 10]) == pytest.approx(1.0)


def test_rect_matches_wraps_at_90():
    ref = [[50, 50, 89.0, 10, 30]]
    # -89 is 2 degrees from 89 across the wrap: a match; 30 degrees off is not
    assert R.rect_matches([[50, 50, -89.0, 10, 30]], ref)[0]
    assert not R.rect_matches([[50, 50, 59.0, 10, 30]], ref)[0]
    assert not R.rect_matches([[150, 50, 89.0, 10, 30]], ref)[0]
