"""A small declarative schema for YAML specs.

Validation happens once, up front. Every failure raises :class:`SpecError`
naming the file, the YAML key path (``vehicle.fins[3].area``), what was
expected and what was received. Unknown keys are errors, so typos are never
silently ignored. Every numeric field carries its unit and a description; the
spec reference in ``docs/spec-reference.md`` is generated from these schemas
(:func:`describe`).

Every problem of a document is reported, not only the first: records, lists
and mappings collect the errors of their items and raise one
:class:`SpecErrors` (a :class:`SpecError` listing them all, in document
order). Every number is bounded (a physical range, else
``|x| <= DEFAULT_MAGNITUDE``), every list and text has a maximum length, and a
boolean is never taken for a number (``true == 1`` in Python).
"""

from __future__ import annotations

import copy
import difflib
import math
import re
from dataclasses import dataclass, field
from typing import Any, Callable

from .errors import SpecError

__all__ = [
    "SpecErrors",
    "DEFAULT_MAGNITUDE",
    "MAX_ITEMS",
    "MAX_TEXT",
    "Number",
    "Integer",
    "Text",
    "Boolean",
    "Choice",
    "Vector",
    "Matrix",
    "ListOf",
    "Record",
    "MapOf",
    "Optional",
    "AnyOf",
    "Partial",
    "validate",
    "describe",
    "reference_rows",
    "ReferenceRow",
    "REQUIRED",
    "unknown_key_hint",
    "positive",
    "non_negative",
    "collect",
    "raise_collected",
]

#: bound on |x| of a number whose schema gives no range of its own (hydrodynamic
#: coefficients in SI units stay far below it); keeps 1e300 out of the numerics
DEFAULT_MAGNITUDE = 1e12
#: most items a list or a mapping may hold unless its schema says otherwise
MAX_ITEMS = 1000
#: longest text string (characters) unless its schema says otherwise
MAX_TEXT = 2000


class SpecErrors(SpecError):
    """Several spec errors at once (each a :class:`SpecError`, in document order).

    With a single error its message is that error's message; with more, one
    line per error. ``errors`` holds the individual errors; ``partial`` (records
    only) the checked value with ``None`` for each field that failed.
    """

    def __init__(self, errors, partial=None):
        self.partial = partial
        flat = []
        for e in errors:
            flat.extend(e.errors if isinstance(e, SpecErrors) else [e])
        self.errors = flat
        first = flat[0]
        self.path, self.key, self.expected, self.received = first.path, first.key, first.expected, first.received
        if len(flat) == 1:
            msg = str(first)
        else:
            msg = f"{len(flat)} errors in the spec:\n" + "\n".join(f"  {e}" for e in flat)
        Exception.__init__(self, msg)


def collect(errors: list, fn, *args):
    """Call ``fn(*args)``; on SpecError append it to ``errors`` and return the partial value.

    The partial value of a record or list has ``None`` where an item failed; of
    anything else it is ``None``.
    """
    try:
        return fn(*args)
    except SpecError as exc:
        errors.append(exc)
        return getattr(exc, "partial", None)


def raise_collected(errors: list, partial=None):
    """Raise the collected errors (one SpecErrors), if any."""
    if errors:
        raise SpecErrors(errors, partial)


def _show(value: Any) -> str:
    """Short, unambiguous rendering of a received value for error messages.

    Long texts are cut (a message never echoes more than 60 characters of a value).
    """
    if isinstance(value, str):
        if len(value) > 60:
            return repr(value[:60]) + f"... ({len(value)} characters)"
        return repr(value)
    if isinstance(value, bool):
        return f"{value} (boolean)"
    if value is None:
        return "nothing (null)"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return f"a list of {len(value)} items"
    if isinstance(value, (int, float)):
        return repr(value)
    return f"a value of type {type(value).__name__}"


class Node:
    """Base class: ``check(value, path, file) -> python value``."""

    doc: str = ""
    default: Any = None

    def check(self, value, path, file):  # pragma: no cover - abstract
        raise NotImplementedError

    def expected(self) -> str:  # pragma: no cover - abstract
        raise NotImplementedError


def _range_text(minimum, maximum, exclusive_minimum, fmt="g"):
    lo = None if minimum is None else f"{'>' if exclusive_minimum else '>='} {minimum:{fmt}}"
    hi = None if maximum is None else f"<= {maximum:{fmt}}"
    if lo and hi:
        return f" {lo} and {hi}"
    return f" {lo or hi}" if (lo or hi) else ""


