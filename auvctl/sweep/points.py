"""The design points of a sweep: its parameters, a grid or a Latin hypercube, each point's overrides.

A parameter names one number of a design section by its key path (``design_smc.rho``,
``design_mu.performance_bound.log10_corner_freq``, ``design_smc.Q_diagonal[2]``: an item
of a list); the section says which controller it tunes (:data:`SECTION_CONTROLLER`). The
points of a controller vary its own parameters only, the others keep the study's values,
so a sweep of SMC and mu parameters makes ``n_smc + n_mu`` points, not their product.

- ``method: grid``: every combination of each parameter's values (``values``, or
  ``points`` values over ``range`` spaced evenly on a ``lin`` or ``log`` scale);
- ``method: latin_hypercube``: ``samples`` points per controller from
  :class:`scipy.stats.qmc.LatinHypercube` (McKay, Beckman & Conover 1979) with the
  generator ``numpy.random.default_rng([seed, k])`` (k: the controller's position in
  ``sweep.controllers``), so the sample is the same for a seed on every run; a unit
  coordinate ``u`` maps to ``lo + u (hi - lo)`` (``lin``), ``lo (hi / lo)^u`` (``log``), or
  the ``floor(u n)``-th of ``n`` listed ``values``. Sampled values are rounded to 6
  significant digits (what sweep.yaml shows is what was run).

A point's id is ``<controller>-<first 10 hex digits of the sha256 of its values>``: the same
values give the same id, hence the same folder ``sweep/<id>/``, whatever the method or the
other points (so a sweep that gains points keeps the folders of the points it had).
"""

from __future__ import annotations

import copy
import itertools
import math
import re
from dataclasses import dataclass

import numpy as np

from ..artifacts import canonical_hash

__all__ = ["SECTION_CONTROLLER", "Parameter", "Point", "parse_key", "parameters", "sweep_points", "point_id",
           "point_overrides", "value_overrides", "unit_point", "study_value"]

#: the design sections a sweep parameter may belong to, and the controller each tunes
SECTION_CONTROLLER = {"design_smc": "smc", "design_mu": "mu", "design_lqr": "lqr"}
_KEY = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*)*)(?:\[(\d{1,4})\])?$")


def parse_key(key: str) -> tuple[tuple, int | None] | None:
    """(the key's parts, the list index or None), or None when ``key`` is not a key path.

    >>> parse_key("design_smc.Q_diagonal[2]")
    (('design_smc', 'Q_diagonal'), 2)
    """
    m = _KEY.match(key)
    if not m:
        return None
    return tuple(m.group(1).split(".")), (int(m.group(2)) if m.group(2) is not None else None)


@dataclass(frozen=True)
class Parameter:
    key: str
    controller: str
    parts: tuple
    index: int | None
    values: tuple | None
    range: tuple | None
    scale: str
    points: int | None
    integer: bool = False

    def grid(self) -> list:
        """The values of a grid over this parameter."""
        if self.values is not None:
            return [int(round(v)) if self.integer else v for v in self.values]
        lo, hi = self.range
        u = np.linspace(0.0, 1.0, self.points)
        return [_round(v, self.integer) for v in self._map(u)]

    def _map(self, u) -> np.ndarray:
        lo, hi = self.range
        return lo * (hi / lo) ** u if self.scale == "log" else lo + u * (hi - lo)

    def sample(self, u) -> list:
        """Values at the unit coordinates ``u`` (Latin hypercube)."""
        if self.values is not None:
            n = len(self.values)
            picked = [self.values[min(int(math.floor(x * n)), n - 1)] for x in u]
            return [int(round(v)) if self.integer else v for v in picked]
        return [_round(v, self.integer) for v in self._map(np.asarray(u, float))]


def _round(v, integer: bool):
    """An integer setting as int (its values are checked integral); any other value to 6 significant digits."""
    return int(round(float(v))) if integer else float(f"{float(v):.6g}")


