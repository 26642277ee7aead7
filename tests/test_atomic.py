"""io/atomic.py: the one temp-file-then-rename writer; a failure never leaves half a file or a temporary."""

from __future__ import annotations

import doctest
import re
import stat

import numpy as np
import pandas as pd
import pytest

from autograsp.io import atomic as A
from autograsp.io.errors import BadInput
from autograsp.io.images import BadInput as ImagesBadInput, write_png
from autograsp.io.tables import read_table, write_json, write_table


def _names(d):
    return sorted(p.name for p in d.iterdir())


def test_doctests():
    res = doctest.testmod(A)
    assert res.attempted > 0 and res.failed == 0


def test_bad_input_is_one_class():
    assert ImagesBadInput is BadInput


def test_write_bytes_and_text_replace_the_whole_file(tmp_path):
    p = tmp_path / "a" / "b.bin"
    A.write_bytes_atomic(p, b"\x00" * 1000)
    A.write_bytes_atomic(p, b"xy")
    assert p.read_bytes() == b"xy" and _names(p.parent) == ["b.bin"]
    A.write_text_atomic(p, "é\n")
    assert p.read_bytes() == "é\n".encode() and stat.S_IMODE(p.stat().st_mode) == A.FILE_MODE


def test_a_failed_write_keeps_the_old_file_and_no_temporary(tmp_path):
    p = tmp_path / "t.txt"
    A.write_text_atomic(p, "old")
    with pytest.raises(RuntimeError):
        with A.atomic_path(p) as tmp:
            tmp.write_text("half")
            assert tmp.parent == p.parent and tmp.name.startswith(".t.txt.")
            raise RuntimeError("interrupted")
    assert p.read_text() == "old" and _names(tmp_path) == ["t.txt"]
    with pytest.raises(KeyboardInterrupt):
        with A.atomic_path(tmp_path / "new.txt") as tmp:
            raise KeyboardInterrupt
    assert _names(tmp_path) == ["t.txt"]


def test_a_writer_that_reads_the_format_from_the_name_gets_its_suffix(tmp_path):
    import cv2

    with A.atomic_path(tmp_path / "f.png", suffix=".tmp.png") as tmp:
        assert tmp.name.endswith(".tmp.png")
        assert cv2.imwrite(str(tmp), np.zeros((2, 2), np.uint8))
    assert cv2.imread(str(tmp_path / "f.png")).shape == (2, 2, 3) and _names(tmp_path) == ["f.png"]


def test_two_writers_in_one_folder_get_their_own_temporaries(tmp_path):
    # the old writers used a fixed ``.<name>.tmp``: two processes writing one table shared a temporary
    with A.atomic_path(tmp_path / "x") as t1, A.atomic_path(tmp_path / "x") as t2:
        assert t1 != t2
        t1.write_text("1")
        t2.write_text("2")
    assert (tmp_path / "x").read_text() in ("1", "2") and _names(tmp_path) == ["x"]


def test_format_writers_are_atomic_and_deterministic(tmp_path):
    df = pd.DataFrame({"a": np.arange(4), "b": list("wxyz")})
    write_table(tmp_path / "t.parquet", df)
    first = (tmp_path / "t.parquet").read_bytes()
    write_table(tmp_path / "t.parquet", df)
    assert (tmp_path / "t.parquet").read_bytes() == first
    pd.testing.assert_frame_equal(read_table(tmp_path / "t.parquet"), df)
    write_json(tmp_path / "m.json", {"b": np.float32(0.5), "a": np.arange(2)})
    assert (tmp_path / "m.json").read_text() == '{\n  "a": [\n    0,\n    1\n  ],\n  "b": 0.5\n}\n'
    write_png(tmp_path / "d.png", np.full((3, 4), 7, np.uint16))
    assert _names(tmp_path) == ["d.png", "m.json", "t.parquet"]
    with pytest.raises(Exception):
        write_table(tmp_path / "t.parquet", pd.DataFrame({"a": [object()]}))  # pyarrow cannot convert
    assert (tmp_path / "t.parquet").read_bytes() == first and _names(tmp_path) == ["d.png", "m.json", "t.parquet"]