@dataclass(frozen=True)
class Number(Node):
    """A finite real number with a unit, bounded.

    Without ``minimum`` and ``maximum``, ``|x| <= DEFAULT_MAGNITUDE``. A bound
    that is violated is the one the message states; a wrong type states the
    whole range.
    """

    unit: str = "-"
    doc: str = ""
    minimum: float | None = None
    maximum: float | None = None
    exclusive_minimum: bool = False
    default: Any = None

    def _unit(self):
        return f" [{self.unit}]" if self.unit not in ("-", "") else ""

    def _bounds(self):
        if self.minimum is None and self.maximum is None:
            return -DEFAULT_MAGNITUDE, DEFAULT_MAGNITUDE
        return self.minimum, self.maximum

    def expected(self, side=None):
        lo, hi = self._bounds()
        if self.minimum is None and self.maximum is None:
            rng = f", |x| <= {DEFAULT_MAGNITUDE:g}"
        elif side == "low":
            rng = _range_text(lo, None, self.exclusive_minimum)
        elif side == "high":
            rng = _range_text(None, hi, False)
        else:
            rng = _range_text(lo, hi, self.exclusive_minimum)
        return "a finite number" + rng + self._unit()

    def check(self, value, path, file):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise SpecError(file, path, self.expected(), _show(value))
        raw = value
        try:
            value = float(value)
        except OverflowError:  # an integer beyond the float range
            raise SpecError(file, path, self.expected(), "an integer beyond the float range") from None
        if not math.isfinite(value):
            raise SpecError(file, path, self.expected(), _show(raw))
        lo, hi = self._bounds()
        if lo is not None:
            bad = value <= lo if self.exclusive_minimum else value < lo
            if bad:
                raise SpecError(file, path, self.expected("low"), _show(raw), detail=self._degrees_hint(value))
        if hi is not None and value > hi:
            raise SpecError(file, path, self.expected("high"), _show(raw), detail=self._degrees_hint(value))
        return value

    def _degrees_hint(self, value):
        """'degrees meant? the unit is rad' for an angle in rad beyond pi that reads as degrees."""
        if self.unit == "rad" and math.pi < abs(value) <= 360.0:
            return "degrees meant? the unit is rad"
        return None


def positive(unit="-", doc="", **kw) -> Number:
    """A number > 0 (give ``maximum`` for its physical range)."""
    return Number(unit=unit, doc=doc, minimum=0.0, exclusive_minimum=True, **kw)


def non_negative(unit="-", doc="", **kw) -> Number:
    """A number >= 0 (give ``maximum`` for its physical range)."""
    return Number(unit=unit, doc=doc, minimum=0.0, **kw)


def _is_int(value):
    return isinstance(value, int) and not isinstance(value, bool)


@dataclass(frozen=True)
class Integer(Node):
    """An integer (a boolean is not one), bounded."""

    doc: str = ""
    minimum: int | None = None
    maximum: int | None = None
    default: Any = None

    def expected(self, side=None):
        lo = self.minimum if side != "high" else None
        hi = self.maximum if side != "low" else None
        return "an integer" + _range_text(lo, hi, False, "d")

    def check(self, value, path, file):
        if not _is_int(value):
            raise SpecError(file, path, self.expected(), _show(value))
        if self.minimum is not None and value < self.minimum:
            raise SpecError(file, path, self.expected("low"), _show(value))
        if self.maximum is not None and value > self.maximum:
            raise SpecError(file, path, self.expected("high"), _show(value))
        return value


@dataclass(frozen=True)
class Text(Node):
    """A text string of at most ``max_length`` characters, optionally matching ``pattern``.

    ``rule`` says in words what ``pattern`` (a regular expression, matched whole) allows.
    """

    doc: str = ""
    default: Any = None
    max_length: int = MAX_TEXT
    pattern: str | None = None
    rule: str = ""

    def expected(self):
        if self.pattern is not None:
            return f"a text string of {self.rule or 'the form ' + self.pattern}"
        return f"a text string (at most {self.max_length} characters)"

    def check(self, value, path, file):
        if not isinstance(value, str) or len(value) > self.max_length:
            raise SpecError(file, path, self.expected(), _show(value))
        if self.pattern is not None and not re.fullmatch(self.pattern, value):
            raise SpecError(file, path, self.expected(), _show(value))
        return value