@dataclass(frozen=True)
class Point:
    """One design point: its id, the controller it tunes, its values by parameter key (spec order)."""

    id: str
    controller: str
    values: dict


def parameters(sweep: dict, integer_keys=()) -> list[Parameter]:
    """The validated ``sweep`` section's parameters (``integer_keys``: keys of integer or numeric-choice settings)."""
    out = []
    for p in sweep["parameters"]:
        parts, index = parse_key(p["key"])
        out.append(Parameter(p["key"], SECTION_CONTROLLER[parts[0]], parts, index,
                             None if p.get("values") is None else tuple(p["values"]),
                             None if p.get("range") is None else tuple(p["range"]), p.get("scale") or "lin",
                             p.get("points"), p["key"] in integer_keys))
    return out


def point_id(controller: str, values: dict) -> str:
    return f"{controller}-{canonical_hash({'controller': controller, 'values': values})[:10]}"


def sweep_points(sweep: dict, integer_keys=()) -> list[Point]:
    """Every point of the sweep, controller by controller in ``sweep.controllers`` order (duplicates once)."""
    params = parameters(sweep, integer_keys)
    points, seen = [], set()
    for k, c in enumerate(sweep["controllers"]):
        mine = [p for p in params if p.controller == c]
        if not mine:
            continue
        if sweep["method"] == "grid":
            combos = itertools.product(*(p.grid() for p in mine))
        else:
            from scipy.stats import qmc
            u = qmc.LatinHypercube(d=len(mine), rng=np.random.default_rng([int(sweep["seed"]), k])).random(
                int(sweep["samples"]))
            cols = [p.sample(u[:, j]) for j, p in enumerate(mine)]
            combos = zip(*cols)
        for combo in combos:
            values = {p.key: v for p, v in zip(mine, combo)}
            pid = point_id(c, values)
            if pid not in seen:
                seen.add(pid)
                points.append(Point(pid, c, values))
    return points


def study_value(spec: dict, key: str):
    """The value of ``key`` in the validated study ``spec`` (None where it is unset)."""
    parts, index = parse_key(key)
    node = spec
    for part in parts:
        node = (node or {}).get(part)
    if index is not None:
        node = node[index] if isinstance(node, list) and index < len(node) else None
    return node


def point_overrides(spec: dict, point: Point, range_search: bool) -> dict:
    """The overrides of a point ({section: nested mapping}, for :func:`auvctl.overrides.deep_merge`
    into the validated study ``spec``): its values in their design sections, and in ``simulate``
    the point's controller alone (``controllers: [<controller>]``: the others' designs are the
    study's, their runs would repeat the study's) and ``range_search: null`` unless ``range_search``.

    A study whose design_mu reads ``simulate`` (``weights: actuator_aware``) therefore designs mu
    again at every point (its inputs differ from the study's), also at the SMC points.
    """
    out = value_overrides(spec, point.values)
    if spec.get("simulate") is not None:
        out["simulate"] = {"controllers": [point.controller]}
        if not range_search and spec["simulate"].get("range_search") is not None:
            out["simulate"]["range_search"] = None
    return out


def value_overrides(spec: dict, values: dict) -> dict:
    """``values`` (by key path) as overrides {section: nested mapping}; a list item replaces that item only."""
    out: dict = {}
    for key, value in values.items():
        parts, index = parse_key(key)
        node = out
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        if index is None:
            node[parts[-1]] = value
        else:
            if parts[-1] not in node:
                node[parts[-1]] = copy.deepcopy(study_value(spec, ".".join(parts)))
            node[parts[-1]][index] = value
    return out


def unit_point(params: list[Parameter], controller: str, u) -> Point:
    """The point of ``controller`` at unit coordinates ``u`` (one per parameter of ``params``, the
    controller's own, in spec order), mapped as a Latin hypercube coordinate is."""
    values = {p.key: p.sample([float(x)])[0] for p, x in zip(params, u)}
    return Point(point_id(controller, values), controller, values)
