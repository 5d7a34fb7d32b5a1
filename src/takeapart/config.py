"""Typed configuration from TOML tables: one frozen dataclass per concern, validated on load.

A section of a task file (``[scene]``, ``[learning]``, ``[explorer]`` ...) is turned into its dataclass by
:func:`dataclass_from_table`, which refuses unknown keys and values of the wrong type with a
:class:`~takeapart.errors.ConfigError` that names the file, the table and the key, and lists what was
expected. A float field refuses NaN and the infinities (TOML writes them ``nan`` and ``inf``), so no
range check has to remember them. Range checks live with the dataclass (its ``__post_init__`` raises
``ValueError`` naming the field); their message is prefixed with the file and table here.

A field whose metadata holds ``relative_path=True`` is a file name, resolved relative to the task file's
folder, unless it is one of the names in its metadata's ``names`` (such as ``"paper"``), which are left for
the owner of the field to interpret.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from takeapart.errors import ConfigError

MAX_SEED = 2**64 - 1
"""Largest seed taken (the command's ``--seed``, a task's ``seed``, a scene's ``noise_seed``): enough entropy
for numpy's ``SeedSequence``, and a number every file the run writes can hold and read back."""

T = TypeVar("T")


class _NotFinite(Exception):
    """A float field was given NaN or an infinity (not a TypeError: a union must not try its next arm)."""


class _TooLarge(Exception):
    """An integer beyond ±MAX_SEED: no count, seed or size of this project is that large, and a file the
    run writes must be able to hold it (a float field: beyond the floats is :class:`_NotFinite`)."""


def _as_written(value: Any) -> str:
    """A value as a task file spells it: ``true``/``false``, not Python's ``True``/``False``."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_as_written(v) for v in value) + "]"
    return repr(value)


def is_utf8_text(value: str) -> bool:
    """Whether ``value`` can be written as UTF-8: a file name of other bytes reads as lone surrogates
    (``\udcff``), as does JSON's ``"\ud800"``, and no output takes them."""
    try:
        value.encode("utf-8")
    except UnicodeEncodeError:
        return False
    return True


def shortened(value: Any) -> str:
    """A value as a task file spells it (``true``, not ``True``) for a message; a number of hundreds of
    digits cut to its first ones and its length."""
    text = _as_written(value)
    if len(text) <= 40:
        return text
    unit = "digits" if isinstance(value, int) else "characters"
    return f"{text[:12]}... ({len(text)} {unit})"


def _type_name(tp: Any) -> str:
    if tp is float:
        return "a number"
    if tp is int:
        return "an integer"
    if tp is bool:
        return "true or false"
    if tp is str:
        return "a string"
    origin = typing.get_origin(tp)
    if origin is tuple:
        args = typing.get_args(tp)
        if not args:
            return "a list"
        items = f"{_type_name(args[0]).split(' ', 1)[-1]}s"
        if len(args) == 2 and args[1] is Ellipsis:
            return f"a list of {items}"
        if all(a == args[0] for a in args):
            return f"a list of {len(args)} {items}"
        return f"a list of {len(args)} values: " + ", ".join(_type_name(a) for a in args)
    if origin is typing.Literal:
        return "one of " + ", ".join(repr(a) for a in typing.get_args(tp))
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_type_name(a) for a in typing.get_args(tp) if a is not type(None))
    return getattr(tp, "__name__", str(tp))


def _coerce(value: Any, tp: Any) -> Any:
    """``value`` as type ``tp``; raises TypeError when it is not of that type."""
    if tp is Any:
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise TypeError
        try:
            number = float(value)
        except OverflowError:  # an integer beyond the floats (JSON has no bound)
            raise _NotFinite from None
        if not math.isfinite(number):
            raise _NotFinite
        return number
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise TypeError
        if abs(value) > MAX_SEED:
            raise _TooLarge
        return value
    if tp is bool or tp is str:
        if not isinstance(value, tp):
            raise TypeError
        return value
    origin = typing.get_origin(tp)
    if origin is typing.Literal:
        if value not in typing.get_args(tp):
            raise TypeError
        return value
    if origin is tuple:
        if not isinstance(value, list | tuple):
            raise TypeError
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(v, args[0]) for v in value)
        if len(args) != len(value):
            raise TypeError
        return tuple(_coerce(v, a) for v, a in zip(value, args, strict=True))
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in typing.get_args(tp):
            return None  # not writable in TOML, but in the JSON of a skill file
        for arg in typing.get_args(tp):
            if arg is type(None):
                continue
            try:
                return _coerce(value, arg)
            except TypeError:
                continue
        raise TypeError
    raise TypeError


