"""Validated settings: frozen dataclasses whose fields declare their allowed range.

Every config section of the project (``[material]``, ``[time]``, ``[mesh]``, ``[bem]``, …) is a
frozen dataclass built with :func:`setting`. :func:`parse_section` turns a raw TOML table into
one, rejecting unknown keys, wrong types, NaN/inf and out-of-range values with a
:class:`ConfigError` whose message is one line naming the key, the value and the allowed range::

    [material] G = -1.0: must be in (0, inf)
"""

from __future__ import annotations

import dataclasses
import math
import typing
from dataclasses import dataclass
from typing import Any

__all__ = ["ConfigError", "Range", "POSITIVE", "setting", "check_value", "parse_section", "describe",
           "shown", "clip", "number", "merge_tables"]

#: longest value echoed in a message (characters of its ``repr``)
SHOWN_CHARS = 60
#: longest message: a user reads one line
MESSAGE_CHARS = 300


def shown(value: Any, limit: int = SHOWN_CHARS) -> str:
    """``repr(value)`` for a message, cut to ``limit`` characters with an ellipsis (and its length)."""
    try:
        text = repr(value)
    except RecursionError:
        return f"<{type(value).__name__} nested too deeply>"
    if len(text) <= limit:
        return text
    return f"{text[:limit - 1]}… ({len(text)} characters)"


def clip(text: str, limit: int = SHOWN_CHARS) -> str:
    """A name (a key, a section) for a message, cut to ``limit`` characters with an ellipsis."""
    text = str(text)
    return text if len(text) <= limit else f"{text[:limit - 1]}… ({len(text)} characters)"


class ConfigError(ValueError):
    """Invalid configuration; the message is a single line fit for the user.

    This is the one place that guarantees it: whatever a caller formats in, newlines become spaces
    and a message longer than :data:`MESSAGE_CHARS` keeps its start (the key, the file) and its end
    (the allowed range) around an ellipsis. Callers echo values through :func:`shown`.
    """

    def __init__(self, message: str = ""):
        message = " ".join(str(message).split("\n"))
        if len(message) > MESSAGE_CHARS:
            head, tail = 2 * MESSAGE_CHARS // 3, MESSAGE_CHARS // 3 - 5
            message = f"{message[:head]} … {message[-tail:]}"
        super().__init__(message)


@dataclass(frozen=True)
class Range:
    """An interval ``lo … hi``; ``open_lo``/``open_hi`` exclude the end points."""

    lo: float = -math.inf
    hi: float = math.inf
    open_lo: bool = False
    open_hi: bool = False

    def __contains__(self, v: float) -> bool:
        above = v > self.lo if self.open_lo else v >= self.lo
        below = v < self.hi if self.open_hi else v <= self.hi
        return above and below

    def __str__(self) -> str:
        lo = "(" if self.open_lo or self.lo == -math.inf else "["
        hi = ")" if self.open_hi or self.hi == math.inf else "]"
        return f"{lo}{_fmt(self.lo)}, {_fmt(self.hi)}{hi}"


def number(v) -> str:
    """A number for a message: ``format(v, "g")`` when that reads back as ``v``, else the
    shortest string that does (``repr``, Python's round-trip form). A value just past a bound
    then never prints as the bound: ``dt_max = 0.0025000000001: must be in (0, 0.0025]``,
    not ``dt_max = 0.0025``."""
    try:
        v = float(v)
    except (TypeError, ValueError):
        return str(v)
    if math.isnan(v):
        return "nan"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    short = format(v, "g")
    return short if float(short) == v else repr(v)


def _fmt(v: float) -> str:
    return number(v)


POSITIVE = Range(0.0, math.inf, open_lo=True)


def setting(default: Any, doc: str, *, range: Range | None = None, choices: tuple | None = None,
            finite: bool = True):
    """A dataclass field carrying its documentation and its allowed values."""
    meta = {"doc": doc, "range": range, "choices": choices, "finite": finite}
    if isinstance(default, (list, tuple)):
        return dataclasses.field(default_factory=lambda d=tuple(default): d, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def check_value(where: str, value: Any, kind: type, meta: dict) -> Any:
    if kind is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where} = {shown(value)}: must be true or false")
        return value
    if kind is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where} = {shown(value)}: must be a string, one of {meta['choices']}")
        if meta["choices"] and value not in meta["choices"]:
            raise ConfigError(f"{where} = {shown(value)}: must be one of {', '.join(meta['choices'])}")
        return value
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where} = {shown(value)}: must be an integer in {meta['range'] or Range()}")
    elif kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where} = {shown(value)}: must be a number in {meta['range'] or Range()}")
        value = float(value)
        if meta["finite"] and not math.isfinite(value):
            raise ConfigError(f"{where} = {shown(value)}: must be finite, in {meta['range'] or Range()}")
        if math.isnan(value):
            raise ConfigError(f"{where} = nan: must be a number in {meta['range'] or Range()}")
    rng = meta["range"]
    if rng is not None and value not in rng:
        raise ConfigError(f"{where} = {number(value) if isinstance(value, float) else value}: "
                          f"must be in {rng}")
    return value


def _element_type(tp) -> type | None:
    """``tuple[float, ...]`` -> float; scalars -> None."""
    if typing.get_origin(tp) is tuple:
        return typing.get_args(tp)[0]
    return None


def parse_section(cls, section: str, raw: dict | None):
    """Build the frozen dataclass ``cls`` from a raw TOML table ``raw`` of section ``section``.

    Keys missing from ``raw`` take their defaults. Cross-field checks belong in the class's
    ``__post_init__`` and must raise :class:`ConfigError` themselves.
    """
    raw = {} if raw is None else raw
    prefix = f"[{section}] " if section else ""
    if not isinstance(raw, dict):
        raise ConfigError(f"[{section}]: must be a table of keys, got {shown(raw)}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(raw) - set(fields))
    if unknown:
        raise ConfigError(f"{prefix}{clip(unknown[0])}: unknown key; allowed keys: {', '.join(fields)}")
    values = {}
    for name, value in raw.items():
        meta = fields[name].metadata
        where = f"{prefix}{name}"
        tp = hints[name]
        elem = _element_type(tp)
        if elem is not None:
            if not isinstance(value, (list, tuple)):
                raise ConfigError(f"{where} = {shown(value)}: must be a list of numbers in "
                                  f"{meta.get('range') or Range()}")
            values[name] = tuple(check_value(f"{where}[{i}]", v, elem, meta)
                                 for i, v in enumerate(value))
        else:
            values[name] = check_value(where, value, tp, meta)
    return cls(**values)


def describe(cls) -> list[tuple[str, Any, str, str]]:
    """(key, default, allowed, doc) rows, for documentation and ``ridge run --help``."""
    rows = []
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        allowed = f.metadata.get("choices") or f.metadata.get("range") or ""
        rows.append((f.name, default, str(allowed), f.metadata.get("doc", "")))
    return rows


def merge_tables(*parts: dict) -> dict:
    """Raw configs (``{section: {key: value}}`` and top-level keys) merged key by key, later parts
    winning; a key set to ``None`` is removed (the Zener ``G1`` of another material)."""
    out: dict = {}
    for p in parts:
        for k, v in p.items():
            if isinstance(v, dict):
                table = {**out.get(k, {}), **v}
                out[k] = {a: b for a, b in table.items() if b is not None}
            else:
                out[k] = v
    return out
