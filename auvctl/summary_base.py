"""The base of the typed records of YAML summaries (the NPZ records' is :mod:`auvctl.record_base`).

A record is a frozen dataclass deriving :class:`_Record`: ``to_dict`` writes its fields in field order,
``from_dict`` reads them back, naming a missing key by its path and the stage that writes it
(``_STAGE``). Per field, ``_pair(cls, field=(read, write))`` sets how a value is read and written
(default: a number, None kept; written as it is). The readers and writers below are the common ones.
Imports nothing of auvctl but its errors.
"""

from __future__ import annotations

import dataclasses
import math
from typing import ClassVar

from .errors import ArtifactError


def _num(v, where=None):
    if v is None:
        return None
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def _nan_num(v, where=None) -> float:
    """A number, NaN for None or a value that is not one (the analyze, simulate and mission records)."""
    if v is None:
        return math.nan
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def _get(d, key: str, where: str, stage: str = "schedule"):
    try:
        return d[key]
    except (KeyError, TypeError):
        raise ArtifactError(f"{where}: expected the key {key!r} (written by another auvctl version?); "
                            f"rerun the {stage} stage") from None


def _str(v, where=None):
    return None if v is None else str(v)


def _bool(v, where=None):
    return None if v is None else bool(v)


def _int(v, where=None):
    return None if v is None else int(v)


def _strs(v, where=None):
    return tuple(str(x) for x in v)


def _rec(cls):
    """(read, write) of a nested record field."""
    return (lambda v, where: None if v is None else cls.from_dict(v, where), lambda r: r.to_dict())


def _recs(cls):
    """(read, write) of a list of records."""
    return (lambda v, where: tuple(cls.from_dict(x, f"{where}[{k}]") for k, x in enumerate(v)),
            lambda rs: [r.to_dict() for r in rs])


def _rec_map(cls):
    """(read, write) of {name: record}."""
    return (lambda v, where: {str(k): cls.from_dict(x, f"{where}.{k}") for k, x in (v or {}).items()},
            lambda m: {k: r.to_dict() for k, r in m.items()})


def _list(v):
    return list(v)


class _Record:
    """to_dict / from_dict of a dataclass: ``_READ[field]`` reads a value (default: a number, None kept),
    ``_WRITE[field]`` writes a non-None one (default: as it is); fields in ``_MAY_LACK`` may be missing (None)."""

    _READ: ClassVar[dict] = {}
    _WRITE: ClassVar[dict] = {}
    _MAY_LACK: ClassVar[frozenset] = frozenset()
    #: the stage that writes the record (named in the message of a missing key)
    _STAGE: ClassVar[str] = "schedule"

    def to_dict(self) -> dict:
        out = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            out[f.name] = v if v is None or f.name not in self._WRITE else self._WRITE[f.name](v)
        return out

    @classmethod
    def from_dict(cls, d: dict, where: str | None = None):
        where = where or f"{cls._STAGE}.yaml"
        kw = {}
        for f in dataclasses.fields(cls):
            if f.name in cls._MAY_LACK and (not isinstance(d, dict) or f.name not in d):
                kw[f.name] = None
                continue
            kw[f.name] = cls._READ.get(f.name, _num)(_get(d, f.name, where, cls._STAGE), f"{where}.{f.name}")
        return cls(**kw)


def _pair(cls, **fields):
    """{field: (read, write)} split into cls._READ and cls._WRITE."""
    cls._READ = {k: v[0] for k, v in fields.items()}
    cls._WRITE = {k: v[1] for k, v in fields.items() if v[1] is not None}
    return cls


def _plain(read):
    return (read, None)


def _mapping(v, where=None):
    return None if v is None else dict(v)


def _mappings(v, where=None):
    return None if v is None else [dict(x) for x in v]


def _str_list(v, where=None):
    return None if v is None else [str(x) for x in v]
