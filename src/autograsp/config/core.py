"""The params checker: a YAML mapping -> a frozen params dataclass, every key checked, errors naming the key.

:class:`Block` gives each block of ``params.yaml`` (``autograsp.config.sim``, ``.label``, ...) its
``from_dict`` / ``to_dict`` / ``replace``. ``from_dict`` refuses an unknown key, a missing key, a value of the
wrong type and an enum value outside its ``Literal``; a block's ``validate()`` (called after construction,
and by ``GripperParams.__post_init__``) refuses values its type allows but its meaning does not. Every
refusal is a :class:`ParamsError` whose message starts with the full key path
(``trials.gripper.force_n: must be positive``).

Why a hand-written checker and not pydantic v2 (which DVC installs): weighed for issue 17, kept this one.

* The rules are not pydantic's defaults. ``params.yaml`` must list every key although every field has a
  default (the defaults are the library's, for calls without params; a key left out of ``params.yaml``
  would silently take it), so "missing" must be an error; pydantic treats a defaulted field as optional and
  needs a before-validator per block to refuse that. YAML gives lists where the fields are tuples, ints where
  they are floats, and must not turn ``1`` into ``true`` or ``"5"`` into 5: pydantic's lax mode coerces
  the last two, its strict mode refuses the first two, so it needs per-field strictness overrides.
* The blocks are plain frozen dataclasses used everywhere as such (``dataclasses.replace``,
  ``dataclasses.fields``, ``typing.get_type_hints`` in tests/test_doctests.py's params table, pickling to
  the worker processes). pydantic would either change their kind (``pydantic.dataclasses``, which also
  validates on every construction) or sit beside them as a ``TypeAdapter`` whose error locations
  (``('trials', 'gripper', 'force_n')``) and texts still have to be re-worded into this module's
  one-line ``key: reason`` messages, and whose ``validate()`` hooks become model validators.
* It is not a declared dependency: it arrives through DVC (gto) and typer, at whatever version they
  pin, and the library would then need it for a 150-line job.

Measured (pydantic 2.14, ``TypeAdapter(Params)`` over these very dataclasses): in lax mode a
``params.yaml`` with ``augment.with_depth: 1``, ``refine.open_px: "5"``, ``diff.min_m`` left out or an
unknown ``qa.max_area_shar`` all pass; in strict mode the unchanged file is refused (a mapping is not a
``Params`` instance). So the checker below stays: about 150 lines, no dependency, the exact messages the
tests pin. Worth revisiting if params grow constraints a schema language expresses better (ranges on many
fields, a JSON schema for an editor).

Conventions for ``validate()``: raise ``ValueError("key: reason")`` or ``ValueError("key_a, key_b:
reason")`` naming fields of the block, and the block's path is put before each key
(``trials.gripper.key_a, trials.gripper.key_b: reason``); any other message gets the block path as a
prefix (``trials: reason``).
"""

from __future__ import annotations

import dataclasses
import re
import types
import typing
from typing import Any, Literal


class ParamsError(ValueError):
    """A params block that does not match its dataclass (the message names the key)."""


def _check(tp, value, key: str):
    """Convert/validate ``value`` against the annotation ``tp``; raise ParamsError naming ``key``."""
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        if isinstance(value, tp):
            return value
        if not isinstance(value, dict):
            raise ParamsError(f"{key}: expected a mapping, got {value!r}")
        return from_dict(tp, value, key)
    if origin is Literal:
        choices = typing.get_args(tp)
        if isinstance(value, bool) and ("on" if value else "off") in choices:
            value = "on" if value else "off"  # YAML 1.1 (PyYAML) reads an unquoted off / on as a boolean
        if value not in choices:
            raise ParamsError(f"{key}: {value!r} is not one of {', '.join(map(repr, choices))}")
        return value
    if origin in (typing.Union, types.UnionType):
        return _check_union(tp, value, key)
    if origin is tuple:
        return _check_tuple(tp, value, key)
    if origin is dict:
        if not isinstance(value, dict):
            raise ParamsError(f"{key}: expected a mapping, got {value!r}")
        return dict(value)
    return _check_scalar(tp, value, key)