@dataclass(frozen=True)
class Boolean(Node):
    doc: str = ""
    default: Any = None

    def expected(self):
        return "true or false"

    def check(self, value, path, file):
        if not isinstance(value, bool):
            raise SpecError(file, path, self.expected(), _show(value))
        return value


@dataclass(frozen=True)
class Choice(Node):
    """One of ``options``, compared with its type (``true`` is not the option ``1``)."""

    options: tuple = ()
    doc: str = ""
    default: Any = None

    def expected(self):
        return "one of " + ", ".join(repr(o) for o in self.options)

    def check(self, value, path, file):
        for o in self.options:
            if type(value) is type(o) and value == o:
                return value
        raise SpecError(file, path, self.expected(), _show(value))


@dataclass(frozen=True)
class Vector(Node):
    """A list of bounded finite numbers of fixed length (or 1..``max_length`` items)."""

    length: int | None = None
    unit: str = "-"
    doc: str = ""
    default: Any = None
    minimum: float | None = None
    maximum: float | None = None
    exclusive_minimum: bool = False
    max_length: int = MAX_ITEMS

    def _item(self):
        return Number(unit=self.unit, minimum=self.minimum, maximum=self.maximum,
                      exclusive_minimum=self.exclusive_minimum)

    def expected(self):
        n = f"{self.length} " if self.length is not None else ""
        most = f" (at most {self.max_length})" if self.length is None else ""
        item = self._item().expected()[len("a finite number"):]
        return f"a list of {n}finite numbers{item}{most}"

    def check(self, value, path, file):
        if not isinstance(value, list) or (
            self.length is not None and len(value) != self.length
        ) or len(value) > self.max_length:
            raise SpecError(file, path, self.expected(), _show(value))
        item, errors = self._item(), []
        out = [collect(errors, item.check, v, f"{path}[{i}]", file) for i, v in enumerate(value)]
        raise_collected(errors, out)
        return out


@dataclass(frozen=True)
class Matrix(Node):
    """A list of equally long lists of bounded finite numbers (rows), at most ``max_size`` each way."""

    unit: str = "-"
    doc: str = ""
    default: Any = None
    minimum: float | None = None
    maximum: float | None = None
    max_size: int = 100

    def expected(self):
        return (f"a matrix (a list of at most {self.max_size} rows, each a list of finite numbers of "
                f"equal length)")

    def check(self, value, path, file):
        if (not isinstance(value, list) or not value or len(value) > self.max_size
                or not all(isinstance(r, list) for r in value)):
            raise SpecError(file, path, self.expected(), _show(value))
        width = len(value[0])
        rows, errors = [], []
        row_node = Vector(width, self.unit, minimum=self.minimum, maximum=self.maximum)
        for i, row in enumerate(value):
            if len(row) != width or width == 0 or width > self.max_size:
                errors.append(SpecError(file, f"{path}[{i}]", f"a row of {max(width, 1)} numbers "
                                        f"(at most {self.max_size})", _show(row)))
                continue
            rows.append(collect(errors, row_node.check, row, f"{path}[{i}]", file))
        raise_collected(errors)
        return rows


@dataclass(frozen=True)
class ListOf(Node):
    item: Node = None
    min_length: int = 0
    max_length: int | None = MAX_ITEMS
    unique: bool = False
    doc: str = ""
    default: Any = None

    def expected(self):
        s = f"a list of {self.item.expected()}"
        if self.min_length and self.max_length == self.min_length:
            s = f"a list of exactly {self.min_length} items, each {self.item.expected()}"
        elif self.min_length:
            s += f" (at least {self.min_length}, at most {self.max_length})"
        else:
            s += f" (at most {self.max_length})"
        return s

    def check(self, value, path, file):
        if not isinstance(value, list):
            raise SpecError(file, path, self.expected(), _show(value))
        if len(value) < self.min_length or (
            self.max_length is not None and len(value) > self.max_length
        ):
            raise SpecError(file, path, self.expected(), _show(value))
        errors = []
        out = [collect(errors, self.item.check, v, f"{path}[{i}]", file) for i, v in enumerate(value)]
        if self.unique:
            seen = set()
            for i, v in enumerate(out):
                key = repr(v)
                if v is not None and key in seen:
                    errors.append(SpecError(file, f"{path}[{i}]", "a value not listed before", _show(v)))
                seen.add(key)
        raise_collected(errors, out)
        return out


