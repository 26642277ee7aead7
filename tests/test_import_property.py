"""Issue 44: `autograsp import labels` on random and adversarial CVAT, Label Studio, Cornell and Jacquard files has
two outcomes only: a complete import (exit 0, every file written reads back as Cornell, nothing else touched) or
``error: ...`` with exit 2 and the recording exactly as it was. Never a traceback, never half an import."""

from __future__ import annotations

import json
import re
import shutil
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import bad_inputs_cases as C
from autograsp.core import rect as R
from autograsp.io.labelformats import read_cornell

W, H = C.W, C.H
SEQ = "raw/train/s1"
EARLIER = "0.000 0.000\n10.000 0.000\n10.000 5.000\n0.000 5.000\n"  # labels_manual/0000.txt before the import

# numbers as the files hold them: mostly plausible, some adversarial
plausible = st.floats(-5, 70, allow_nan=False)
adversarial = st.sampled_from(
    [0.0, -0.0, 1e308, -1e308, 1e-308, float("nan"), float("inf"), -float("inf"), 1e20, -1.0, 10**400, 2**63]
)
number = st.one_of(plausible, plausible, plausible, adversarial)
# JSON values where a number belongs: numbers, and what must not pass for one
json_value = st.one_of(number, number, st.sampled_from(["45", "", "abc", True, False, None, [1], {"a": 1}]))
token = st.one_of(number.map(repr), number.map(str), st.sampled_from(["abc", "", "1e309", "0x10", "1_0", "١٢"]))
frame = st.one_of(st.integers(0, 2), st.integers(0, 2), st.sampled_from([-1, 3, 10**30, True, False, "1", 1.0, None]))


def _rect():
    """A plausible rectangle (x, y, theta, w, h) ours, or one with an adversarial value."""
    good = st.tuples(st.floats(0, 63), st.floats(0, 47), st.floats(-90, 89), st.floats(2, 30), st.floats(2, 30))
    f = number.filter(lambda v: not isinstance(v, int))  # 10 ** 400 is no float: it reaches files as text only
    return st.one_of(good, good, st.tuples(f, f, f, f, f))


@st.composite
def cornell_file(draw) -> str:
    lines = []
    for r in draw(st.lists(_rect(), max_size=3)):
        with np.errstate(all="ignore"):
            q = R.to_corners(np.array([r], dtype=np.float64))[0]
        lines += [f"{float(x)!r} {float(y)!r}" for x, y in q]
    if lines and draw(st.booleans()):  # one line damaged
        i = draw(st.integers(0, len(lines) - 1))
        lines[i] = draw(st.sampled_from(["", f"{draw(token)} {draw(token)}", draw(token), "1 2 3"]))
    return "\n".join(lines) + "\n"


@st.composite
def jacquard_file(draw) -> str:
    rows = [
        ";".join(repr(float(v)) if draw(st.booleans()) else str(v) for v in (r[0], r[1], r[2], r[4], r[3]))
        for r in draw(st.lists(_rect(), max_size=3))
    ]
    if rows and draw(st.booleans()):
        rows[draw(st.integers(0, len(rows) - 1))] = ";".join(draw(st.lists(token, min_size=4, max_size=6)))
    return "\n".join(rows) + "\n"


@st.composite
def cvat_file(draw) -> str:
    images = []
    for i, k in enumerate(draw(st.lists(frame, min_size=1, max_size=3))):
        boxes = []
        for r in draw(st.lists(_rect(), max_size=2)):
            x, y, th, w, h = (float(v) for v in r)
            vals = dict(xtl=x - h / 2, ytl=y - w / 2, xbr=x + h / 2, ybr=y + w / 2, rotation=th % 360)
            if draw(st.integers(0, 5)) == 0:  # a box at ±1e308: centre 0, width beyond the float range
                vals.update(xtl=-1e308, xbr=1e308)
            if draw(st.booleans()):
                vals[draw(st.sampled_from(sorted(vals)))] = draw(token)
            boxes.append('<box label="grasp" ' + " ".join(f'{a}="{v}"' for a, v in vals.items()) + "/>")
        size = draw(st.sampled_from([(W, H), (W, H), (W, H), (2 * W, H), (0, H), ("x", H)]))
        images.append(
            f'<image id="{i}" name="train/s1/rgb/{k if isinstance(k, int) else 0:04d}.png" '
            f'width="{size[0]}" height="{size[1]}">{"".join(boxes)}</image>'
        )
    return "<annotations><version>1.1</version>" + "".join(images) + "</annotations>"


