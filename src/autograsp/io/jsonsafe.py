"""JSON from users' files (camera.json, Label Studio exports) with limits, every failure a BadInput.

:func:`loads` refuses what :func:`json.loads` would turn into a traceback or a long stall: text larger than
:data:`MAX_JSON_BYTES`, nesting deeper than :data:`MAX_JSON_DEPTH` (Python's parser recurses once per
level: 100,000 levels is a ``RecursionError``), and integers of more than 4,300 digits (Python's
``int`` conversion limit, a ``ValueError``). The message names the file and the limit.
"""

from __future__ import annotations

import json

from autograsp.io.errors import BadInput

#: bytes of JSON text read at most: a Label Studio export of 100,000 tasks with 10 boxes each is ~150 MB
MAX_JSON_BYTES = 256 * 2**20
#: nesting levels at most: camera.json is 3 deep (T_world_camera rows), a Label Studio task 6; 64 leaves
#: room for tools' extra fields and stays far below Python's recursion limit (1,000)
MAX_JSON_DEPTH = 64


def _depth(value) -> int:
    """Nesting depth of a parsed JSON value (a scalar: 0), without recursion."""
    deepest, stack = 0, [(value, 0)]
    while stack:
        v, d = stack.pop()
        if isinstance(v, (list, dict)):
            d += 1
            if d > MAX_JSON_DEPTH:
                return d
            deepest = max(deepest, d)
            stack.extend((c, d) for c in (v.values() if isinstance(v, dict) else v))
    return deepest


def check_size(path) -> None:
    """Refuse a file larger than :data:`MAX_JSON_BYTES` before it is read into memory (BadInput naming it)."""
    import os

    n = os.stat(path).st_size
    if n > MAX_JSON_BYTES:
        raise BadInput(f"{path}: {n} bytes, more than the {MAX_JSON_BYTES} a JSON file may have here")


def loads(text: str, where) -> object:
    """Parse JSON ``text`` read from ``where`` (a file name for messages).

    Raises
    ------
    BadInput
        ``<where>: not JSON (<why> at line L column C)``, or naming the size, depth or digit limit exceeded.
    """
    if len(text) > MAX_JSON_BYTES:
        raise BadInput(f"{where}: JSON text of {len(text)} characters, more than the {MAX_JSON_BYTES} read")
    try:
        value = json.loads(text)
    except json.JSONDecodeError as e:
        raise BadInput(f"{where}: not JSON ({e.msg} at line {e.lineno} column {e.colno})") from e
    except RecursionError as e:
        raise BadInput(f"{where}: JSON nested deeper than {MAX_JSON_DEPTH} levels") from e
    except ValueError as e:  # int() of more than sys.get_int_max_str_digits() (4,300) digits
        raise BadInput(f"{where}: a JSON number too long to read ({str(e).split(';')[0]})") from e
    if _depth(value) > MAX_JSON_DEPTH:
        raise BadInput(f"{where}: JSON nested deeper than {MAX_JSON_DEPTH} levels")
    return value
