"""What ``auvctl check`` adds to loading a spec: line numbers and plausibility warnings.

- Line numbers: the YAML key path of a :class:`~auvctl.errors.SpecError`
  (``simulate.scenarios[0].duration``) is mapped to the line of that key in the
  file, from the node marks of :func:`yaml.compose` (libyaml's parser where
  available). The file is composed a second time only when there are errors.
- Plausibility warnings: values the schema accepts but that are probably not
  what was meant, each with its key path and line. Warnings do not make a spec
  invalid; ``auvctl check --strict`` fails on them.

  * an angle in rad above pi/2 that is a whole number (``3`` for theta: degrees
    meant? beyond pi it is an error with the same hint, :mod:`auvctl.schema`);
  * a fin angle or rate limit in degrees below pi/2 (radians meant?);
  * a ramp or step that ends after its scenario, a steady-state window longer
    than the scenario.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import yaml

from . import schema as s

__all__ = ["key_lines", "file_key_lines", "line_of", "SpecWarning", "plausibility_warnings"]

_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_MAX_DEPTH = 64


def key_lines(text: str) -> dict[str, int]:
    """``{key path: 1-based line}`` of every mapping key and list item of a YAML document.

    Paths are written as the spec errors write them: ``a.b[2].c``. A document that
    does not compose gives ``{}``.
    """
    try:
        root = yaml.compose(text, Loader=_LOADER)
    except (yaml.YAMLError, RecursionError):
        return {}
    out: dict[str, int] = {}
    stack = [(root, "", 0)]
    while stack:
        node, path, depth = stack.pop()
        if depth > _MAX_DEPTH:  # an alias cycle or absurd nesting (spec files are bounded anyway)
            continue
        if isinstance(node, yaml.MappingNode):
            for key_node, value_node in node.value:
                key = f"{path}.{key_node.value}" if path else str(key_node.value)
                out.setdefault(key, key_node.start_mark.line + 1)
                stack.append((value_node, key, depth + 1))
        elif isinstance(node, yaml.SequenceNode):
            for i, item in enumerate(node.value):
                key = f"{path}[{i}]"
                out.setdefault(key, item.start_mark.line + 1)
                stack.append((item, key, depth + 1))
    return out


_PARENT = re.compile(r"(\.[^.\[\]]+|\[\d+\])$")


def line_of(lines: dict[str, int], key: str) -> int | None:
    """The line of ``key``, else of its nearest enclosing key that is in the file (a missing key:
    its parent's line); None for keys that are not paths (``(file)``, ``(vehicle) fins[]``...)."""
    if not key or key.startswith("(") or key.startswith("line "):
        return None
    while key:
        if key in lines:
            return lines[key]
        shorter = _PARENT.sub("", key)
        if shorter == key:
            return None
        key = shorter
    return None


def file_key_lines(path) -> dict[str, int]:
    """:func:`key_lines` of a spec file ({} if it cannot be read as a bounded spec file)."""
    from .errors import SpecError
    from .yaml_file import _read_bounded
    try:
        return key_lines(_read_bounded(Path(path)).decode("utf-8"))
    except (SpecError, UnicodeDecodeError, OSError):
        return {}


@dataclass(frozen=True)
class SpecWarning:
    """A value that is valid but probably not meant: file, key path, message."""

    path: str
    key: str
    message: str

    def text(self, line: int | None = None) -> str:
        where = f"{self.path}:{line}" if line else self.path
        return f"{where}: {self.key}: {self.message}"


def _numbers(node, value, path):
    """(key path, schema Number, value) of every number of a validated document."""
    inner = node.node if isinstance(node, s.Optional) else node
    if value is None:
        return
    if isinstance(inner, s.Record) and isinstance(value, dict):
        for key, child in inner.fields.items():
            yield from _numbers(child, value.get(key), f"{path}.{key}" if path else key)
    elif isinstance(inner, s.MapOf) and isinstance(value, dict):
        for key, item in value.items():
            yield from _numbers(inner.value, item, f"{path}.{key}")
    elif isinstance(inner, s.ListOf) and isinstance(value, list):
        for i, item in enumerate(value):
            yield from _numbers(inner.item, item, f"{path}[{i}]")
    elif isinstance(inner, s.Vector) and isinstance(value, list):
        item = inner._item()
        for i, v in enumerate(value):
            yield path + f"[{i}]", item, v
    elif isinstance(inner, s.Number) and isinstance(value, (int, float)):
        yield path, inner, value


def _unit_warnings(schema_node, doc, file, out):
    for key, node, v in _numbers(schema_node, doc, ""):
        if node.unit == "rad" and abs(v) > math.pi / 2 and float(v).is_integer():
            out.append(SpecWarning(file, key, f"{v:g} rad = {math.degrees(v):.0f} deg: degrees meant? the unit is rad"))
        if node.unit in ("deg", "deg/s") and "limit" in node.doc and 0 < v <= math.pi / 2:
            out.append(SpecWarning(file, key, f"{v:g} {node.unit} is a very small fin limit: radians meant? "
                                              f"the unit is {node.unit}"))


def _scenario_warnings(study, out):
    sim = study.spec.get("simulate")
    if not sim:
        return
    file = str(study.path)
    for i, sc in enumerate(sim["scenarios"]):
        where = f"simulate.scenarios[{i}]"
        T = sc["duration"]
        if sim["final_window"] > T:
            out.append(SpecWarning(file, "simulate.final_window", f"{sim['final_window']:g} s is longer than "
                                   f"scenario {sc['name']} ({T:g} s): its steady-state error covers the whole run"))
        for ch, r in sc["references"].items():
            if r["kind"] == "ramp":
                end = r["start"] + abs(r["amplitude"]) / r["rate"]
            elif r["kind"] == "step":
                end = r["time"]
            else:
                end = r["times"][-1] if r["times"] else 0.0
            if end >= T:
                out.append(SpecWarning(file, f"{where}.references.{ch}",
                                       f"the {r['kind']} ends at {end:g} s, at or after the end of the scenario "
                                       f"({where}.duration = {T:g} s): the response to it is not seen"))


def plausibility_warnings(study) -> list[SpecWarning]:
    """Every plausibility warning of a loaded (valid) :class:`auvctl.spec.Study`, study first, then vehicle."""
    from .spec import STUDY_SCHEMA, VEHICLE_SCHEMA
    out: list[SpecWarning] = []
    _unit_warnings(STUDY_SCHEMA, study.spec, str(study.path), out)
    _scenario_warnings(study, out)
    _unit_warnings(VEHICLE_SCHEMA, study.vehicle, str(study.vehicle_path), out)
    return out
