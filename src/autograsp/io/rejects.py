"""``qa/rejects.csv``: the pairs a person rejected by hand, one ``pair_id,reason`` row each.

Format (RFC 4180 CSV, UTF-8, a leading byte-order mark is accepted):

- a header row naming a ``pair_id`` column and optionally a ``reason`` column (other named columns are
  ignored); an empty file (0 bytes) or a header alone means no rejects
- one row per rejected pair; a reason that holds a comma must be quoted (``p,"too dark, blurred"``).
  A row with more fields than the header, which is what an unquoted comma gives, is an error
- blank rows are skipped; cells are stripped of surrounding white space; an empty reason reads as
  :data:`DEFAULT_REASON`
- a reason is one line of at most :data:`MAX_REASON_CHARS` characters with no control characters
  (:func:`validate_reason`)
- a pair listed twice is an error naming both lines: the two rows may disagree on the reason and
  silently picking one would hide a mistake in a hand-edited file

:func:`write_rejects` writes the same format back, sorted by pair id, quoting only where needed, through
a temporary file in the same folder and :func:`os.replace`, so a reader never sees half a file.

Spreadsheets run a cell that starts with ``=``, ``+``, ``-`` or ``@`` as a formula (CSV injection), and a
person opens this file in one. Following OWASP's advice, a cell whose text starts with one of those (after
any run of ``'``) is written with one ``'`` in front, which a spreadsheet shows as text, and the reader takes
that one ``'`` off again, so every reason reads back as it was written (:func:`escape_cell`,
:func:`unescape_cell`). Tab and carriage return, the other two OWASP triggers, are control characters and
refused in a reason anyway.
"""

from __future__ import annotations

import csv
import io
import unicodedata
from collections.abc import Iterable, Mapping
from pathlib import Path

from autograsp.io.atomic import write_text_atomic
from autograsp.io.images import BadInput

HEADER = ("pair_id", "reason")
MAX_REASON_CHARS = 200
DEFAULT_REASON = "rejected by hand"


FORMULA_START = ("=", "+", "-", "@")


def escape_cell(text: str) -> str:
    """``text`` made safe to open in a spreadsheet: a ``'`` in front when, past any leading ``'``, it starts
    with one of :data:`FORMULA_START`; else unchanged. :func:`unescape_cell` is its inverse.

    >>> escape_cell("=HYPERLINK(1)"), escape_cell("-3 mm"), escape_cell("'=x"), escape_cell("it's fine")
    ("'=HYPERLINK(1)", "'-3 mm", "''=x", "it's fine")
    """
    return "'" + text if text.lstrip("'").startswith(FORMULA_START) else text


def unescape_cell(text: str) -> str:
    """The text :func:`escape_cell` was given: one leading ``'`` removed where escape_cell adds one.

    >>> unescape_cell("'=HYPERLINK(1)"), unescape_cell("''=x"), unescape_cell("'quoted'")
    ('=HYPERLINK(1)', "'=x", "'quoted'")
    """
    return text[1:] if text.startswith("'") and text.lstrip("'").startswith(FORMULA_START) else text


def _bad_char(text: str) -> str | None:
    """The first control, format or line/paragraph-separator character of ``text``, else None."""
    for ch in text:
        if unicodedata.category(ch) in ("Cc", "Cf", "Zl", "Zp"):
            return ch
    return None


def validate_reason(text: str) -> str:
    """Check a reject reason and return it stripped of surrounding white space.

    Parameters
    ----------
    text : str
        The reason a person gave; may be empty (read back as :data:`DEFAULT_REASON`).

    Returns
    -------
    str
        ``text.strip()``.

    Raises
    ------
    ValueError
        When ``text`` is not a string, spans more than one line, holds a control character (tab, bell,
        escape, ...) or is longer than :data:`MAX_REASON_CHARS` characters after stripping.

    Examples
    --------
    >>> validate_reason("  two logs, one mask ")
    'two logs, one mask'
    >>> validate_reason("a\\nb")
    Traceback (most recent call last):
    ...
    ValueError: reason must be one line without control characters (found '\\n')
    """
    if not isinstance(text, str):
        raise ValueError(f"reason must be text, got {type(text).__name__}")
    text = text.strip()
    bad = _bad_char(text)
    if bad is not None:
        raise ValueError(f"reason must be one line without control characters (found {bad!r})")
    if len(text) > MAX_REASON_CHARS:
        raise ValueError(f"reason is {len(text)} characters long, at most {MAX_REASON_CHARS} allowed")
    return text