@dataclass(frozen=True)
class Optional(Node):
    """Wraps a node: the key may be absent (then ``default`` is used) or null."""

    node: Node = None
    default: Any = None

    @property
    def doc(self):
        return self.node.doc

    def expected(self):
        return self.node.expected()

    def check(self, value, path, file):
        if value is None:
            return copy.deepcopy(self.default)
        return self.node.check(value, path, file)


@dataclass(frozen=True)
class AnyOf(Node):
    """The first of ``options`` that accepts the value (a number or a pair of numbers, say).

    When none does, the error states every alternative; a value of the right shape for
    exactly one option (a list for a Vector, a number for a Number) gets that option's
    own, more precise error.
    """

    options: tuple = ()
    doc: str = ""
    default: Any = None
    unit: str = "-"

    def expected(self):
        return " or ".join(o.expected() for o in self.options)

    def check(self, value, path, file):
        errors = []
        for o in self.options:
            try:
                return o.check(value, path, file)
            except SpecError as exc:
                errors.append(exc)
        shaped = [e for o, e in zip(self.options, errors) if _same_shape(o, value)]
        if len(shaped) == 1:
            raise shaped[0]
        raise SpecError(file, path, self.expected(), _show(value))


def _same_shape(node, value) -> bool:
    """Whether ``value`` has the type ``node`` takes (list, mapping, number, text or boolean)."""
    if isinstance(node, (Vector, Matrix, ListOf)):
        return isinstance(value, list)
    if isinstance(node, (Record, MapOf)):
        return isinstance(value, dict)
    if isinstance(node, (Number, Integer)):
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if isinstance(node, Boolean):
        return isinstance(value, bool)
    return isinstance(value, str)


@dataclass(frozen=True)
class Record(Node):
    """A mapping with a fixed set of keys. Unknown keys are errors."""

    fields: dict = field(default_factory=dict)
    doc: str = ""
    default: Any = None

    def expected(self):
        return "a mapping with keys " + ", ".join(self.fields)

    def check(self, value, path, file):
        if not isinstance(value, dict):
            raise SpecError(file, path, self.expected(), _show(value))
        errors = []
        for key in value:
            if key not in self.fields:
                where = f"{path}.{key}" if path else str(key)
                errors.append(SpecError(
                    file, where, "no such key (allowed: " + ", ".join(self.fields) + ")",
                    None, detail=unknown_key_hint(key, self.fields)))
        out = {}
        for key, node in self.fields.items():
            where = f"{path}.{key}" if path else key
            if key not in value:
                if isinstance(node, Optional):
                    out[key] = copy.deepcopy(node.default)
                    continue
                errors.append(SpecError(file, where, node.expected(), "nothing (key missing)"))
                continue
            out[key] = collect(errors, node.check, value[key], where, file)
        raise_collected(errors, out)
        return out


@dataclass(frozen=True)
class MapOf(Node):
    """A mapping from free-form keys (checked by ``key_check``) to ``value`` nodes."""

    value: Node = None
    key_check: Callable[[str], str | None] | None = None
    doc: str = ""
    default: Any = None
    max_items: int = MAX_ITEMS
    #: when set, :func:`describe` lists the keys of a Record value under ``<key_name>`` (e.g. ``variants.<name>.x``)
    key_name: str | None = None

    def expected(self):
        return f"a mapping of names to {self.value.expected()} (at most {self.max_items})"

    def check(self, value, path, file):
        if not isinstance(value, dict) or len(value) > self.max_items:
            raise SpecError(file, path, self.expected(), _show(value))
        out, errors = {}, []
        for key, item in value.items():
            where = f"{path}.{key}" if path else str(key)
            if not isinstance(key, str) or len(key) > 100:
                errors.append(SpecError(file, f"{path}.(key)" if path else "(key)",
                                        "a text key of at most 100 characters", _show(key)))
                continue
            if self.key_check is not None:
                problem = self.key_check(key)
                if problem:
                    errors.append(SpecError(file, where, problem, _show(key)))
                    continue
            out[key] = collect(errors, self.value.check, item, where, file)
        raise_collected(errors, out)
        return out


def unknown_key_hint(key, allowed) -> str:
    """``unknown key: did you mean 'speed'?`` (the closest allowed key, by difflib), else ``unknown key: typo?``."""
    close = difflib.get_close_matches(str(key), [str(k) for k in allowed], n=1, cutoff=0.6)
    return f"unknown key: did you mean {close[0]!r}?" if close else "unknown key: typo?"


