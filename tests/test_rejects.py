"""qa/rejects.csv: reading hand-edited files, writing them back atomically and deterministically."""

from __future__ import annotations

import os

import pytest

from autograsp.io.images import BadInput
from autograsp.io.rejects import (
    DEFAULT_REASON,
    MAX_REASON_CHARS,
    check_rejects,
    format_rejects,
    read_rejects,
    validate_reason,
    write_rejects,
)


def test_missing_empty_and_header_only_mean_no_rejects(tmp_path):
    assert read_rejects(tmp_path / "absent.csv") == {}
    empty = tmp_path / "empty.csv"
    empty.write_bytes(b"")
    assert read_rejects(empty) == {}
    header = tmp_path / "header.csv"
    header.write_text("pair_id,reason\n")
    assert read_rejects(header) == {}


def test_reads_quoted_commas_blank_rows_bom_and_default_reason(tmp_path):
    p = tmp_path / "rejects.csv"
    p.write_bytes(
        '\ufeffpair_id,reason\r\ntrain/a/0001,"too dark, blurred"\r\n\r\n train/a/0002 ,\r\ntrain/a/0003\r\n'.encode()
    )
    assert read_rejects(p) == {
        "train/a/0001": "too dark, blurred",
        "train/a/0002": DEFAULT_REASON,
        "train/a/0003": DEFAULT_REASON,
    }


def test_pair_id_only_header(tmp_path):
    p = tmp_path / "rejects.csv"
    p.write_text("pair_id\ntrain/a/0001\n")
    assert read_rejects(p) == {"train/a/0001": DEFAULT_REASON}


def test_unquoted_comma_names_file_and_line_and_says_quote(tmp_path):
    p = tmp_path / "rejects.csv"
    p.write_text("pair_id,reason\ntrain/a/0001,fine\ntrain/a/0002,too dark, blurred\n")
    with pytest.raises(BadInput, match=r"rejects\.csv:3: 3 fields but the header has 2.*quoted"):
        read_rejects(p)


def test_missing_pair_id_column(tmp_path):
    p = tmp_path / "rejects.csv"
    p.write_text("id,reason\ntrain/a/0001,x\n")
    with pytest.raises(BadInput, match=r"rejects\.csv:1: .*'pair_id'"):
        read_rejects(p)


def test_duplicate_pair_is_an_error_naming_both_lines(tmp_path):
    p = tmp_path / "rejects.csv"
    p.write_text("pair_id,reason\ntrain/a/0001,x\ntrain/a/0002,y\ntrain/a/0001,z\n")
    with pytest.raises(BadInput, match=r"rejects\.csv:4: pair 'train/a/0001' is listed twice \(lines 2 and 4\)"):
        read_rejects(p)


def test_multiline_quoted_reason_in_file_is_refused(tmp_path):
    p = tmp_path / "rejects.csv"
    p.write_text('pair_id,reason\ntrain/a/0001,"two\nlines"\n')
    with pytest.raises(BadInput, match=r"rejects\.csv:3: reason must be one line"):
        read_rejects(p)


def test_not_utf8(tmp_path):
    p = tmp_path / "rejects.csv"
    p.write_bytes(b"pair_id,reason\ntrain/a/0001,caf\xe9\n")
    with pytest.raises(BadInput, match="not UTF-8"):
        read_rejects(p)


@pytest.mark.parametrize(
    "bad",
    ["a\nb", "a\rb", "bell\x07", "tab\there", "esc\x1b[31m", "del\x7f", "sep\u2028x", "x" * (MAX_REASON_CHARS + 1), 3],
)
def test_validate_reason_refuses(bad):
    with pytest.raises(ValueError):
        validate_reason(bad)


def test_validate_reason_accepts_and_strips():
    assert validate_reason('  two logs, one mask; "quoted" ') == 'two logs, one mask; "quoted"'
    assert validate_reason("é" * MAX_REASON_CHARS) == "é" * MAX_REASON_CHARS
    assert validate_reason("") == ""


def test_write_round_trips_sorted_quoted_and_atomic(tmp_path):
    p = tmp_path / "qa" / "rejects.csv"
    rejects = {"train/b/0005": 'said "no", twice', "train/a/0001": "too dark, blurred", "test/a/0002": "plain"}
    write_rejects(p, rejects)
    assert p.read_text() == (
        'pair_id,reason\ntest/a/0002,plain\ntrain/a/0001,"too dark, blurred"\ntrain/b/0005,"said ""no"", twice"\n'
    )
    assert read_rejects(p) == rejects
    assert os.listdir(p.parent) == ["rejects.csv"]  # no temporary file left behind
    before = p.read_bytes()
    write_rejects(p, dict(reversed(list(rejects.items()))))
    assert p.read_bytes() == before


def test_write_refuses_bad_reason_and_leaves_file_untouched(tmp_path):
    p = tmp_path / "rejects.csv"
    write_rejects(p, {"train/a/0001": "ok"})
    with pytest.raises(ValueError, match="one line"):
        write_rejects(p, {"train/a/0001": "two\nlines"})
    assert read_rejects(p) == {"train/a/0001": "ok"}
    assert sorted(os.listdir(tmp_path)) == ["rejects.csv"]


def test_format_empty_is_header_only():
    assert format_rejects({}) == "pair_id,reason\n"


def test_check_rejects_lists_unknown_ids():
    rejects = {"train/a/0001": "x", "train/z/0009": "y", "test/q/0000": "z"}
    assert check_rejects(rejects, ["train/a/0001", "train/a/0002"]) == ["test/q/0000", "train/z/0009"]
    assert check_rejects(rejects, rejects) == []


@pytest.mark.parametrize(
    "reason", ['=HYPERLINK("http://x","click")', "+1", "-3 mm off", "@SUM(A1:A2)", "'=already quoted", "''@two quotes"]
)
def test_formula_like_reason_is_neutralised_and_reads_back_unchanged(tmp_path, reason):
    """CSV injection (OWASP): no cell of rejects.csv may start a spreadsheet formula; the reader undoes the
    guard, so a reason starting with '=', '+', '-' or '@' (or quotes before one) round-trips exactly."""
    import csv

    p = tmp_path / "rejects.csv"
    rejects = {"train/a/0001": reason, "train/a/0002": "it's fine", "train/a/0003": "'quoted'"}
    write_rejects(p, rejects)
    cells = [c for row in csv.reader(p.read_text().splitlines()) for c in row]
    assert not [c for c in cells if c.startswith(("=", "+", "-", "@"))], cells
    assert "'" + reason in cells and "it's fine" in cells and "'quoted'" in cells  # one quote, only where needed
    assert read_rejects(p) == rejects


def test_hand_written_quote_guard_is_read_as_the_text_a_spreadsheet_shows(tmp_path):
    p = tmp_path / "rejects.csv"
    p.write_text("pair_id,reason\ntrain/a/0001,'=1+1\ntrain/a/0002,'plain\n")
    assert read_rejects(p) == {"train/a/0001": "=1+1", "train/a/0002": "'plain"}
