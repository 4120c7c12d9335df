"""The base of the artifacts' typed records: a frozen dataclass whose fields are NPZ arrays.

Each field of a record carries its unit, meaning, storage kind (array, float, int, text,
names) and whether it is optional in its ``dataclasses.field`` metadata (:func:`_f`); the NPZ
key of a field is its name unless the field says otherwise (``key=``: ``linear.t``).
``to_npz()`` gives the arrays a stage passes to :func:`auvctl.artifacts.write_artifact`,
``from_npz(arrays)`` reads them back and names the file and the key of a missing array.

Records of artifacts that hold one group of arrays per controller or per case (analyze,
simulate, the campaign's worst samples) keep each group as a record of its own, stored under a
key prefix (``mu.sigma_S``, ``step.smc.t``): :func:`prefixed` and :func:`from_prefixed`.

Imports numpy and auvctl's errors only.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from . import contract
from .errors import ArtifactError

__all__ = ["NpzRecord", "prefixed", "from_prefixed"]

_ARRAY, _FLOAT, _INT, _TEXT, _NAMES = "array", "float", "int", "text", "names"


def _f(unit: str, doc: str, kind: str = _ARRAY, optional: bool = False, key: str | None = None):
    """A record field: its unit, meaning, how it is stored (array, float, int, text, names), optional or
    not, and its NPZ key when that is not the field's name."""
    meta = {"unit": unit, "doc": doc, "kind": kind, "optional": optional}
    if key is not None:
        meta["key"] = key
    return field(default=None, metadata=meta) if optional else field(metadata=meta)


def _key(f) -> str:
    return f.metadata.get("key") or f.name


def _encode(value, kind):
    if kind == _NAMES:
        return np.array([str(v) for v in value])
    return np.asarray(value)


def _decode(value, kind):
    if kind == _FLOAT:
        return float(value)
    if kind == _INT:
        return int(value)
    if kind == _TEXT:
        return str(value)
    if kind == _NAMES:
        return tuple(str(v) for v in np.asarray(value).ravel())
    return np.asarray(value)


def _equal(a, b) -> bool:
    if a is None or b is None:
        return a is None and b is None
    if isinstance(a, dict) or isinstance(b, dict):
        return isinstance(a, dict) and isinstance(b, dict) and list(a) == list(b) \
            and all(_equal(a[k], b[k]) for k in a)
    if isinstance(a, NpzRecord):
        return a == b
    if isinstance(a, (tuple, list)) and a and isinstance(a[0], NpzRecord):
        return len(a) == len(b) and all(x == y for x, y in zip(a, b))
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype.kind == b.dtype.kind and bool(np.array_equal(a, b, equal_nan=a.dtype.kind in "fc"))


@dataclass(frozen=True, eq=False, kw_only=True)
class NpzRecord:
    """Base of the records: fields <-> NPZ arrays (see the module docstring)."""

    #: the artifact the record is the data of (None: a part of another record)
    ARTIFACT: ClassVar[contract.ArtifactName | None] = None

    @classmethod
    def _npz_fields(cls):
        return [f for f in dataclasses.fields(cls) if "kind" in f.metadata]

    @classmethod
    def npz_keys(cls, required_only: bool = False) -> tuple[str, ...]:
        """The NPZ keys of the record's own fields (not those of its groups)."""
        return tuple(_key(f) for f in cls._npz_fields() if not (required_only and f.metadata["optional"]))

    def to_npz(self) -> dict:
        """{NPZ key: numpy array}; optional fields that are None are left out."""
        out = {}
        for f in self._npz_fields():
            value = getattr(self, f.name)
            if value is not None:
                out[_key(f)] = _encode(value, f.metadata["kind"])
        return out

    @classmethod
    def from_npz(cls, arrays, path=None):
        """The record of an artifact's arrays (a dict or an ``NpzFile``).

        Raises
        ------
        ArtifactError
            A required array is missing (the message names ``path`` and the key).
        """
        keys = set(getattr(arrays, "files", None) or arrays.keys())
        missing = [_key(f) for f in cls._npz_fields() if not f.metadata["optional"] and _key(f) not in keys]
        if missing:
            where = path if path is not None else (cls.ARTIFACT.npz if cls.ARTIFACT else cls.__name__)
            raise ArtifactError(f"{where}: expected the arrays {', '.join(missing)} of a {cls.__name__} "
                                f"(written by another auvctl version?); rerun the stage")
        return cls(**{f.name: (_decode(arrays[_key(f)], f.metadata["kind"]) if _key(f) in keys else None)
                      for f in cls._npz_fields()}, **cls._extra_from_npz(arrays, keys, path))

    @classmethod
    def _extra_from_npz(cls, arrays, keys, path=None) -> dict:
        return {}

    @classmethod
    def units(cls) -> dict:
        """{field: (unit, meaning)} of every NPZ field (for documentation and ``auvctl show``)."""
        return {f.name: (f.metadata["unit"], f.metadata["doc"]) for f in cls._npz_fields()}

    def __eq__(self, other):
        if type(other) is not type(self):
            return NotImplemented
        return all(_equal(getattr(self, f.name), getattr(other, f.name)) for f in dataclasses.fields(self))

    __hash__ = None


def prefixed(prefix: str, record: NpzRecord) -> dict:
    """The arrays of ``record`` under the key prefix ``prefix`` (``"mu."``)."""
    return {prefix + k: v for k, v in record.to_npz().items()}


def from_prefixed(cls, arrays, keys, prefix: str, path=None):
    """The ``cls`` record stored under the key prefix ``prefix`` (see :func:`prefixed`)."""
    sub = {k: arrays[prefix + k] for k in cls.npz_keys() if prefix + k in keys}
    try:
        return cls.from_npz(sub, path)
    except ArtifactError as exc:
        raise ArtifactError(f"{exc} (key prefix {prefix!r})") from exc


def group_names(keys, suffix: str) -> list[str]:
    """The prefixes (without their final dot) of the keys that end with ``"." + suffix``, in key order."""
    end = "." + suffix
    return list(dict.fromkeys(k[:-len(end)] for k in keys if k.endswith(end)))