def validate_pair_id(pair_id: str) -> str:
    """Check a pair id (non-empty, one line, no control characters) and return it stripped.

    Raises
    ------
    ValueError
        When ``pair_id`` is not a string, is empty or holds a control character.
    """
    if not isinstance(pair_id, str):
        raise ValueError(f"pair_id must be text, got {type(pair_id).__name__}")
    pair_id = pair_id.strip()
    if not pair_id:
        raise ValueError("pair_id is empty")
    bad = _bad_char(pair_id)
    if bad is not None:
        raise ValueError(f"pair_id must be one line without control characters (found {bad!r})")
    return pair_id


def read_rejects(path) -> dict[str, str]:
    """Read ``qa/rejects.csv``.

    Parameters
    ----------
    path : str or Path
        The CSV file. A missing file, an empty file and a header alone all mean no rejects.

    Returns
    -------
    dict[str, str]
        pair id -> reason (an empty reason cell gives :data:`DEFAULT_REASON`), in file order.

    Raises
    ------
    BadInput
        Naming ``file:line`` and the reason: no ``pair_id`` column, a row with more fields than the
        header (an unquoted comma in a reason: quote it), an invalid reason or pair id, a pair listed
        twice, text that is not UTF-8 or CSV that cannot be parsed.
    """
    path = Path(path)
    if not path.is_file():
        return {}
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as e:
        raise BadInput(f"{path}: not UTF-8 text ({e.reason} at byte {e.start})") from e
    reader = csv.reader(io.StringIO(text, newline=""), strict=True)
    try:
        header = next(reader, None)
        if header is None:
            return {}
        cols = [c.strip() for c in header]
        if "pair_id" not in cols:
            raise BadInput(
                f"{path}:1: needs a header row naming a 'pair_id' column (and optionally "
                f"'reason'), got {','.join(cols)!r}"
            )
        i_id = cols.index("pair_id")
        i_reason = cols.index("reason") if "reason" in cols else None
        out: dict[str, str] = {}
        seen: dict[str, int] = {}
        for row in reader:
            line = reader.line_num
            if not any(c.strip() for c in row):
                continue
            if len(row) > len(cols):
                raise BadInput(
                    f"{path}:{line}: {len(row)} fields but the header has {len(cols)}; a reason "
                    f'holding a comma must be quoted, e.g. pair,"too dark, blurred"'
                )
            row = row + [""] * (len(cols) - len(row))
            try:
                pid = unescape_cell(validate_pair_id(row[i_id]))
                reason = unescape_cell(validate_reason(row[i_reason])) if i_reason is not None else ""
            except ValueError as e:
                raise BadInput(f"{path}:{line}: {e}") from e
            if pid in seen:
                raise BadInput(
                    f"{path}:{line}: pair {pid!r} is listed twice (lines {seen[pid]} and {line}); keep one row"
                )
            seen[pid] = line
            out[pid] = reason or DEFAULT_REASON
    except csv.Error as e:
        raise BadInput(f"{path}:{reader.line_num}: not valid CSV ({e})") from e
    return out


def format_rejects(rejects: Mapping[str, str]) -> str:
    """The CSV text :func:`write_rejects` writes: header, then rows sorted by pair id, ``\\n`` line ends,
    every cell through :func:`escape_cell` (no cell starts a spreadsheet formula).

    Raises
    ------
    ValueError
        When a pair id or a reason is invalid (:func:`validate_pair_id`, :func:`validate_reason`).
    """
    rows = sorted((validate_pair_id(p), validate_reason(r)) for p, r in rejects.items())
    buf = io.StringIO(newline="")
    w = csv.writer(buf, quoting=csv.QUOTE_MINIMAL, lineterminator="\n")
    w.writerow(HEADER)
    w.writerows((escape_cell(p), escape_cell(r)) for p, r in rows)
    return buf.getvalue()


def write_rejects(path, rejects: Mapping[str, str]) -> None:
    """Write ``qa/rejects.csv`` atomically (a temporary file in the same folder, then :func:`os.replace`).

    Parameters
    ----------
    path : str or Path
        The CSV file; its folder is created when missing.
    rejects : Mapping[str, str]
        pair id -> reason. Written sorted by pair id, so the same rejects give the same bytes.

    Raises
    ------
    ValueError
        When a pair id or a reason is invalid; nothing is written then.
    """
    write_text_atomic(path, format_rejects(rejects))


def check_rejects(rejects: Mapping[str, str], known_pair_ids: Iterable[str]) -> list[str]:
    """The pair ids of ``rejects`` that are not in ``known_pair_ids``, sorted, for the caller to log.

    Examples
    --------
    >>> check_rejects({"train/a/0001": "x", "train/a/0009": "y"}, ["train/a/0001"])
    ['train/a/0009']
    """
    known = set(known_pair_ids)
    return sorted(p for p in rejects if p not in known)