@st.composite
def labelstudio_file(draw) -> str:
    tasks = []
    for i, k in enumerate(draw(st.lists(frame, min_size=1, max_size=3))):
        results = []
        for r in draw(st.lists(_rect(), max_size=2)):
            x, y, th, w, h = (float(v) for v in r)
            v = {
                "x": 100 * (x - h / 2) / W,
                "y": 100 * (y - w / 2) / H,
                "width": 100 * h / W,
                "height": 100 * w / H,
                "rotation": th,
                "rectanglelabels": ["grasp"],
            }
            if draw(st.integers(0, 5)) == 0:  # a box of ±1e308 % centred in the image
                v.update(
                    x=-5e307,
                    width=1e308,
                    y=draw(st.sampled_from([v["y"], -5e307])),
                    height=draw(st.sampled_from([v["height"], 1e308])),
                )
            if draw(st.booleans()):
                v[draw(st.sampled_from(["x", "y", "width", "height", "rotation"]))] = draw(json_value)
            ow = draw(st.sampled_from([W, W, W, True, 0, "64", 2 * W]))
            results.append({"type": "rectanglelabels", "original_width": ow, "original_height": H, "value": v})
        ann = draw(st.sampled_from(["list", "list", "list", "string", "null", "dict"]))
        annotations = {"list": [{"result": results}], "string": "abc", "null": None, "dict": {"result": results}}[ann]
        tasks.append({"id": i, "data": {"split": "train", "sequence": "s1", "frame": k}, "annotations": annotations})
    return json.dumps(tasks, allow_nan=True)


FORMATS = {
    "cornell": ("0001.txt", cornell_file()),
    "jacquard": ("0001_grasps.txt", jacquard_file()),
    "cvat": ("annotations.xml", cvat_file()),
    "labelstudio": ("tasks.json", labelstudio_file()),
}


@pytest.fixture(scope="module")
def template(tmp_path_factory) -> Path:
    """A workspace with the recording raw/train/s1 (3 frames, 64 x 48) and labels_manual/0000.txt."""
    ws = tmp_path_factory.mktemp("import_property")
    C.write_sequence(ws / SEQ)
    (ws / SEQ / "labels_manual").mkdir()
    (ws / SEQ / "labels_manual" / "0000.txt").write_text(EARLIER)
    return ws


def _outcome(template: Path, fmt: str, name: str, text: str, force: bool) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        ws = Path(tmp) / "ws"
        shutil.copytree(template, ws, symlinks=True)
        (ws / "in").mkdir()
        (ws / "in" / name).write_text(text, encoding="utf-8")
        before = C.snapshot(ws)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # Cornell's NaN groups are skipped with a warning
            r, changed = C._invoke(
                ws, ["import", "labels", f"in/{name}", "--format", fmt, "--into", SEQ, *(["--force"] if force else [])]
            )
        assert r.exception is None or isinstance(r.exception, SystemExit), (text[:300], repr(r.exception))
        if r.exit_code == 2:
            assert r.stderr.startswith("error: ") and "Traceback" not in r.output, r.output
            assert changed == [], (text[:300], r.stderr, changed)  # nothing written, nothing lost
            return
        assert r.exit_code == 0, (text[:300], r.output)
        n = int(re.search(r"wrote (\d+) label file", r.stdout).group(1))
        assert all(c.startswith(f"{SEQ}/labels_manual/") and c.endswith(".txt") for c in changed), changed
        assert len(changed) <= n  # the files written (an identical rewrite of 0000.txt does not show)
        files = sorted((ws / SEQ / "labels_manual").glob("*.txt"))
        assert len(files) >= n and not any(p.name.startswith(".") for p in (ws / SEQ / "labels_manual").iterdir())
        for p in files:
            read_cornell(p)  # each file written reads back (BadInput would fail the test)
        if not force:
            assert (ws / SEQ / "labels_manual" / "0000.txt").read_text() == EARLIER
        assert C.snapshot(ws)[f"{SEQ}/camera.json"] == before[f"{SEQ}/camera.json"]


@pytest.mark.parametrize("fmt", sorted(FORMATS))
def test_import_labels_is_complete_or_refused(fmt, template):
    name, files = FORMATS[fmt]

    @settings(
        max_examples=100,
        deadline=None,
        suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
    )
    @given(text=files, force=st.booleans())
    def check(text, force):
        _outcome(template, fmt, name, text, force)

    check()