def test_staged_dir_swaps_a_whole_folder(tmp_path):
    out = tmp_path / "seq"
    with A.staged_dir(out, force=False) as tmp:
        (tmp / "a.txt").write_text("1")
        assert not out.exists()
    assert _names(out) == ["a.txt"]
    assert stat.S_IMODE(out.stat().st_mode) == A.DIR_MODE  # not mkdtemp's 0o700
    with pytest.raises(BadInput, match="seq: folder is not empty; use --force"):
        with A.staged_dir(out, force=False):
            pass
    with pytest.raises(ValueError, match="midway"):
        with A.staged_dir(out, force=True) as tmp:
            (tmp / "b.txt").write_text("2")
            raise ValueError("midway")
    assert _names(out) == ["a.txt"] and _names(tmp_path) == ["seq"]
    with A.staged_dir(out, force=True) as tmp:
        (tmp / "b.txt").write_text("2")
    assert _names(out) == ["b.txt"] and _names(tmp_path) == ["seq"]


def test_check_out_dir(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(BadInput, match="f: exists and is not a folder"):
        A.check_out_dir(tmp_path / "f", force=True)
    (tmp_path / "empty").mkdir()
    assert A.check_out_dir(tmp_path / "empty", force=False) == tmp_path / "empty"
    assert A.check_out_dir(tmp_path / "absent", force=False) == tmp_path / "absent"


@pytest.mark.torch
def test_a_writer_that_records_its_file_name_gets_the_target_name(tmp_path):
    # torch.save names the zip's root folder after the file's stem: through atomic_path the checkpoint's
    # bytes would hold the random temporary name; atomic_named_path writes what a direct save writes
    import zipfile

    import torch

    state = {"w": torch.arange(4.0)}
    torch.save(state, tmp_path / "direct.pt")
    (tmp_path / "out").mkdir()
    with A.atomic_named_path(tmp_path / "out" / "direct.pt") as tmp:
        torch.save(state, tmp)
    assert (tmp_path / "out" / "direct.pt").read_bytes() == (tmp_path / "direct.pt").read_bytes()
    assert _names(tmp_path / "out") == ["direct.pt"]
    assert zipfile.ZipFile(tmp_path / "out" / "direct.pt").namelist()[0].startswith("direct/")
    with A.atomic_path(tmp_path / "other" / "direct.pt") as tmp:
        torch.save(state, tmp)
    assert (tmp_path / "other" / "direct.pt").read_bytes() != (tmp_path / "direct.pt").read_bytes()
    with pytest.raises(RuntimeError), A.atomic_named_path(tmp_path / "out" / "direct.pt") as tmp:
        tmp.write_bytes(b"half")
        raise RuntimeError("interrupted")
    assert (tmp_path / "out" / "direct.pt").read_bytes() == (tmp_path / "direct.pt").read_bytes()
    assert _names(tmp_path / "out") == ["direct.pt"]


_NEEDLES = ("os.replace(", "mkstemp(", "mkdtemp(", "tmp.replace(", "tmp.rename(", '.tmp")')


def _hand_rolled_writes(text: str) -> list[str]:
    """The temp-file-then-rename idioms in ``text`` (a DataFrame's ``.rename(columns=...)`` is not one)."""
    found = [n for n in _NEEDLES if n in text]
    return found + re.findall(r"\.rename\((?!columns=)", text)


def test_no_writer_left_outside_atomic():
    # every temp-file-then-rename in src/autograsp and stages/ goes through io/atomic (issue 17: there were 14)
    from conftest import REPO

    files = [p for p in sorted((REPO / "src" / "autograsp").rglob("*.py")) if p.name != "atomic.py"]
    files += sorted((REPO / "stages").glob("*.py"))
    assert len(files) > 50
    for f in files:
        found = _hand_rolled_writes(f.read_text(encoding="utf-8"))
        assert not found, f"{f.relative_to(REPO)} writes a temporary and renames it itself ({found}): use io/atomic"


def test_the_writer_guard_finds_the_old_idioms():
    # what cli.py, stages/finetune.py and model/train.py did before io/atomic
    assert _hand_rolled_writes('tmp = out.with_name(f".{out.name}.tmp")\nos.replace(tmp, out)\n')
    assert _hand_rolled_writes('tmp = out.with_suffix(".tmp")\ntmp.replace(out)\n')
    assert _hand_rolled_writes("tmp.rename(out)\n")
    assert not _hand_rolled_writes('df.rename(columns={"a": "b"})\n')