def _check_union(tp, value, key: str):
    args = typing.get_args(tp)
    if value is None and type(None) in args:
        return None
    for a in args:
        if a is type(None):
            continue
        try:
            return _check(a, value, key)
        except ParamsError:
            pass
    raise ParamsError(f"{key}: {value!r} does not match {tp}")


def _check_tuple(tp, value, key: str):
    args = typing.get_args(tp)
    if not isinstance(value, (list, tuple)):
        raise ParamsError(f"{key}: expected a list, got {value!r}")
    if len(args) == 2 and args[1] is Ellipsis:
        return tuple(_check(args[0], v, f"{key}[{i}]") for i, v in enumerate(value))
    if len(value) != len(args):
        raise ParamsError(f"{key}: expected {len(args)} values, got {len(value)}")
    return tuple(_check(a, v, f"{key}[{i}]") for i, (a, v) in enumerate(zip(args, value)))


def _check_scalar(tp, value, key: str):
    """bool, int, float, str, Any: no coercion but int -> float (YAML writes ``1`` for ``1.0``)."""
    if tp is bool:
        if not isinstance(value, bool):
            raise ParamsError(f"{key}: expected true or false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParamsError(f"{key}: expected an integer, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParamsError(f"{key}: expected a number, got {value!r}")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise ParamsError(f"{key}: expected a string, got {value!r}")
        return value
    if tp is Any:
        return value
    raise TypeError(f"{key}: unsupported annotation {tp}")


def qualify(cls, prefix: str, message: str) -> str:
    """A block's ``validate()`` message with the block path ``prefix`` before the keys it names.

    >>> from autograsp.config.trials import GripperParams
    >>> qualify(GripperParams, "trials.gripper", "force_n, lift_m: must be positive")
    'trials.gripper.force_n, trials.gripper.lift_m: must be positive'
    >>> qualify(GripperParams, "trials.gripper", "the fingers do not fit")
    'trials.gripper: the fingers do not fit'
    """
    names = {f.name for f in dataclasses.fields(cls)}
    m = re.match(r"^([\w, ]+): (.*)$", message, re.S)
    keys = [k.strip() for k in m.group(1).split(",")] if m else []
    if prefix and keys and all(k in names for k in keys):
        return f"{', '.join(f'{prefix}.{k}' for k in keys)}: {m.group(2)}"
    return f"{prefix}: {message}" if prefix else message


def from_dict(cls, d: dict, prefix: str = ""):
    """``cls(**d)`` with every key of ``d`` checked against ``cls``'s annotations (ParamsError names the key)."""
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(d) - set(names))
    if unknown:
        raise ParamsError(f"{prefix + '.' if prefix else ''}{unknown[0]}: unknown key (known: {', '.join(names)})")
    kw = {}
    for f in dataclasses.fields(cls):
        key = f"{prefix}.{f.name}" if prefix else f.name
        if f.name not in d:
            raise ParamsError(f"{key}: missing")
        kw[f.name] = _check(hints[f.name], d[f.name], key)
    try:  # a __post_init__ may validate too: its ValueError gets the key path like validate()'s
        obj = cls(**kw)
        validate = getattr(obj, "validate", None)
        if validate is not None:
            validate()
    except ParamsError:
        raise
    except ValueError as e:
        raise ParamsError(qualify(cls, prefix, str(e))) from e
    return obj


def to_dict(obj) -> dict:
    """A params dataclass -> plain dict (tuples as lists), the shape of params.yaml."""

    def conv(v):
        if dataclasses.is_dataclass(v):
            return {f.name: conv(getattr(v, f.name)) for f in dataclasses.fields(v)}
        if isinstance(v, (tuple, list)):
            return [conv(x) for x in v]
        if isinstance(v, dict):
            return {k: conv(x) for k, x in v.items()}
        return v

    return conv(obj)


class Block:
    """Mixin of every params block: ``from_dict`` that rejects unknown keys and bad values, ``to_dict``,
    ``replace``. ``BLOCK`` (a class attribute) is the block's path in params.yaml, for the messages."""

    @classmethod
    def from_dict(cls, d: dict, prefix: str = ""):
        return from_dict(cls, d, prefix or getattr(cls, "BLOCK", ""))

    def to_dict(self) -> dict:
        return to_dict(self)

    def replace(self, **kw):
        return dataclasses.replace(self, **kw)
