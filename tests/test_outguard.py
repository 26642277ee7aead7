"""Issue 44: what --force may replace (io/outguard.py), all-or-none multi-file writes (io/atomic.py), and
`autograsp label --force` building its OUT beside the old one."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import pandas as pd
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bad_inputs_cases as C  # noqa: E402

from autograsp.io import atomic  # noqa: E402
from autograsp.io.errors import BadInput  # noqa: E402
from autograsp.io.outguard import check_out  # noqa: E402


@pytest.fixture
def ws(tmp_path, monkeypatch):
    """A project folder (the current folder) with data/, .git/ and the recording data/raw/train/s1."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / ".git").mkdir()
    C.write_sequence(tmp_path / "data/raw/train/s1")
    return tmp_path


@pytest.mark.parametrize(
    "out, kw, why",
    [
        (".", {}, "would replace the current folder"),
        ("data", {}, "would replace the project's data/"),
        (".git", {}, "would replace .git"),
        (".git/objects", {}, "would replace .git"),
        ("data/raw", {}, "contains ("),
        ("data/raw/train/s1", {}, "is a recording"),
        ("data/raw/train/s1/labels", {}, "lies inside the recording"),
        ("data/raw/train", {"recordings": ["data/raw/train/s1"]}, "contains the input recording"),
        ("data/raw/train/s1/x", {"recordings": ["data/raw/train/s1"]}, "lies inside the input recording"),
        ("src", {"inputs": ["src/a.png"]}, "contains the input src/a.png"),
        ("link", {}, "is a recording"),  # a symlink to the recording is the recording
    ],
)
def test_check_out_refuses_what_force_would_lose(ws, out, kw, why):
    os.symlink(ws / "data/raw/train/s1", ws / "link")
    with pytest.raises(BadInput, match=f"^{out}: .*{why}".replace("(", r"\(")):
        check_out(out, **kw)


@pytest.mark.parametrize(
    "out, kw",
    [
        ("exports/cornell", {}),  # a new folder
        ("data/exports", {}),  # inside data/, not data/ itself
        ("data/raw/train/s2", {"may_be_recording": True}),  # an import's new recording
        ("data/raw/train/s1", {"may_be_recording": True}),  # an import replacing its earlier one
    ],
)
def test_check_out_allows_new_and_own_outputs(ws, out, kw):
    assert check_out(out, **kw) == Path(out)


def test_write_files_atomic_writes_none_when_one_fails(tmp_path):
    (tmp_path / "a.txt").write_text("old a\n")
    (tmp_path / "blocker").write_text("a file where a folder is needed\n")
    with pytest.raises(OSError):
        atomic.write_files_atomic(
            {tmp_path / "a.txt": "new a\n", tmp_path / "b.txt": "new b\n", tmp_path / "blocker/c.txt": "new c\n"}
        )
    assert (tmp_path / "a.txt").read_text() == "old a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "blocker"]  # no b.txt, no temporaries


def test_write_files_atomic_puts_back_what_a_failed_rename_replaced(tmp_path, monkeypatch):
    (tmp_path / "a.txt").write_text("old a\n")
    real, calls = os.replace, []

    def flaky(src, dst):
        calls.append(dst)
        if len(calls) == 2:
            raise OSError("disk gone")
        return real(src, dst)

    monkeypatch.setattr(atomic.os, "replace", flaky)
    with pytest.raises(OSError, match="disk gone"):
        atomic.write_files_atomic({tmp_path / "a.txt": "new a\n", tmp_path / "b.txt": "new b\n"})
    monkeypatch.undo()
    assert (tmp_path / "a.txt").read_text() == "old a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]


def test_label_force_swaps_in_the_same_tables_as_a_fresh_out(tmp_path):
    """`label --out old --force` replaces old/ whole, with the tables a fresh OUT gets (mask paths into OUT)."""
    C.write_sequence(tmp_path / "rec/train/s1")
    for rel, text in C.OLD_OUT.items():
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text(text)
    r, _ = C._invoke(tmp_path, ["label", "rec/train/s1", "--out", "fresh"])
    assert r.exit_code == 0, r.output
    r, changed = C._invoke(tmp_path, ["label", "rec/train/s1", "--out", "old", "--force"])
    assert r.exit_code == 0, r.output
    assert sorted(os.listdir(tmp_path)) == ["fresh", "old", "rec"]  # no temporary left beside OUT
    assert not (tmp_path / "old/masks/p.png").exists()  # the earlier output is replaced, not merged
    assert all(c.startswith("old/") for c in changed)
    for name in ("pairs", "grasps", "spines", "qa"):
        a = pd.read_parquet(tmp_path / f"fresh/{name}.parquet")
        b = pd.read_parquet(tmp_path / f"old/{name}.parquet")
        for c in [c for c in b.columns if c.endswith("_path")]:
            b[c] = [v.replace("old/", "fresh/", 1) if isinstance(v, str) else v for v in b[c]]
        pd.testing.assert_frame_equal(a, b)
    p = pd.read_parquet(tmp_path / "old/pairs.parquet")
    assert len(p) == 2 and all((tmp_path / m).is_file() for m in p["mask_path"])


def test_one_file_export_may_go_into_the_current_folder_not_into_a_recording(ws):
    assert check_out(".", replaces=False) == Path(".")
    assert check_out("data", replaces=False) == Path("data")
    for out in ("data/raw/train/s1", "data/raw/train/s1/rgb"):
        with pytest.raises(BadInput, match="the recording"):
            check_out(out, replaces=False)


def test_json_files_over_the_size_limit_are_refused_before_reading(tmp_path, monkeypatch):
    from autograsp.io import jsonsafe
    from autograsp.io.camera import read_camera
    from autograsp.io.labelformats.labelstudio import read_labelstudio

    monkeypatch.setattr(jsonsafe, "MAX_JSON_BYTES", 100)
    for name, read in (("camera.json", read_camera), ("tasks.json", read_labelstudio)):
        (tmp_path / name).write_text(json.dumps({"pad": "x" * 200}))
        with pytest.raises(BadInput, match=f"{name}: 2.. bytes, more than the 100"):
            read(tmp_path / name)
