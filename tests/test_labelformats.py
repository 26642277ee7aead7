"""Label formats: strict Cornell reader, Jacquard mapping, COCO export, CVAT and Label Studio export and
import (hand-computed examples of each tool's convention, round trips, bad input), the format registry."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from autograsp.core import rect as R
from autograsp.cli import app
from autograsp.io import labelformats as L
from autograsp.io.labelformats import cvat as CV
from autograsp.io.labelformats import labelstudio as LS
from autograsp.io.camera import Camera, write_camera
from autograsp.io.images import BadInput, write_rgb
from autograsp.io.tables import write_table

rect_st = st.tuples(st.floats(0, 600), st.floats(0, 400), st.floats(-90, 89.999), st.floats(2, 60), st.floats(2, 120))

RECTS = np.array([[100.5, 80.25, 30.0, 12.0, 44.0], [10, 20, -89.5, 8, 30], [300, 200, 60.0, 20, 50]])


def _cornell_lines(rects):
    return [f"{x:.3f} {y:.3f}" for quad in R.to_corners(rects) for x, y in quad]


def _same_rects(a, b, tol=2e-3):
    assert a.shape == b.shape
    assert np.allclose(a[:, [0, 1, 3, 4]], b[:, [0, 1, 3, 4]], atol=tol)
    assert np.all(R.angle_diff(a[:, 2], b[:, 2]) < 0.05)  # 3-decimal corners on a 2 px side


# --- Cornell -------------------------------------------------------------------------------------


@settings(max_examples=40, deadline=None)
@given(st.lists(rect_st, min_size=0, max_size=5))
def test_cornell_round_trip(tmp_path_factory, rects):
    f = tmp_path_factory.mktemp("c") / "a.txt"
    r = R.as_rects(rects)
    L.write_cornell(f, r)
    _same_rects(L.read_cornell(f), r)


def test_rect_module_has_no_file_io():
    # rect is the pure core: the Cornell files live in io/labelformats (stages -> io -> rect, never back)
    assert not hasattr(R, "read_cornell") and not hasattr(R, "write_cornell")


def test_cornell_missing_line_mid_file_is_found_not_shifted(tmp_path):
    lines = _cornell_lines(RECTS)
    del lines[5]  # second rectangle loses its second corner: every later group would shift by one
    f = tmp_path / "pcd0001cpos.txt"
    f.write_text("\n".join(lines) + "\n")
    with pytest.raises(BadInput, match=r"pcd0001cpos.txt:5: lines 5-8 are not a rectangle") as e:
        L.read_cornell(f)
    assert "11 points, not a multiple of 4" in str(e.value)


def test_cornell_extra_trailing_points_are_an_error(tmp_path):
    f = tmp_path / "x.txt"
    f.write_text("\n".join(_cornell_lines(RECTS[:2]) + ["1 2"]) + "\n")
    with pytest.raises(BadInput, match=r"x.txt:9: 9 points is not a multiple of 4"):
        L.read_cornell(f)


def test_cornell_line_numbers_count_blank_lines(tmp_path):
    lines = _cornell_lines(RECTS[:1]) + ["", ""] + _cornell_lines(RECTS[1:2])
    lines[8] = "12.0 inf"  # the third corner of the second rectangle, on file line 9
    f = tmp_path / "x.txt"
    f.write_text("\n".join(lines) + "\n")
    with pytest.raises(BadInput, match=r"x.txt:9: value must be finite"):
        L.read_cornell(f)


@pytest.mark.parametrize(
    "line, why", [("1.0 abc", "not a number"), ("1 2 3", "expected 'x y'"), ("7", "expected 'x y'")]
)
def test_cornell_bad_line_names_file_and_line(tmp_path, line, why):
    lines = _cornell_lines(RECTS[:1])
    lines[2] = line
    f = tmp_path / "bad.txt"
    f.write_text("\n".join(lines) + "\n")
    with pytest.raises(BadInput, match=f"bad.txt:3: {why}"):
        L.read_cornell(f)


def test_cornell_not_text(tmp_path):
    f = tmp_path / "img.txt"
    f.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR")
    with pytest.raises(BadInput, match="img.txt: binary file"):
        L.read_cornell(f)
    f.write_bytes(b"1 2\n3 4\n\xff\xfe 5 6\n")
    with pytest.raises(BadInput, match="img.txt: not UTF-8 text"):
        L.read_cornell(f)


def test_cornell_nan_groups_are_skipped_with_warning(tmp_path):
    lines = _cornell_lines(RECTS[:1]) + ["NaN NaN"] * 4 + _cornell_lines(RECTS[1:2])
    f = tmp_path / "pcd0100cpos.txt"
    f.write_text("\n".join(line.replace(" ", "\t") for line in lines) + "\n")
    with pytest.warns(UserWarning, match="skipped 1 rectangle"):
        r = L.read_cornell(f)
    _same_rects(r, RECTS[:2])


def test_cornell_rejects_non_rectangles(tmp_path):
    f = tmp_path / "q.txt"
    # a parallelogram: equal opposite sides, corners of 70 / 110 degrees
    s = np.tan(np.deg2rad(20)) * 10
    f.write_text(f"0 0\n40 0\n{40 + s} 10\n{s} 10\n")
    with pytest.raises(BadInput, match=r"q.txt:1: lines 1-4 are not a rectangle: corner p0 is 70.0 degrees"):
        L.read_cornell(f)
    f.write_text("0 0\n40 0\n40 10\n0 14\n")  # a trapezoid
    with pytest.raises(BadInput, match="opposite sides"):
        L.read_cornell(f)


def test_cornell_accepts_integer_rounded_small_labels(tmp_path):
    # labels rounded to whole pixels (as converters write them): small ones are off by several degrees
    rng = np.random.default_rng(3)
    r = np.array(
        [[50, 60, 37.0, 8.0, 20.0], [120, 40, -65.0, 6.0, 14.0]]
        + [
            [rng.uniform(50, 500), rng.uniform(50, 400), rng.uniform(-90, 90), rng.uniform(4, 60), rng.uniform(4, 120)]
            for _ in range(300)
        ]
    )
    f = tmp_path / "r.txt"
    f.write_text("\n".join(f"{round(x)} {round(y)}" for q in R.to_corners(r) for x, y in q) + "\n")
    back = L.read_cornell(f)
    assert np.allclose(back[:, [0, 1]], r[:, [0, 1]], atol=0.5)
    assert len(back) == len(r)  # none refused
    # rounding turns the closing axis by at most about atan(sqrt(2) / h)
    assert np.all(R.angle_diff(back[:, 2], r[:, 2]) < np.degrees(np.arctan(1.5 / r[:, 4])))


def test_cornell_writer_refuses_nan_and_keeps_old_file(tmp_path):
    f = tmp_path / "a.txt"
    L.write_cornell(f, RECTS)
    before = f.read_text()
    with pytest.raises(ValueError, match="NaN"):
        L.write_cornell(f, [[1, 2, np.nan, 3, 4]])
    assert f.read_text() == before
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]  # no temp file left behind


# --- Jacquard ------------------------------------------------------------------------------------


def test_jacquard_hand_computed_example(tmp_path):
    f = tmp_path / "1_a1b2_grasps.txt"
    f.write_text("100;50;30;40;10\n\n")  # x; y; theta (deg); opening; jaw size
    r = L.read_jacquard(f)
    assert np.allclose(r, [[100, 50, 30, 10, 40]])  # ours: x, y, theta, w = jaws, h = opening
    # corners by hand: closing axis a = (cos 30, sin 30) (toward +y, image y down), jaw axis b = (-sin 30, cos 30)
    c30, s30 = np.cos(np.deg2rad(30)), 0.5
    p0 = (100 - 20 * c30 + 5 * s30, 50 - 20 * s30 - 5 * c30)
    p1 = (100 + 20 * c30 + 5 * s30, 50 + 20 * s30 - 5 * c30)
    q = R.to_corners(r)[0]
    assert np.allclose(q[0], p0) and np.allclose(q[1], p1)
    assert np.allclose(q[0], [85.1795, 35.6699], atol=1e-4)
    # GG-CNN's loader: Grasp(centre, angle=-theta_J, length=w_J, width=h_J), corners along (cos a, -sin a)
    a = np.deg2rad(-30.0)
    d_len = 20 * np.array([np.cos(a), -np.sin(a)])
    d_wid = 5 * np.array([np.sin(a), np.cos(a)])
    gg = np.array(
        [[100, 50] - d_len - d_wid, [100, 50] + d_len - d_wid, [100, 50] + d_len + d_wid, [100, 50] - d_len + d_wid]
    )
    assert np.allclose(gg, q, atol=1e-9)  # the same corners in the same order


def test_jacquard_mapping_swaps_sizes_and_keeps_angle():
    ours = np.array([[10, 20, -45.0, 6, 30]])
    j = L.to_jacquard(ours)
    assert np.allclose(j, [[10, 20, -45, 30, 6]])
    assert np.allclose(L.from_jacquard([[10, 20, 135, 30, 6]]), ours)  # 135 deg wraps to -45


@settings(max_examples=40, deadline=None)
@given(st.lists(rect_st, min_size=0, max_size=5))
def test_jacquard_round_trip(tmp_path_factory, rects):
    f = tmp_path_factory.mktemp("j") / "0_grasps.txt"
    r = R.as_rects(rects)
    L.write_jacquard(f, r)
    _same_rects(L.read_jacquard(f), r)


@pytest.mark.parametrize(
    "line, why",
    [
        ("1;2;3;4", "expected 'x;y;theta;w;h'"),
        ("1;2;x;4;5", "not a number"),
        ("1;2;nan;4;5", "must be finite"),
        ("1;2;3;0;5", "must be > 0"),
    ],
)
def test_jacquard_bad_line_names_file_and_line(tmp_path, line, why):
    f = tmp_path / "3_grasps.txt"
    f.write_text(f"10;20;0;30;10\n{line}\n")
    with pytest.raises(BadInput, match=f"3_grasps.txt:2: .*{why}"):
        L.read_jacquard(f)


# --- COCO ----------------------------------------------------------------------------------------


def test_coco_fields_and_conventions():
    ds = L.coco_dataset(
        [{"file_name": "a.png", "width": 64, "height": 48}], [np.array([[30, 20, 0.0, 10, 40], [30, 20, 90.0, 10, 40]])]
    )
    assert ds["images"] == [{"id": 1, "file_name": "a.png", "width": 64, "height": 48}]
    assert ds["categories"] == [{"id": 1, "name": "grasp"}]
    a0, a1 = ds["annotations"]
    assert (a0["id"], a0["image_id"], a0["category_id"], a0["iscrowd"]) == (1, 1, 1, 0)
    assert np.allclose(a0["bbox"], [10, 15, 40, 10])  # opening h along x at theta = 0
    assert np.allclose(a1["bbox"], [25, 0, 10, 40])  # closing axis vertical
    assert a0["area"] == pytest.approx(400)
    assert np.allclose(a0["rbox"], [30, 20, 40, 10, 0])  # [cx, cy, h (opening), w (jaws), theta]
    assert np.allclose(a1["rbox"], [30, 20, 40, 10, -90])
    assert np.allclose(np.reshape(a0["segmentation"][0], (4, 2)), R.to_corners([[30, 20, 0, 10, 40]])[0])


def test_coco_rbox_is_opencv_rotated_rect():
    import cv2

    r = np.array([[50, 40, 25.0, 12, 36]])
    a = L.coco_dataset([{"file_name": "a.png", "width": 100, "height": 80}], [r])["annotations"][0]
    cx, cy, rw, rh, ang = a["rbox"]
    pts = cv2.boxPoints(((cx, cy), (rw, rh), ang))
    assert np.allclose(np.sort(pts, axis=0), np.sort(R.to_corners(r)[0], axis=0), atol=1e-3)
    x, y, w, h = a["bbox"]
    assert np.allclose([x, y, x + w, y + h], [*pts.min(axis=0), *pts.max(axis=0)], atol=1e-3)


# --- export / import -----------------------------------------------------------------------------


@pytest.fixture
def tables(tmp_path):
    """A repo root with two RGB frames; grasps of pairs 0 (kept, 2 rects), 1 (rejected), 2 (kept, 1 rect)."""
    root = tmp_path / "repo"
    for k, shape in ((0, (48, 64, 3)), (2, (48, 64, 3))):
        write_rgb(root / f"data/raw/train/s1/rgb/{k:04d}.png", np.full(shape, 40 * k, np.uint8))
    rows = []
    for pid, frame, rects in (
        ("train/s1/0000", 0, RECTS[:2]),
        ("train/s1/0001", 1, RECTS[2:]),
        ("train/s1/0002", 2, RECTS[2:]),
    ):
        for r in rects:
            rows.append(
                dict(
                    pair_id=pid,
                    split="train",
                    sequence="s1",
                    frame=frame,
                    removal_index=frame + 1,
                    rgb_path=f"data/raw/train/s1/rgb/{frame:04d}.png",
                    x=r[0],
                    y=r[1],
                    theta=r[2],
                    w=r[3],
                    h=r[4],
                    source="auto",
                )
            )
    grasps = pd.DataFrame(rows)
    qa = pd.DataFrame(
        {
            "pair_id": ["train/s1/0000", "train/s1/0001", "train/s1/0002"],
            "keep": [True, False, True],
            "reasons": ["", "area", ""],
        }
    )
    return root, grasps, qa


def test_export_cornell_and_jacquard_kept_pairs_only(tables, tmp_path):
    root, grasps, qa = tables
    res = L.export_labels(grasps, qa, tmp_path / "cor", "cornell", root)
    assert res == {"frames": 2, "rectangles": 3, "path": str(tmp_path / "cor")}
    files = sorted(p.relative_to(tmp_path / "cor").as_posix() for p in (tmp_path / "cor").rglob("*.txt"))
    assert files == ["train/s1/0000.txt", "train/s1/0002.txt"]
    _same_rects(L.read_cornell(tmp_path / "cor/train/s1/0000.txt"), RECTS[:2])
    L.export_labels(grasps, qa, tmp_path / "jac", "jacquard", root)
    _same_rects(L.read_jacquard(tmp_path / "jac/train/s1/0002_grasps.txt"), RECTS[2:])
    assert not (tmp_path / "jac/train/s1/0001_grasps.txt").exists()


def test_export_refuses_non_empty_out_unless_force(tables, tmp_path):
    root, grasps, qa = tables
    out = tmp_path / "cor"
    out.mkdir()
    (out / "stale.txt").write_text("old")
    with pytest.raises(BadInput, match="not empty"):
        L.export_labels(grasps, qa, out, "cornell", root)
    assert (out / "stale.txt").read_text() == "old"
    L.export_labels(grasps, qa, out, "cornell", root, force=True)
    assert not (out / "stale.txt").exists() and (out / "train/s1/0000.txt").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cor", "repo"]  # no temp folders left


def test_export_coco(tables, tmp_path):
    root, grasps, qa = tables
    res = L.export_labels(grasps, qa, tmp_path / "coco", "coco", root)
    ds = json.loads((tmp_path / "coco/annotations.json").read_text())
    assert res["path"] == str(tmp_path / "coco/annotations.json")
    assert [(i["id"], i["file_name"], i["width"], i["height"]) for i in ds["images"]] == [
        (1, "data/raw/train/s1/rgb/0000.png", 64, 48),
        (2, "data/raw/train/s1/rgb/0002.png", 64, 48),
    ]
    assert [a["image_id"] for a in ds["annotations"]] == [1, 1, 2]
    assert [a["id"] for a in ds["annotations"]] == [1, 2, 3]
    assert np.allclose([a["rbox"][0] for a in ds["annotations"]], [RECTS[0, 0], RECTS[1, 0], RECTS[2, 0]])
    with pytest.raises(BadInput, match="annotations.json: exists"):
        L.export_labels(grasps, qa, tmp_path / "coco", "coco", root)


def test_export_checks_tables(tables, tmp_path):
    root, grasps, qa = tables
    with pytest.raises(BadInput, match="grasps table: missing column"):
        L.export_labels(grasps.drop(columns=["theta"]), qa, tmp_path / "o", "cornell", root)
    with pytest.raises(BadInput, match="export format"):
        L.export_labels(grasps, qa, tmp_path / "o", "voc", root)
    bad = grasps.copy()
    bad.loc[0, "w"] = np.nan
    with pytest.raises(BadInput, match="train/s1/0000.*NaN"):
        L.export_labels(bad, qa, tmp_path / "o", "cornell", root)
    assert not (tmp_path / "o").exists()


@pytest.fixture
def seq(tmp_path):
    s = tmp_path / "raw/train/s1"
    for k in range(3):
        write_rgb(s / f"rgb/{k:04d}.png", np.zeros((48, 64, 3), np.uint8))
    write_camera(s / "camera.json", Camera(64, 48, 60.0, 60.0, 32.0, 24.0, 0.001))
    return s


def test_import_jacquard_into_recording(seq, tmp_path):
    src = tmp_path / "jac"
    src.mkdir()
    (src / "1_grasps.txt").write_text("20;30;30;12;4\n40;10;-60;8;4\n")
    (src / "2_grasps.txt").write_text("")
    written = L.import_labels(src, seq, "jacquard")
    assert written == [seq / "labels_manual/0001.txt", seq / "labels_manual/0002.txt"]
    _same_rects(L.read_cornell(written[0]), np.array([[20, 30, 30, 4, 12], [40, 10, -60, 4, 8]]))
    assert L.read_cornell(written[1]).shape == (0, 5)


def test_import_refuses_overwrite_and_checks_everything_first(seq, tmp_path):
    (seq / "labels_manual").mkdir()
    (seq / "labels_manual/0001.txt").write_text("")
    a = tmp_path / "0000.txt"
    L.write_cornell(a, RECTS[:1] * [0.1, 0.1, 1, 1, 1])
    b = tmp_path / "0001.txt"
    L.write_cornell(b, [[10, 10, 0, 4, 12]])
    with pytest.raises(BadInput, match="0001.txt: labels exist"):
        L.import_labels([a, b], seq, "cornell")
    assert not (seq / "labels_manual/0000.txt").exists()  # nothing written
    L.import_labels([a, b], seq, "cornell", force=True)
    _same_rects(L.read_cornell(seq / "labels_manual/0001.txt"), np.array([[10, 10, 0, 4, 12]]))
    # a bad second file: the first one is not written either
    c, d = tmp_path / "c2.txt", tmp_path / "d0.txt"
    L.write_cornell(c, [[5, 5, 0, 4, 12]])
    d.write_text("1 2\n")
    with pytest.raises(BadInput, match="d0.txt"):
        L.import_labels([c, d], seq, "cornell")
    assert not (seq / "labels_manual/0002.txt").exists()


def test_import_checks_frames_and_bounds(seq, tmp_path):
    f = tmp_path / "0007.txt"
    L.write_cornell(f, [[10, 10, 0, 4, 12]])
    with pytest.raises(BadInput, match=r"0007.txt: frame 7 is not in .*rgb/0007.png"):
        L.import_labels(f, seq, "cornell")
    g = tmp_path / "0001_grasps.txt"
    g.write_text("600;300;0;30;10\n")  # labelled on a 1024 px image: outside our 64 x 48 frame
    with pytest.raises(BadInput, match=r"centre \(600.0, 300.0\) lies outside the 64x48 image"):
        L.import_labels(g, seq, "jacquard")
    (tmp_path / "0001.txt").write_text("20;30;0;12;4\n")
    with pytest.raises(BadInput, match="0001_grasps.txt: frame 1 also given by .*0001.txt"):
        L.import_labels([tmp_path / "0001.txt", g], seq, "jacquard")
    with pytest.raises(BadInput, match="no frame number"):
        L.import_labels(tmp_path / "labels.txt", seq, "cornell")


# --- CLI -----------------------------------------------------------------------------------------


def test_cli_export_and_import_labels(tables, seq, tmp_path):
    root, grasps, qa = tables
    write_table(tmp_path / "grasps.parquet", grasps)
    write_table(tmp_path / "qa.parquet", qa)
    run = CliRunner().invoke
    res = run(
        app,
        [
            "export",
            "labels",
            "--format",
            "coco",
            "--grasps",
            str(tmp_path / "grasps.parquet"),
            "--qa",
            str(tmp_path / "qa.parquet"),
            "--root",
            str(root),
            "--out",
            str(tmp_path / "coco"),
        ],
    )
    assert res.exit_code == 0, res.output
    assert len(json.loads((tmp_path / "coco/annotations.json").read_text())["annotations"]) == 3
    res = run(
        app,
        [
            "export",
            "labels",
            "--format",
            "jacquard",
            "--grasps",
            str(tmp_path / "grasps.parquet"),
            "--qa",
            str(tmp_path / "qa.parquet"),
            "--root",
            str(root),
            "--out",
            str(tmp_path / "jac"),
        ],
    )
    assert res.exit_code == 0, res.output
    res = run(
        app,
        [
            "export",
            "labels",
            "--format",
            "coco",
            "--grasps",
            str(tmp_path / "nope.parquet"),
            "--qa",
            str(tmp_path / "qa.parquet"),
            "--out",
            str(tmp_path / "coco2"),
        ],
    )
    assert res.exit_code == 2 and "error:" in res.stderr and "nope.parquet: missing grasps table" in res.stderr
    # import labels
    src = tmp_path / "mine"
    src.mkdir()
    (src / "0001_grasps.txt").write_text("20;30;30;12;4\n")
    args = ["import", "labels", str(src), "--format", "jacquard", "--into", str(seq)]
    res = run(app, args)
    assert res.exit_code == 0, res.output
    assert (seq / "labels_manual/0001.txt").is_file()
    res = run(app, args)
    assert res.exit_code == 2 and "error:" in res.stderr and "labels exist" in res.stderr
    assert run(app, args + ["--force"]).exit_code == 0
    res = run(app, ["import", "labels", str(src / "0001_grasps.txt"), "--format", "coco", "--into", str(seq)])
    assert res.exit_code == 2 and "import format must be one of cornell, cvat, jacquard, labelstudio" in res.stderr


def test_ingest_reads_strict_labels_and_reports_bad_ones(seq):
    from autograsp.io.recording import scan_recordings

    (seq / "depth").mkdir()
    import cv2

    for k in range(3):
        cv2.imwrite(str(seq / f"depth/{k:04d}.png"), np.full((48, 64), 500, np.uint16))
    L.write_cornell(seq / "labels_manual/0000.txt", [[10, 10, 0, 4, 12]])
    lines = _cornell_lines(np.array([[10, 10, 0, 4, 12], [30, 20, 45, 4, 12]]))
    del lines[2]
    (seq / "labels_manual/0001.txt").write_text("\n".join(lines) + "\n")
    res = scan_recordings(seq.parent.parent)
    assert list(res.manual["frame"]) == [0]
    assert any("0001.txt:1: lines 1-4 are not a rectangle" in w for w in res.warnings)


# --- CVAT and Label Studio: the tools' conventions by hand ----------------------------------------

# the brief's example: a 100 x 50 box (opening h = 100 along the closing axis, jaws w = 50) centred at our
# (320, 240) = (320.5, 240.5) with the tools' origin at the image's outer corner, closing axis at 30 deg
HAND = np.array([[320.0, 240.0, 30.0, 50.0, 100.0]])
C30, S30 = np.sqrt(3) / 2, 0.5


def _frame(rects, width=640, height=480, frame=0, seq="s1"):
    return L.FrameLabels(
        "train", seq, frame, f"data/raw/train/{seq}/rgb/{frame:04d}.png", R.as_rects(rects), width, height
    )


def _boxes(xml_text):
    return [b.attrib for b in ET.fromstring(xml_text.split("\n", 1)[1]).iter("box")]


def test_cvat_hand_computed_example():
    (b,) = _boxes(CV.cvat_xml([_frame(HAND)]))
    # unrotated box about the centre: x 320.5 -+ 50, y 240.5 -+ 25; rotation clockwise on screen = theta
    assert {k: b[k] for k in ("label", "xtl", "ytl", "xbr", "ybr", "rotation")} == {
        "label": "grasp",
        "xtl": "270.5",
        "ytl": "215.5",
        "xbr": "370.5",
        "ybr": "265.5",
        "rotation": "30.0",
    }
    # theta -30 (closing axis up-right on screen) is CVAT's 330, CVAT's range being [0, 360)
    (b2,) = _boxes(CV.cvat_xml([_frame([[320, 240, -30, 50, 100]])]))
    assert b2["rotation"] == "330.0"


def test_cvat_box_corners_follow_cvats_rotation_about_the_centre():
    # CVAT turns a corner p of the unrotated box into c + R(rot) (p - c), R = [[cos, -sin], [sin, cos]]
    # on x-right / y-down pixels (clockwise on screen): those corners are ours + 0.5, in Cornell order
    r = np.array([[50.25, 40.0, 25.0, 12.0, 36.0], [10.0, 30.0, -70.0, 6.0, 20.0]])
    for b, ours in zip(_boxes(CV.cvat_xml([_frame(r)])), R.to_corners(r)):
        x0, y0, x1, y1, rot = (float(b[k]) for k in ("xtl", "ytl", "xbr", "ybr", "rotation"))
        c = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
        a = np.deg2rad(rot)
        M = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        cvat = [c + M @ (np.array(p) - c) for p in ((x0, y0), (x1, y0), (x1, y1), (x0, y1))]
        assert np.allclose(cvat, ours + 0.5, atol=1e-9)


def test_cvat_reads_a_file_as_cvat_writes_it(tmp_path):
    f = tmp_path / "annotations.xml"
    f.write_text("""<?xml version="1.0" encoding="utf-8"?>
