"""Key-level differences between two plain documents (spec sections, summaries).

One definition of "what changed, key by key", used by the pipeline's rerun
reasons (``design_mu.performance_bound.log10_corner_freq 1.29 -> 1``), by
``auvctl status`` and by ``auvctl diff``. Key paths are written as the spec
errors write them: mapping keys joined with ``.``, list items as ``[i]``.

Pure Python (no numerical import): the pipeline's up-to-date check uses it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

__all__ = ["ABSENT", "Change", "changes", "format_value", "summarise"]


class _Absent:
    """A key that one side does not have."""

    def __repr__(self):
        return "(absent)"


#: the value of a key on the side that does not have it
ABSENT = _Absent()


@dataclass(frozen=True)
class Change:
    """One changed key: its path, the old and the new value (:data:`ABSENT` if missing)."""

    key: str
    old: Any
    new: Any

    @property
    def kind(self) -> str:
        """``changed``, ``added`` (absent before) or ``removed`` (absent now)."""
        if self.old is ABSENT:
            return "added"
        if self.new is ABSENT:
            return "removed"
        return "changed"

    def text(self) -> str:
        """``key old -> new`` (as ``auvctl status`` and the run log print it)."""
        return f"{self.key} {format_value(self.old)} -> {format_value(self.new)}"

    def plain(self) -> dict:
        """JSON form: key, kind, old and new (None for an absent side)."""
        side = lambda v: None if v is ABSENT else v
        return {"key": self.key, "kind": self.kind, "old": side(self.old), "new": side(self.new)}


def _join(prefix: str, key) -> str:
    return f"{prefix}.{key}" if prefix else str(key)


def _same(a, b) -> bool:
    if isinstance(a, bool) or isinstance(b, bool):
        return type(a) is type(b) and a == b
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))
    return type(a) is type(b) and a == b


def changes(old, new, prefix: str = "") -> list[Change]:
    """Every key whose value differs between ``old`` and ``new``, in document order.

    Mappings are compared key by key (the keys of ``old`` first, then those only in
    ``new``); lists of equal length item by item; a list of scalars whose length
    changed is one change of the whole list; a list of mappings (scenarios) item by
    item, the extra items added or removed. ``3`` and ``3.0`` are the same value.

    Examples
    --------
    >>> [c.text() for c in changes({"a": {"b": 19.5}}, {"a": {"b": 10.0}})]
    ['a.b 19.5 -> 10']
    """
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for key in list(old) + [k for k in new if k not in old]:
            out += changes(old.get(key, ABSENT), new.get(key, ABSENT), _join(prefix, key))
        return out
    if isinstance(old, list) and isinstance(new, list):
        records = any(isinstance(v, (dict, list)) for v in old + new)
        if len(old) == len(new) or records:
            out = []
            for i in range(max(len(old), len(new))):
                a = old[i] if i < len(old) else ABSENT
                b = new[i] if i < len(new) else ABSENT
                out += changes(a, b, f"{prefix}[{i}]")
            return out
    if old is ABSENT and new is ABSENT:
        return []
    return [] if _same(old, new) else [Change(prefix or "(document)", old, new)]


def format_value(value, width: int = 60) -> str:
    """A value as a short text: numbers with up to 12 significant digits, YAML words for
    booleans and null, short lists in flow form, long ones and mappings by their size."""
    if value is ABSENT:
        return "(absent)"
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.12g}"
    if isinstance(value, (int, str)):
        return str(value)
    if isinstance(value, list):
        text = "[" + ", ".join(format_value(v, width) for v in value) + "]"
        return text if len(text) <= width else f"a list of {len(value)} items"
    if isinstance(value, dict):
        return "{" + f"{len(value)} keys" + "}" if value else "{}"
    return str(value)


def summarise(found: list[Change], most: int | None = 3) -> str:
    """The changes as one text, ``; ``-separated, at most ``most`` of them (None: all)."""
    shown = found if most is None else found[:most]
    text = "; ".join(c.text() for c in shown)
    if len(found) > len(shown):
        text += f"; and {len(found) - len(shown)} more"
    return text
