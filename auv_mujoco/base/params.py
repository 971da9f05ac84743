"""Frozen parameter dataclasses with declared ranges, loaded from TOML tables.

A parameter is declared with :func:`param`: a default, a type, an allowed
range and a one-line doc (with its source: a paper table, a NOTES.md entry or
the reason for a default).  :func:`from_table` builds the frozen dataclass
from a TOML table, checking every field's type and range and rejecting
unknown keys with the nearest valid name.  Cross-field conditions live in a
``check(self, prefix)`` method, called after construction.

A field declared with :func:`table` is a nested table (``[controller.guidance]``)
of its own frozen dataclass, validated the same way under its dotted prefix.
A dataclass may map keys that moved into such a table to their new place
(``MOVED``): an old flat key is then refused with a message naming it.
:func:`with_defaults` derives a dataclass that only changes defaults (a
component's version: the same keys, another default set).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Mapping
from typing import Any

from .errors import ScenarioError

_MISSING = dataclasses.MISSING


def param(
    default=_MISSING,
    *,
    kind: str = "float",
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    choices: tuple[str, ...] | None = None,
    length: int | None = None,
    finite: bool | None = None,
    doc: str = "",
):
    """Declare one parameter.

    ``kind`` is ``"float"``, ``"int"``, ``"bool"``, ``"str"``, ``"floats"``
    (a list of floats, of ``length`` if given) or ``"any"`` (validated by the
    owning dataclass).  The bounds apply to every element of a list.
    ``finite``: whether +-inf is refused; by default it is, unless the
    default itself holds an infinity (``inf`` then means "no limit").
    """
    if finite is None:
        values = default if isinstance(default, (list, tuple)) else [default]
        finite = not any(isinstance(v, float) and math.isinf(v) for v in values)
    meta = dict(kind=kind, gt=gt, ge=ge, lt=lt, le=le, choices=choices, length=length, finite=finite, doc=doc)
    if isinstance(default, list):
        value = tuple(default)
        return dataclasses.field(default_factory=lambda: value, metadata=meta)
    if default is _MISSING:
        return dataclasses.field(metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def table(cls, *, doc: str = ""):
    """Declare a nested table of parameters, the frozen dataclass ``cls`` (its defaults when absent)."""
    meta = dict(kind="table", cls=cls, gt=None, ge=None, lt=None, le=None, choices=None, length=None, doc=doc)
    return dataclasses.field(default_factory=cls, metadata=meta)


def with_defaults(cls, name: str, defaults: Mapping[str, Any], doc: str | None = None):
    """A frozen subclass of ``cls`` named ``name`` with other defaults, validated like a table.

    ``defaults`` maps field names to values; a nested table's entry is the
    dataclass (made by this function) whose defaults it takes.  Every key,
    range and check stays the base's.
    """
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    reject_unknown(dict(defaults), fields, name)
    new = []
    for key, value in defaults.items():
        f = fields[key]
        meta = dict(f.metadata)
        if meta.get("kind") == "table":
            if not (isinstance(value, type) and issubclass(value, meta["cls"])):
                raise TypeError(f"{name}.{key}: a subclass of {meta['cls'].__name__}")
            meta["cls"] = value
            new.append((key, f.type, dataclasses.field(default_factory=value, metadata=meta)))
        else:
            value = coerce(f"{name}.{key}", value, meta)
            new.append((key, f.type, dataclasses.field(default=value, metadata=meta)))
    derived = dataclasses.make_dataclass(name, new, bases=(cls,), frozen=True)
    derived.__module__ = cls.__module__
    derived.__doc__ = doc or cls.__doc__
    return derived


def describe_range(meta: Mapping[str, Any]) -> str:
    if meta["kind"] == "table":
        return "a table"
    if meta["choices"]:
        return "one of " + ", ".join(repr(c) for c in meta["choices"])
    parts = []
    kind = meta["kind"]

    def num(v) -> str:  # an integer bound in full (2^63 - 1, not 9.22337e+18)
        return str(v) if kind == "int" and isinstance(v, int) else "%g" % v

    lo = (
        f"> {num(meta['gt'])}" if meta["gt"] is not None else f"≥ {num(meta['ge'])}" if meta["ge"] is not None else None
    )
    hi = (
        f"< {num(meta['lt'])}" if meta["lt"] is not None else f"≤ {num(meta['le'])}" if meta["le"] is not None else None
    )
    noun = {
        "float": "a number",
        "int": "an integer",
        "bool": "true or false",
        "str": "a string",
        "floats": "a list of numbers",
        "any": "a value",
    }[kind]
    if meta["length"]:
        noun = f"a list of {meta['length']} numbers"
    parts.append(noun)
    if lo and hi:
        parts.append(f"each {lo} and {hi}" if kind == "floats" else f"{lo} and {hi}")
    elif lo or hi:
        parts.append(("each " if kind == "floats" else "") + str(lo or hi))
    return ", ".join(parts) if len(parts) == 1 else f"{parts[0]} {parts[1]}"


def _check_number(name: str, x, meta: Mapping[str, Any], source, shown=None):
    shown = x if shown is None else shown
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise ScenarioError(name, shown, describe_range(meta), source)
    exact = x  # the bounds compare an integer exactly (2^63 - 1 is no float)
    x = float(x)
    if math.isnan(x):
        raise ScenarioError(name, shown, describe_range(meta), source)
    # inf passes every one-sided bound; a mass, gain or time of inf is never meant
    if math.isinf(x) and meta.get("finite", True):
        allowed = (
            describe_range(meta).replace("a number", "a finite number", 1).replace(" numbers", " finite numbers", 1)
        )
        raise ScenarioError(name, shown, allowed, source)
    v = exact if isinstance(exact, int) else x
    bad = (
        (meta["gt"] is not None and not v > meta["gt"])
        or (meta["ge"] is not None and not v >= meta["ge"])
        or (meta["lt"] is not None and not v < meta["lt"])
        or (meta["le"] is not None and not v <= meta["le"])
    )
    if bad:
        raise ScenarioError(name, shown, describe_range(meta), source)
    return x


def coerce(name: str, value, meta: Mapping[str, Any], source=None):
    kind = meta["kind"]
    if kind == "any":
        return value
    if kind == "bool":
        if not isinstance(value, bool):
            raise ScenarioError(name, value, "true or false", source)
        return value
    if kind == "str":
        if not isinstance(value, str) or (meta["choices"] and value not in meta["choices"]):
            raise ScenarioError(name, value, describe_range(meta) if meta["choices"] else "a string", source)
        return value
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ScenarioError(name, value, describe_range(meta), source)
        _check_number(name, value, meta, source)
        return value
    if kind == "float":
        return _check_number(name, value, meta, source)
    if kind == "floats":
        if isinstance(value, (int, float)) and not isinstance(value, bool) and meta["length"]:
            value = [value] * meta["length"]  # a scalar sets every channel
        if not isinstance(value, (list, tuple)) or (meta["length"] and len(value) != meta["length"]):
            raise ScenarioError(name, value, describe_range(meta), source)
        return tuple(_check_number(name, x, meta, source, shown=value) for x in value)
    raise TypeError(kind)


def nearest(key: str, valid) -> str:
    match = difflib.get_close_matches(key, list(valid), n=1, cutoff=0.0)
    return f"; did you mean {match[0]!r}?" if match else ""


def reject_unknown(table: dict, valid, prefix: str, source=None):
    for key in table:
        if key not in valid:
            name = f"{prefix}.{key}" if prefix else key
            allowed = "unknown key" + nearest(key, valid)
            raise ScenarioError(name, table[key], allowed, source)


def reject_moved(cls, table: dict, fields, prefix: str, source=None):
    """Refuse a key that moved into a nested table (``cls.MOVED``: old key -> (new dotted key, note))."""
    for key, value in table.items():
        moved = getattr(cls, "MOVED", {}).get(key)
        if moved is None or (key in fields and isinstance(value, dict)):
            continue
        new, note = moved
        full = f"{prefix}.{key}" if prefix else key
        there = f"{prefix}.{new}" if prefix else new
        group, _, leaf = there.rpartition(".")
        raise ScenarioError(
            full,
            value,
            f"{full} moved to {there} (in a file: [{group}] {leaf} = ...; on the command line: "
            f"--set {there}=...){'; ' + note if note else ''}",
            source,
        )


def from_table(cls, table: dict | None, prefix: str, source=None):
    """Build the frozen dataclass ``cls`` from a TOML table, validated."""
    table = {} if table is None else table
    if not isinstance(table, dict):
        raise ScenarioError(prefix, table, "a table", source)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    reject_moved(cls, table, fields, prefix, source)
    reject_unknown(table, fields, prefix, source)
    values = {}
    for name, f in fields.items():
        full = f"{prefix}.{name}" if prefix else name
        if name in table and f.metadata.get("kind") == "table":
            values[name] = from_table(f.metadata["cls"], table[name], full, source)
        elif name in table:
            values[name] = coerce(full, table[name], f.metadata, source) if f.metadata else table[name]
        elif f.default is _MISSING and f.default_factory is _MISSING:
            raise ScenarioError(full, None, "required: " + describe_range(f.metadata), source)
    obj = cls(**values)
    check = getattr(obj, "check", None)
    if check is not None:
        try:
            check(prefix)
        except ScenarioError as err:
            if err.source is None and source is not None:
                raise ScenarioError(err.field, err.value, err.allowed, source) from None
            raise
    return obj


def to_table(obj) -> dict:
    """The inverse of :func:`from_table`: a dict of plain TOML values."""
    out = {}
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if dataclasses.is_dataclass(v):
            v = to_table(v)
        elif isinstance(v, tuple):
            v = [list(x) if isinstance(x, tuple) else x for x in v]
        out[f.name] = v
    return out


def flat_table(table: Mapping[str, Any], prefix: str = "") -> dict:
    """A table with its nested tables' keys dotted: {"guidance": {"lookahead": 1}} -> {"guidance.lookahead": 1}."""
    out: dict = {}
    for key, value in table.items():
        if isinstance(value, Mapping):
            out.update(flat_table(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def field_docs(cls) -> list[tuple[str, Any, str, str]]:
    """(name, default, allowed range, doc) of every field, for the docs (a nested table's default: its dataclass)."""
    rows = []
    for f in dataclasses.fields(cls):
        if f.metadata.get("kind") == "table":
            rows.append((f.name, f.metadata["cls"], "a table", f.metadata.get("doc", "")))
            continue
        default = (
            f.default
            if f.default is not _MISSING
            else (f.default_factory() if f.default_factory is not _MISSING else None)
        )
        rows.append((f.name, default, describe_range(f.metadata) if f.metadata else "", f.metadata.get("doc", "")))
    return rows
