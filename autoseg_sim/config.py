"""Configuration tables: frozen dataclasses filled from TOML tables with checked values.

Every table of the run configuration (``[plan]``, ``[spray]``, ...) is a
frozen dataclass deriving from ``ConfigTable``, its options fields with
documented defaults, in the manner of geometry-central's option structs.
A field's metadata says what it may hold and what it means:

``min``/``max``        inclusive numeric bounds; ``gt``/``lt`` exclusive ones
``choices``            allowed values (for strings)
``unit``               the unit of the value (``"m"``, ``"1/m"``, ``"um"``, ...)
``doc``                one sentence: what the option means, where its default comes from
``computed``           for a ``None`` default: how the value is computed when not given

``ConfigTable.__post_init__`` checks every field (type, finiteness, range,
choices), also for objects built directly in Python; ``from_mapping`` fills
one from a plain mapping (a TOML table), refusing unknown keys with the
nearest valid name.  Every message is one line naming the table, the key,
the value and what is allowed.

Example
-------
>>> from dataclasses import dataclass, field
>>> @dataclass(frozen=True)
... class Opts(ConfigTable):
...     section = "plan"
...     spacing_m: float = field(default=0.1, metadata={"gt": 0.0, "max": 5.0, "unit": "m",
...                                                    "doc": "distance between passes"})
>>> Opts.from_mapping({"spacing_m": 0.2}).spacing_m
0.2
>>> Opts.from_mapping({"spacing_m": -1})
Traceback (most recent call last):
...
autoseg_sim.errors.InputError: config [plan] spacing_m = -1: out of range; allowed: a number in (0, 5] m
>>> Opts.from_mapping({"spacng_m": 1})
Traceback (most recent call last):
...
autoseg_sim.errors.InputError: config [plan]: unknown key 'spacng_m' (did you mean 'spacing_m'?)
"""
from __future__ import annotations

import dataclasses
import difflib
import math
import os
import tomllib
import types
import typing
from pathlib import Path
from typing import Any, ClassVar, Iterable, Mapping, TypeVar

from .errors import InputError

T = TypeVar("T")


def read_toml(path: str | os.PathLike) -> dict[str, Any]:
    """Read a TOML file, turning syntax errors and missing files into ``InputError``."""
    path = Path(path)
    try:
        with path.open("rb") as f:
            return tomllib.load(f)
    except FileNotFoundError:
        raise InputError(f"config file not found: {path}") from None
    except IsADirectoryError:
        raise InputError(f"config file {path} is a folder, not a TOML file") from None
    except UnicodeDecodeError:
        raise InputError(f"config file {path} is not valid TOML: not UTF-8 text") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"config file {path} is not valid TOML: {exc}") from None
    except OSError as exc:
        raise InputError(f"cannot read config file {path}: {exc.strerror or exc}") from None


def nearest(name: str, candidates: Iterable[str]) -> str | None:
    """The candidate closest to ``name``: the shortest one that starts with it (``flow`` ->
    ``flow_rate_cm3_min``), else the most similar (difflib ratio >= 0.6), else None."""
    cands = list(candidates)
    key = str(name).lower()
    prefixed = sorted((c for c in cands if key and c.lower().startswith(key)), key=len)
    if prefixed:
        return prefixed[0]
    got = difflib.get_close_matches(key, cands, n=1, cutoff=0.6)
    return got[0] if got else None


def unknown_message(prefix: str, kind: str, name: str, candidates: Iterable[str], wrap=lambda s: f"'{s}'") -> str:
    """``"<prefix>: unknown <kind> 'x' (did you mean 'y'?)"``, or listing the valid names."""
    cands = sorted(candidates)
    near = nearest(name, cands)
    hint = f"did you mean {wrap(near)}?" if near else f"known: {', '.join(cands)}"
    return f"{prefix}: unknown {kind} {wrap(name)} ({hint})"


# ------------------------------------------------------------------ what is allowed
def _num(v: float) -> str:
    return f"{v:g}"


def range_text(md: Mapping[str, Any]) -> str:
    """The numeric range of a field's metadata as text: ``"in (0, 5]"``, ``">= 1"``, or ``""``."""
    lo = ("(", md["gt"]) if "gt" in md else ("[", md["min"]) if "min" in md else None
    hi = (")", md["lt"]) if "lt" in md else ("]", md["max"]) if "max" in md else None
    if lo and hi:
        return f"in {lo[0]}{_num(lo[1])}, {_num(hi[1])}{hi[0]}"
    if lo:
        return f"{'>' if lo[0] == '(' else '>='} {_num(lo[1])}"
    if hi:
        return f"{'<' if hi[0] == ')' else '<='} {_num(hi[1])}"
    return ""


def _plain_type(tp: Any) -> Any:
    """``float | None`` -> ``float``."""
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        return args[0] if len(args) == 1 else tp
    return tp


def allowed_text(tp: Any, md: Mapping[str, Any]) -> str:
    """What a field accepts, in words (for error messages and the reference)."""
    tp = _plain_type(tp)
    unit = f" {md['unit']}" if md.get("unit") else ""
    if "choices" in md:
        return "one of " + ", ".join(repr(c) if isinstance(c, str) else str(c) for c in md["choices"])
    if tp is bool:
        return "true or false"
    if tp is float or tp is int:
        r = range_text(md)
        return ("a number" if tp is float else "an integer") + (f" {r}" if r else "") + unit
    if tp is str:
        return "a string"
    origin = typing.get_origin(tp)
    if origin in (tuple, list):
        args = typing.get_args(tp)
        inner = args[0] if args else Any
        r = range_text(md)
        what = "numbers" if inner in (float, int) else "strings" if inner is str else "values"
        return f"a list of {what}" + (f", each {r}" if r else "") + unit
    return getattr(tp, "__name__", str(tp))