_HINTS: dict[type, dict[str, Any]] = {}
"""The resolved field types of each dataclass :func:`check_field_types` has seen."""


def _hints(cls: type) -> dict[str, Any]:
    if cls not in _HINTS:
        _HINTS[cls] = typing.get_type_hints(cls)
    return _HINTS[cls]


def check_field_types(instance: Any) -> None:
    """Hold a configuration dataclass made in Python to the types a task file's values are coerced to
    (call it first in ``__post_init__``): a string for a number, a bool or 2.5 for a count, a scalar
    for a list, are refused as ``ValueError("name = value: expected ...")``, not met later as a
    TypeError deep inside a range check or a scene builder. A numpy scalar or a 1-D array is taken as
    the Python number or tuple it holds (and stored so). Values of the right type are left to the
    dataclass's own range checks (NaN, the infinities, the bounds), whose messages say more."""
    plain_fields(instance)
    hints = _hints(type(instance))
    for f in dataclasses.fields(instance):
        value, tp = getattr(instance, f.name), hints[f.name]
        try:
            _coerce(value, tp)
        except TypeError:
            raise ValueError(f"{f.name} = {shortened(value)}: expected {_type_name(tp)}") from None
        except (_NotFinite, _TooLarge):
            continue


def plain_fields(instance: Any) -> None:
    """Store every numpy scalar field of the (frozen) dataclass ``instance`` as the Python number or
    bool it holds, and every 1-D array field as a tuple of them: what a file would hold, and what the
    type checks of a task file's values take."""
    for f in dataclasses.fields(instance):
        value = getattr(instance, f.name)
        plain = _from_numpy(value)
        if plain is not value:
            object.__setattr__(instance, f.name, plain)


def _from_numpy(value: Any) -> Any:
    """A numpy scalar as its Python number (or bool), a 1-D array as a tuple of them; else ``value``."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray) and value.ndim == 1:
        return tuple(value.tolist())
    return value


def dataclass_from_table(cls: type[T], table: Mapping[str, Any], *, source: str | Path, section: str) -> T:
    """Build the frozen dataclass ``cls`` from a TOML table, validating keys, types and ranges.

    Args:
        cls: a dataclass whose fields all have defaults; its ``__post_init__`` checks ranges.
        table: the parsed TOML table (missing keys take the defaults).
        source: the file the table came from, for messages and relative paths.
        section: the table's name, for messages (``"scene"``, ``"explorer"``, ...).
    """
    return _build(cls, table, where=f"{source}: [{section}]", kind="a table", folder=Path(source).parent)


def dataclass_from_mapping(cls: type[T], mapping: Mapping[str, Any], *, where: str) -> T:
    """Build the frozen dataclass ``cls`` from plain data (an entry of a JSON file), validating keys,
    types and ranges as :func:`dataclass_from_table` does; every message begins with ``where`` (such as
    ``"entry 'explorer':"``; the caller adds the file). Relative paths are kept as they are."""
    return _build(cls, mapping, where=where, kind="a mapping", folder=None)


def _build(cls: type[T], table: Mapping[str, Any], *, where: str, kind: str, folder: Path | None) -> T:
    if not isinstance(table, Mapping):
        raise ConfigError(f"{where} must be {kind}, got {type(table).__name__}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}  # type: ignore[arg-type]
    unknown = sorted(str(k) for k in set(table) - set(fields))
    if unknown:
        raise ConfigError(
            f"{where} unknown key {shortened(unknown[0])}; expected one of: {', '.join(sorted(fields))}"
        )
    kwargs: dict[str, Any] = {}
    for key, value in table.items():
        tp = hints[key]
        try:
            value = _coerce(value, tp)
        except TypeError:
            raise ConfigError(f"{where} {key} = {shortened(value)}: expected {_type_name(tp)}") from None
        except _NotFinite:
            finite = "finite numbers" if isinstance(value, list | tuple) else "a finite number"
            raise ConfigError(f"{where} {key} = {shortened(value)}: expected {finite}") from None
        except _TooLarge:
            raise ConfigError(
                f"{where} {key} = {shortened(value)}: expected an integer within ±(2**64 - 1)"
            ) from None
        meta = fields[key].metadata
        if isinstance(value, str) and "\x00" in value:
            raise ConfigError(f"{where} {key} = {value!r}: expected text without a NUL character")
        is_path = isinstance(value, str) and value != "" and value not in meta.get("names", ())
        if folder is not None and meta.get("relative_path") and is_path:
            value = str((folder / value).resolve())
        kwargs[key] = value
    try:
        return cls(**kwargs)
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"{where} {exc}") from None