@dataclass(frozen=True)
class Partial(Node):
    """Some keys of a :class:`Record`, each checked as the record checks it: an override.

    A study variant overrides parts of a section (``variants.<name>.overrides.design_mu``):
    the keys given are checked where they stand (unknown keys, wrong types and ranges are
    reported with their key path under the override), a nested record is again partial,
    and any other value (number, list, mapping of names) is checked whole, since it
    replaces the value it overrides. A missing required key is not an error here: the
    override is merged into the spec, and the merged spec is validated as a whole.
    ``check`` returns the value as given (no defaults filled in), for the merge.
    """

    node: Node = None
    doc: str = ""
    default: Any = None

    def _record(self) -> Record:
        inner = self.node.node if isinstance(self.node, Optional) else self.node
        if not isinstance(inner, Record):  # pragma: no cover - a schema-definition error
            raise TypeError(f"Partial needs a Record, got {type(inner).__name__}")
        return inner

    def expected(self):
        return "a mapping with some of the keys " + ", ".join(self._record().fields)

    def check(self, value, path, file):
        record = self._record()
        if not isinstance(value, dict):
            raise SpecError(file, path, self.expected(), _show(value))
        errors = []
        for key, item in value.items():
            where = f"{path}.{key}" if path else str(key)
            if key not in record.fields:
                errors.append(SpecError(file, where, "no such key (allowed: " + ", ".join(record.fields) + ")",
                                        None, detail=unknown_key_hint(key, record.fields)))
                continue
            node = record.fields[key]
            inner = node.node if isinstance(node, Optional) else node
            if item is None and isinstance(node, Optional):
                continue  # null: back to the default
            child = Partial(inner) if isinstance(inner, Record) else inner
            collect(errors, child.check, item, where, file)
        raise_collected(errors, value)
        return value


def validate(node: Node, value, file, path: str = ""):
    """Validate ``value`` against ``node``; return the checked python value."""
    return node.check(value, path, file)


def describe(node: Node, path: str = "") -> list[tuple[str, str, str, str]]:
    """Flatten a schema into rows ``(key path, expected, unit, description)``."""
    return [(r.key, r.expected, r.unit, r.doc) for r in reference_rows(node, path)]


#: the default of a key that has none (it must be given)
REQUIRED = object()


@dataclass(frozen=True)
class ReferenceRow:
    """One key of a schema: path, expected value, unit, default (:data:`REQUIRED` if none), meaning.

    ``default`` is the value the key takes when it is absent: its own default, else
    (a key required inside an optional record) its value in the record's default.
    """

    key: str
    expected: str
    unit: str
    default: Any
    doc: str
    #: the key's value when its enclosing optional record is absent, where that differs from
    #: ``default`` (:data:`REQUIRED`: no such difference)
    section_default: Any = REQUIRED
    #: the enclosing optional record whose absence gives ``section_default``
    section: str = ""


def _child_default(parent_default, key):
    return parent_default.get(key, REQUIRED) if isinstance(parent_default, dict) else REQUIRED


def reference_rows(node: Node, path: str = "", default: Any = REQUIRED) -> list[ReferenceRow]:
    """Flatten a schema into :class:`ReferenceRow` (every key, with its default)."""
    rows = []
    inner = node.node if isinstance(node, Optional) else node
    inherited = default
    if isinstance(node, Optional):
        default = node.default
    if isinstance(inner, Record):
        for key, child in inner.fields.items():
            rows += reference_rows(child, f"{path}.{key}" if path else key, _child_default(default, key))
        return rows
    if isinstance(inner, ListOf) and isinstance(inner.item, Record):
        return reference_rows(inner.item, f"{path}[i]")
    if isinstance(inner, MapOf) and inner.key_name and isinstance(inner.value, Record):
        return reference_rows(inner.value, f"{path}.<{inner.key_name}>")
    unit = getattr(inner, "unit", "-")
    opt = " (optional)" if isinstance(node, Optional) else ""
    row = ReferenceRow(path, inner.expected() + opt, unit, default, getattr(inner, "doc", ""))
    if inherited is not REQUIRED and inherited != default:
        row = ReferenceRow(row.key, row.expected, row.unit, row.default, row.doc, inherited,
                           path.rsplit(".", 1)[0])
    rows.append(row)
    return rows