# ------------------------------------------------------------------ checking
class _Bad(Exception):
    """A value of the wrong type (internal: becomes an InputError naming the field)."""


def _coerce(value: Any, tp: Any) -> Any:
    """``value`` as type ``tp`` (ints accepted for floats, integral floats for ints), or ``_Bad``."""
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if tp is Any:
        return value
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        for a in args:
            if a is type(None):
                continue
            try:
                return _coerce(value, a)
            except _Bad:
                continue
        raise _Bad
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise _Bad
        return float(value)
    if tp is int:
        if isinstance(value, bool):
            raise _Bad
        if isinstance(value, int):
            return int(value)
        if isinstance(value, float) and value.is_integer():
            return int(value)
        raise _Bad
    if tp is bool:
        if not isinstance(value, bool):
            raise _Bad
        return value
    if tp is str:
        if not isinstance(value, str):
            raise _Bad
        return value
    if origin in (tuple, list):
        if not isinstance(value, (list, tuple)):
            raise _Bad
        inner = args[0] if args else Any
        out = [_coerce(v, inner) for v in value]
        return tuple(out) if origin is tuple else out
    return value


def _problem(v: Any, md: Mapping[str, Any]) -> str | None:
    """Why a (well-typed) value is not allowed by the metadata, or None."""
    values = v if isinstance(v, (list, tuple)) else [v]
    for x in values:
        if isinstance(x, (int, float)) and not isinstance(x, bool):
            if not math.isfinite(x):
                return "not a finite number"
            if ("min" in md and x < md["min"]) or ("max" in md and x > md["max"]) or \
                    ("gt" in md and not x > md["gt"]) or ("lt" in md and not x < md["lt"]):
                return "out of range"
    if "choices" in md and v not in md["choices"]:
        return "not a valid choice"
    return None


def check_field(section: str, f: dataclasses.Field, tp: Any, value: Any) -> Any:
    """``value`` checked (and coerced) for field ``f`` of table ``section``; ``InputError`` naming
    the table, key, value and what is allowed otherwise.  ``None`` passes for optional fields."""
    where = f"config [{section}] {f.name} = {value!r}"
    try:
        v = _coerce(value, tp)
    except _Bad:
        raise InputError(f"{where}: wrong type; allowed: {allowed_text(tp, f.metadata)}") from None
    if v is None:
        return v
    why = _problem(v, f.metadata)
    if why:
        raise InputError(f"{where}: {why}; allowed: {allowed_text(tp, f.metadata)}")
    return v


def check_value(where: str, v: Any, md: Mapping[str, Any]) -> None:
    """Check one value against a field's metadata (for values outside a config table)."""
    why = _problem(v, md)
    if why:
        tp = float if isinstance(v, (int, float)) and not isinstance(v, bool) else type(v)
        raise InputError(f"{where}: {why}; allowed: {allowed_text(tp, md)}")


def validate_fields(obj: Any, section: str) -> None:
    """Check (and coerce in place) every field of a config dataclass instance against its type
    and metadata.  ``None`` values of optional fields ("computed" defaults) pass."""
    hints = typing.get_type_hints(type(obj))
    for f in dataclasses.fields(obj):
        if not f.init:
            continue
        v = check_field(section, f, hints.get(f.name, Any), getattr(obj, f.name))
        object.__setattr__(obj, f.name, v)


class ConfigTable:
    """Base of the frozen config dataclasses of the run configuration's tables.

    Subclasses set the class attribute ``section`` (the table name) and may
    override ``check`` for rules across fields.  Every field is checked in
    ``__post_init__``, so an object built in Python is as safe as one read
    from a file.
    """

    section: ClassVar[str] = ""

    def __post_init__(self) -> None:
        validate_fields(self, self.section)
        self.check()

    def check(self) -> None:
        """Rules across fields (``InputError`` when broken); none by default."""

    @classmethod
    def from_mapping(cls: type[T], table: Mapping[str, Any] | None) -> T:
        """From a TOML table (unknown keys and bad values raise ``InputError``)."""
        return from_mapping(cls, table, section=cls.section)

    def to_dict(self) -> dict[str, Any]:
        return to_mapping(self)


def config_fields(cls: type) -> list[dataclasses.Field]:
    """The user-facing fields of a config dataclass, in definition order."""
    return [f for f in dataclasses.fields(cls) if f.init and not f.name.startswith("_")]


def from_mapping(cls: type[T], values: Mapping[str, Any] | None, section: str = "") -> T:
    """Build the frozen config dataclass ``cls`` from ``values``, checking every field.

    Unknown keys (with the nearest valid name), wrong types and out-of-range
    values raise ``InputError`` naming the table, the key, the value and
    what is allowed.
    """
    if values is not None and not isinstance(values, Mapping):
        raise InputError(f"config [{section}] must be a table, got {type(values).__name__}")
    values = dict(values or {})
    section = section or getattr(cls, "section", "")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in config_fields(cls)}
    prefix = f"config [{section}]" if section else "config"
    for name in values:
        if name not in fields:
            raise InputError(unknown_message(prefix, "key", name, fields))
    kwargs = {name: check_field(section, fields[name], hints[name], value) for name, value in values.items()}
    obj = cls(**kwargs)
    check = getattr(obj, "validate", None)
    if callable(check) and not isinstance(obj, ConfigTable):
        check()
    return obj


def to_mapping(obj: Any) -> dict[str, Any]:
    """The plain-dict form of a config dataclass (for writing into JSON reports)."""
    return dataclasses.asdict(obj)