<annotations>
  <version>1.1</version>
  <meta><task><id>7</id><name>logs</name><labels><label><name>grasp</name></label></labels></task>
    <dumped>2026-01-01 10:00:00.000000+00:00</dumped></meta>
  <image id="3" name="train/s1/rgb/0002.png" width="64" height="48">
    <box label="grasp" source="manual" occluded="0" xtl="10.00" ytl="20.00" xbr="50.00" ybr="30.00"
         rotation="90.00" z_order="0"></box>
    <box label="grasp" source="manual" occluded="0" xtl="1.50" ytl="2.50" xbr="9.50" ybr="6.50" z_order="0">
      <attribute name="quality">good</attribute></box>
  </image>
  <image id="4" name="train/s1/rgb/0001.png" width="64" height="48"></image>
</annotations>
""")
    im, empty = CV.read_cvat(f)
    assert (im.name, im.width, im.height, empty.rects.shape) == ("train/s1/rgb/0002.png", 64, 48, (0, 5))
    # centre (30, 25) -> ours (29.5, 24.5); width 40 = opening h, height 10 = jaws w; 90 deg wraps to -90
    # no rotation attribute: 0 deg
    assert np.allclose(im.rects, [[29.5, 24.5, -90.0, 10.0, 40.0], [5.0, 4.0, 0.0, 4.0, 8.0]])


rect_in_image = st.tuples(
    st.floats(0, 63), st.floats(0, 47), st.floats(-90, 89.999), st.floats(1, 60), st.floats(1, 120)
)


def _same_exactly(a, b, tol=1e-6):
    assert a.shape == b.shape
    assert np.allclose(a[:, [0, 1, 3, 4]], b[:, [0, 1, 3, 4]], rtol=0, atol=tol)
    assert np.all(R.angle_diff(a[:, 2], b[:, 2]) <= tol)
    assert np.all((b[:, 2] >= -90) & (b[:, 2] < 90))


@settings(max_examples=40, deadline=None)
@given(st.lists(rect_in_image, min_size=1, max_size=6))
def test_cvat_round_trip_within_1e6(tmp_path_factory, rects):
    f = tmp_path_factory.mktemp("cv") / "annotations.xml"
    r = R.as_rects(rects)
    f.write_text(CV.cvat_xml([_frame(r, 64, 48)]))
    (im,) = CV.read_cvat(f)
    _same_exactly(im.rects, r)


def test_labelstudio_hand_computed_example():
    (res,) = LS.ls_tasks([_frame(HAND)])[0]["predictions"][0]["result"]
    # top-left corner before rotation: centre - 50 (cos 30, sin 30) - 25 (-sin 30, cos 30)
    px, py = 320.5 - 50 * C30 + 25 * S30, 240.5 - 50 * S30 - 25 * C30
    assert (px, py) == pytest.approx((289.6987298, 193.8493649), abs=1e-6)
    v = res["value"]
    assert v["x"] == pytest.approx(45.26542653, abs=1e-7)  # 289.69873 / 640 * 100
    assert v["y"] == pytest.approx(40.38528436, abs=1e-7)  # 193.84936 / 480 * 100
    assert v["width"] == pytest.approx(15.625)  # 100 px of 640
    assert v["height"] == pytest.approx(10.4166667)  # 50 px of 480
    assert v["rotation"] == 30 and v["rectanglelabels"] == ["grasp"]
    assert (res["type"], res["original_width"], res["original_height"]) == ("rectanglelabels", 640, 480)


def test_labelstudio_corners_follow_its_top_left_rotation():
    # Label Studio's corners: p, p + W u, p + W u + H v, p + H v with p = (x X, y Y) / 100, W = width X / 100,
    # H = height Y / 100, u = (cos r, sin r), v = (-sin r, cos r): ours + 0.5 in Cornell order
    r = np.array([[50.25, 40.0, 25.0, 12.0, 36.0], [10.0, 30.0, -70.0, 6.0, 20.0], [30, 20, -90, 8, 16]])
    X, Y = 64, 48
    for res, ours in zip(LS.ls_tasks([_frame(r, X, Y)])[0]["predictions"][0]["result"], R.to_corners(r)):
        v = res["value"]
        p = np.array([v["x"] * X, v["y"] * Y]) / 100
        W, H = v["width"] * X / 100, v["height"] * Y / 100
        a = np.deg2rad(v["rotation"])
        u, w = np.array([np.cos(a), np.sin(a)]), np.array([-np.sin(a), np.cos(a)])
        assert np.allclose([p, p + W * u, p + W * u + H * w, p + H * w], ours + 0.5, atol=1e-9)


def _as_reviewed(tasks):
    """What Label Studio exports after a person submits each task unchanged: predictions -> annotations."""
    for t in tasks:
        t["annotations"] = [{"id": 1, "was_cancelled": False, "result": t["predictions"][0]["result"]}]
    return tasks


@settings(max_examples=40, deadline=None)
@given(st.lists(rect_in_image, min_size=1, max_size=6))
def test_labelstudio_round_trip_within_1e6(tmp_path_factory, rects):
    f = tmp_path_factory.mktemp("ls") / "export.json"
    r = R.as_rects(rects)
    f.write_text(json.dumps(_as_reviewed(LS.ls_tasks([_frame(r, 64, 48)]))))
    (im,) = LS.read_labelstudio(f)
    _same_exactly(im.rects, r)


def test_labelstudio_reads_the_submitted_annotation_only(tmp_path):
    tasks = LS.ls_tasks([_frame(HAND, frame=0), _frame(HAND, frame=1), _frame(HAND, frame=2)])
    edited = json.loads(json.dumps(tasks[0]["predictions"][0]["result"]))
    edited[0]["value"]["rotation"] = 300.0  # a person turned the box
    tasks[0]["annotations"] = [{"result": [], "was_cancelled": True}, {"result": edited}]
    tasks[1]["annotations"] = [{"result": [], "was_cancelled": True}]  # skipped: nothing submitted
    f = tmp_path / "export.json"
    f.write_text(json.dumps(tasks))
    got = LS.read_labelstudio(f)
    assert [g.name for g in got] == [f"train/s1/rgb/{k:04d}.png" for k in range(3)]
    assert [len(g.rects) for g in got] == [1, 0, 0]  # tasks 1 and 2: predictions are not labels
    assert got[0].rects[0, 2] == pytest.approx(-60)  # 300 deg clockwise = -60
    # the top-left corner stayed put (Label Studio turns about it): the centre moved
    tl = R.to_corners(got[0].rects)[0, 0] + 0.5
    assert np.allclose(tl, [edited[0]["value"]["x"] * 6.4, edited[0]["value"]["y"] * 4.8])


def test_labelstudio_image_from_local_files_url(tmp_path):
    t = {"data": {"image": "/data/local-files/?d=data/my%20raw/train/s1/rgb/0007.png"}, "annotations": [{"result": []}]}
    u = {"data": {"image": "http://host/x/test%20a/s2/rgb/0003.png"}}
    f = tmp_path / "export.json"
    f.write_text(json.dumps([t, u]))
    assert [g.name for g in LS.read_labelstudio(f)] == [
        "data/my raw/train/s1/rgb/0007.png",
        "/x/test a/s2/rgb/0003.png",
    ]


# --- CVAT and Label Studio: bad input names the file ---------------------------------------------


@pytest.mark.parametrize(
    "body, why",
    [
        ("<annotations><image name='a.png' width='64' height='48'><box", "annotations.xml: not well-formed XML"),
        ("<dataset/>", "annotations.xml: root element <dataset>"),
        ("<annotations><track id='0' label='grasp'/></annotations>", "CVAT for video"),
        (
            "<annotations><image name='a.png' width='64' height='48'><polygon label='grasp' points='1,2;3,4'/>"
            "</image></annotations>",
            r"annotations.xml: image 'a.png': a <polygon>",
        ),
        (
            "<annotations><image name='a.png' width='64' height='48'><box label='cup' xtl='1' ytl='1' xbr='5' "
            "ybr='5'/></image></annotations>",
            r"image 'a.png': a box labelled 'cup'",
        ),
        (
            "<annotations><image name='a.png' width='64' height='48'><box label='grasp' xtl='1' ytl='1' xbr='5'/>"
            "</image></annotations>",
            "a <box> without ybr",
        ),
        (
            "<annotations><image name='a.png' width='64' height='48'><box label='grasp' xtl='1' ytl='1' xbr='5' "
            "ybr='nan'/></image></annotations>",
            "box ybr: value must be finite",
        ),
        (
            "<annotations><image name='a.png' width='64' height='48'><box label='grasp' xtl='5' ytl='1' xbr='5' "
            "ybr='4'/></image></annotations>",
            "an empty box",
        ),
        ("<annotations><image name='a.png' height='48'/></annotations>", "width must be a positive whole number"),
    ],
)
def test_cvat_bad_input_names_file_and_image(tmp_path, body, why):
    f = tmp_path / "annotations.xml"
    f.write_text(body)
    with pytest.raises(BadInput, match=why):
        CV.read_cvat(f)


def _ls_file(tmp_path, result, data=None):
    f = tmp_path / "project-1.json"
    f.write_text(
        json.dumps(
            [
                {
                    "id": 12,
                    "data": data or {"image": "/data/local-files/?d=train/s1/rgb/0001.png"},
                    "annotations": [{"result": result}],
                }
            ]
        )
    )
    return f


GOOD_LS = {
    "type": "rectanglelabels",
    "original_width": 64,
    "original_height": 48,
    "value": {"x": 10, "y": 10, "width": 20, "height": 10, "rotation": 0, "rectanglelabels": ["grasp"]},
}


@pytest.mark.parametrize(
    "change, why",
    [
        ({"type": "polygonlabels"}, r"project-1.json: task 12 \(image 'train/s1/rgb/0001.png'\): a 'polygonlabels'"),
        ({"value": {**GOOD_LS["value"], "rectanglelabels": ["cup"]}}, r"task 12 .*labelled \['cup'\]"),
        ({"original_width": None}, "original_width must be a positive whole number"),
        ({"image_rotation": 90}, "image_rotation 90"),
        ({"value": {**GOOD_LS["value"], "x": "left"}}, r"value.x: not a number"),
        ({"value": {**GOOD_LS["value"], "width": 0}}, "width and height must be > 0"),
    ],
)
def test_labelstudio_bad_result_names_file_and_task(tmp_path, change, why):
    with pytest.raises(BadInput, match=why):
        LS.read_labelstudio(_ls_file(tmp_path, [{**GOOD_LS, **change}]))


def test_labelstudio_bad_file(tmp_path):
    f = tmp_path / "export.json"
    f.write_text('[{"data": {"image": "a.png"}, ')
    with pytest.raises(BadInput, match=r"export.json: not JSON \(.* at line 1"):
        LS.read_labelstudio(f)
    f.write_text('{"data": {}}')
    with pytest.raises(BadInput, match="export.json: expected Label Studio's JSON export, a list of tasks"):
        LS.read_labelstudio(f)
    f.write_text('[{"id": 4, "data": {"text": "x"}}]')
    with pytest.raises(BadInput, match="export.json: task 4: data has neither split/sequence/frame nor an 'image'"):
        LS.read_labelstudio(f)


# --- CVAT and Label Studio: export -> tool -> import into a recording ------------------------------


@pytest.fixture
def small_tables(tmp_path):
    """Like ``tables``, with rectangles inside the 64 x 48 frames (frames 0 and 2 kept, 1 rejected)."""
    root = tmp_path / "repo"
    for k in (0, 2):
        write_rgb(root / f"data/raw/train/s1/rgb/{k:04d}.png", np.zeros((48, 64, 3), np.uint8))
    small = np.array([[20.25, 30.5, 30.0, 6.0, 14.0], [40, 10, -60, 4, 8], [12, 12, -90, 5, 9]])
    rows = [
        dict(
            pair_id=f"train/s1/{fr:04d}",
            split="train",
            sequence="s1",
            frame=fr,
            rgb_path=f"data/raw/train/s1/rgb/{fr:04d}.png",
            x=r[0],
            y=r[1],
            theta=r[2],
            w=r[3],
            h=r[4],
        )
        for fr, rs in ((0, small[:2]), (1, small[2:]), (2, small[2:]))
        for r in rs
    ]
    qa = pd.DataFrame({"pair_id": ["train/s1/0000", "train/s1/0001", "train/s1/0002"], "keep": [True, False, True]})
    return root, pd.DataFrame(rows), qa, small


@pytest.mark.parametrize("fmt", ["cvat", "labelstudio"])
def test_export_then_import_gives_the_kept_labels_as_manual(small_tables, seq, tmp_path, fmt):
    root, grasps, qa, small = small_tables
    res = L.export_labels(grasps, qa, tmp_path / "out", fmt, root)
    path = Path(res["path"])
    assert (res["frames"], res["rectangles"], path.name) == (2, 3, L.get(fmt, "export").filename)
    if fmt == "labelstudio":
        path.write_text(json.dumps(_as_reviewed(json.loads(path.read_text()))))
    written = L.import_labels(path, seq, fmt)
    assert written == [seq / "labels_manual/0000.txt", seq / "labels_manual/0002.txt"]
    _same_rects(L.read_cornell(written[0]), small[:2])  # Cornell files keep 3 decimals
    _same_rects(L.read_cornell(written[1]), small[2:])
    # the same file given as its folder (CVAT's export zip unpacked), or once more: labels exist
    with pytest.raises(BadInput, match="labels_manual/0000.txt: labels exist"):
        L.import_labels(path.parent if fmt == "cvat" else path, seq, fmt)


def test_export_cvat_is_deterministic_and_refuses_overwrite(small_tables, tmp_path):
    root, grasps, qa, _ = small_tables
    a = Path(L.export_labels(grasps, qa, tmp_path / "a", "cvat", root)["path"]).read_bytes()
    b = Path(L.export_labels(grasps, qa, tmp_path / "b", "cvat", root)["path"]).read_bytes()
    assert a == b
    with pytest.raises(BadInput, match="annotations.xml: exists"):
        L.export_labels(grasps, qa, tmp_path / "a", "cvat", root)


def _cvat_one(
    tmp_path,
    name,
    box="<box label='grasp' xtl='10' ytl='10' xbr='30' ybr='16' rotation='15'/>",
    size="width='64' height='48'",
):
    f = tmp_path / "annotations.xml"
    f.write_text(f"<annotations><version>1.1</version><image id='0' name='{name}' {size}>{box}</image></annotations>")
    return f


def test_import_cvat_checks_image_frame_and_size(seq, tmp_path):
    with pytest.raises(
        BadInput,
        match=r"annotations.xml: image 'train/s1/rgb/0007.png': frame 7 is not in "
        r".*\(no rgb/0007.png\)",
    ):
        L.import_labels(_cvat_one(tmp_path, "train/s1/rgb/0007.png"), seq, "cvat")
    with pytest.raises(BadInput, match=r"image 'rgb/frame.png': no frame number in the image name"):
        L.import_labels(_cvat_one(tmp_path, "rgb/frame.png"), seq, "cvat")
    with pytest.raises(BadInput, match=r"image '0001.png': the image is 640x480, .*camera.json says 64x48"):
        L.import_labels(_cvat_one(tmp_path, "0001.png", size="width='640' height='480'"), seq, "cvat")
    with pytest.raises(
        BadInput,
        match=r"annotations.xml: no image of train/s1 in it \(1 image\(s\), "
        r"e.g. 'test/s1/rgb/0001.png'",
    ):
        L.import_labels(_cvat_one(tmp_path, "test/s1/rgb/0001.png"), seq, "cvat")
    far = "<box label='grasp' xtl='100' ytl='10' xbr='130' ybr='16'/>"
    with pytest.raises(BadInput, match=r"image '0001.png': rectangle centre \(114.5, 12.5\) lies outside"):
        L.import_labels(_cvat_one(tmp_path, "0001.png", box=far), seq, "cvat")
    assert not (seq / "labels_manual").exists()  # nothing written on any of these


def test_import_cvat_takes_its_recording_and_skips_images_without_boxes(seq, tmp_path):
    f = tmp_path / "annotations.xml"
    box = "<box label='grasp' xtl='10' ytl='10' xbr='30' ybr='16' rotation='15'/>"
    f.write_text(f"""<annotations><version>1.1</version>
      <image id='0' name='data/raw/train/s1/rgb/0001.png' width='64' height='48'>{box}</image>
      <image id='1' name='data/raw/train/s2/rgb/0001.png' width='64' height='48'>{box}</image>
      <image id='2' name='data/raw/train/s1/rgb/0002.png' width='64' height='48'/>
    </annotations>""")
    assert L.import_labels(f, seq, "cvat") == [seq / "labels_manual/0001.txt"]
    _same_rects(L.read_cornell(seq / "labels_manual/0001.txt"), np.array([[19.5, 12.5, 15.0, 6.0, 20.0]]))
    assert sorted(p.name for p in (seq / "labels_manual").iterdir()) == ["0001.txt"]


def test_import_labelstudio_unknown_frame_names_file_and_task(seq, tmp_path):
    f = _ls_file(tmp_path, [GOOD_LS], data={"image": "x.png", "split": "train", "sequence": "s1", "frame": 9})
    with pytest.raises(
        BadInput,
        match=r"project-1.json: task 12 \(image 'train/s1/rgb/0009.png'\): frame 9 is "
        r"not in",
    ):
        L.import_labels(f, seq, "labelstudio")


def test_import_dataset_format_wants_one_file(seq, tmp_path):
    with pytest.raises(BadInput, match="the cvat format reads one file"):
        L.import_labels([tmp_path / "a.xml", tmp_path / "b.xml"], seq, "cvat")
    with pytest.raises(BadInput, match="a folder without annotations.xml"):
        L.import_labels(tmp_path, seq, "cvat")
    with pytest.raises(BadInput, match="nope.xml: missing CVAT annotations file"):
        L.import_labels(tmp_path / "nope.xml", seq, "cvat")


def test_cli_cvat_and_labelstudio_round_trip(small_tables, seq, tmp_path):
    root, grasps, qa, small = small_tables
    write_table(tmp_path / "grasps.parquet", grasps)
    write_table(tmp_path / "qa.parquet", qa)
    run = CliRunner().invoke
    common = ["--grasps", str(tmp_path / "grasps.parquet"), "--qa", str(tmp_path / "qa.parquet"), "--root", str(root)]
    for fmt in ("cvat", "labelstudio"):
        res = run(app, ["export", "labels", "--format", fmt, "--out", str(tmp_path / fmt), *common])
        assert res.exit_code == 0, res.output
        assert "wrote 3 rectangles of 2 frames" in res.output
    ls = tmp_path / "labelstudio/tasks.json"
    ls.write_text(json.dumps(_as_reviewed(json.loads(ls.read_text()))))
    res = run(app, ["import", "labels", str(tmp_path / "cvat/annotations.xml"), "--format", "cvat", "--into", str(seq)])
    assert res.exit_code == 0, res.output
    assert "wrote 2 label file(s)" in res.output
    res = run(app, ["import", "labels", str(ls), "--format", "labelstudio", "--into", str(seq), "--force"])
    assert res.exit_code == 0, res.output
    _same_rects(L.read_cornell(seq / "labels_manual/0000.txt"), small[:2])
    (tmp_path / "bad.xml").write_text("<annotations><image")
    res = run(app, ["import", "labels", str(tmp_path / "bad.xml"), "--format", "cvat", "--into", str(seq)])
    assert res.exit_code == 2 and "error:" in res.stderr and "bad.xml: not well-formed XML" in res.stderr


# --- the registry: a format is one module ---------------------------------------------------------


def test_a_new_format_is_one_module(small_tables, tmp_path):
    # a module dropped next to the others (here: a folder added to the package's search path) is found
    # by export, import and the CLI's messages, with no list edited anywhere
    import sys

    import autograsp.io.labelformats as pkg
    from autograsp.io.labelformats import _registry

    extra = tmp_path / "formats"
    extra.mkdir()
    (extra / "toy.py").write_text(
        "from autograsp.io.labelformats._base import PerFrameFormat\n"
        "class Toy(PerFrameFormat):\n"
        "    name = 'toy'\n"
        "    suffix = '.toy'\n"
        "    def format_rects(self, rects):\n"
        "        return ''.join(f'{r[0]:.1f},{r[1]:.1f}\\n' for r in rects)\n"
        "FORMAT = Toy()\n"
    )
    saved = pkg.__path__
    pkg.__path__ = [*saved, str(extra)]
    _registry.formats.cache_clear()
    try:
        assert "toy" in _registry.names() and "toy" not in _registry.names(importable=True)
        root, grasps, qa, _ = small_tables
        L.export_labels(grasps, qa, tmp_path / "o", "toy", root)
        assert (tmp_path / "o/train/s1/0000.toy").read_text() == "20.2,30.5\n40.0,10.0\n"
        with pytest.raises(
            BadInput, match="export format must be one of coco, cornell, cvat, jacquard, labelstudio, toy, got 'voc'"
        ):
            L.export_labels(grasps, qa, tmp_path / "p", "voc", root)
        with pytest.raises(
            BadInput, match="import format must be one of cornell, cvat, jacquard, labelstudio, got 'toy'"
        ):
            L.import_labels(tmp_path, tmp_path, "toy")
    finally:
        pkg.__path__ = saved
        _registry.formats.cache_clear()
        sys.modules.pop("autograsp.io.labelformats.toy", None)
    assert "toy" not in _registry.names()


def test_registry_lists_the_formats():
    assert L.FORMATS == ("coco", "cornell", "cvat", "jacquard", "labelstudio")
    assert L.IMPORT_FORMATS == ("cornell", "cvat", "jacquard", "labelstudio")
