"""Cross-field checks of a study's ``sweep`` section (called by :func:`auvctl.spec.load_study`).

The schema (:data:`auvctl.spec.STUDY_SCHEMA`, key ``sweep``) checks each key's type; these
checks need the rest of the spec: each parameter's key must name a number of a design
section (walked in that section's schema), its values and range ends must be values that
key accepts (checked by the key's own schema node, reported at the sweep's key path), and
the objectives and constraints must name metrics the points will have. A combination of
values that the merged spec refuses (a cross-field rule of the design section) is not
found here: that point is recorded as failed with the error (auvctl.stages.sweep).
"""

from __future__ import annotations

from .. import schema as s
from ..errors import SpecError
from .metrics import check_metric_name, metric_case
from .points import SECTION_CONTROLLER, parse_key, sweep_points

__all__ = ["MAX_SWEEP_POINTS", "leaf_node", "check_sweep", "integer_keys"]

#: most design points of a sweep (all controllers)
MAX_SWEEP_POINTS = 5000


def _unwrap(node):
    return node.node if isinstance(node, s.Optional) else node


def leaf_node(section_nodes: dict, key: str):
    """(the schema node of the number ``key`` names, None) or (None, the expected text)."""
    parsed = parse_key(key) if isinstance(key, str) else None
    sections = ", ".join(f"{k}." for k in SECTION_CONTROLLER)
    if parsed is None or parsed[0][0] not in SECTION_CONTROLLER or len(parsed[0]) < 2:
        return None, f"a key path of a number in a design section (starting with {sections} e.g. design_smc.rho)"
    parts, index = parsed
    node = _unwrap(section_nodes[parts[0]])
    for k, part in enumerate(parts[1:], 1):
        if not isinstance(node, s.Record) or part not in node.fields:
            where = ".".join(parts[:k])
            allowed = ", ".join(node.fields) if isinstance(node, s.Record) else "none: not a mapping"
            return None, f"a key path of a number in a design section ({where} has the keys {allowed})"
        node = _unwrap(node.fields[part])
    if index is not None:
        if not isinstance(node, s.Vector):
            return None, f"a key path of a number ({'.'.join(parts)} is not a list of numbers: no [index])"
        node = node._item()
    if isinstance(node, s.Choice) and not any(isinstance(o, (int, float)) and not isinstance(o, bool)
                                              for o in node.options):
        return None, f"a key path of a number in a design section ({'.'.join(parts)} is a choice of texts)"
    if not isinstance(node, (s.Number, s.Integer, s.Choice)):
        what = "a list: name one item, e.g. [0]" if isinstance(node, s.Vector) else "not a number"
        return None, f"a key path of a number in a design section ({'.'.join(parts)} is {what})"
    return node, None


def integer_keys(sweep: dict, section_nodes: dict) -> tuple:
    """The parameter keys of ``sweep`` whose setting is an integer."""
    return tuple(p["key"] for p in sweep["parameters"]
                 if isinstance(leaf_node(section_nodes, p["key"])[0], (s.Integer, s.Choice)))


def check_sweep(spec: dict, section_nodes: dict, path, errors: list) -> None:
    """Append the cross-field errors of ``spec['sweep']`` to ``errors`` (every one, with its key path)."""
    E = lambda *a, **kw: errors.append(SpecError(path, *a, **kw))
    sw = spec["sweep"]
    n0 = len(errors)
    keys, tuned, bad_key = {}, set(), False
    for i, p in enumerate(sw["parameters"]):
        where = f"sweep.parameters[{i}]"
        node, problem = leaf_node(section_nodes, p["key"])
        if problem:
            E(f"{where}.key", problem, s._show(p["key"]))
            bad_key = True
            continue
        section = parse_key(p["key"])[0][0]
        controller = SECTION_CONTROLLER[section]
        tuned.add(controller)
        if p["key"] in keys:
            E(f"{where}.key", f"a key not listed before (sweep.parameters[{keys[p['key']]}])", s._show(p["key"]))
        keys.setdefault(p["key"], i)
        if spec.get(section) is None:
            E(f"{where}.key", f"a key of a section the study has (add a {section} section)", s._show(p["key"]))
        if controller not in sw["controllers"]:
            E(f"{where}.key", f"a key of a controller in sweep.controllers ({', '.join(sw['controllers'])}; "
                              f"{section} tunes {controller})", s._show(p["key"]))
        if (p["values"] is None) == (p["range"] is None):
            E(where, "either values or range (one of them)",
              "both" if p["values"] is not None else "neither")
            continue
        if p["values"] is not None:
            whole = isinstance(node, (s.Integer, s.Choice))  # the sweep reads numbers: 2.0 is the setting 2
            for j, v in enumerate(p["values"]):
                v = int(v) if whole and float(v).is_integer() else v
                s.collect(errors, node.check, v, f"{where}.values[{j}]", path)
            if p["points"] is not None:
                E(f"{where}.points", "no points with values (points spaces a range)", s._show(p["points"]))
            continue
        if isinstance(node, (s.Integer, s.Choice)):
            what = "an integer setting" if isinstance(node, s.Integer) else "a choice of " + ", ".join(
                repr(o) for o in node.options)
            E(f"{where}.range", f"values (a list: {p['key']} is {what})", "a range")
            continue
        lo, hi = p["range"]
        for j, v in enumerate((lo, hi)):
            s.collect(errors, node.check, v, f"{where}.range[{j}]", path)
        if hi <= lo:
            E(f"{where}.range[1]", f"> range[0] = {lo:g}", s._show(hi))
        if p["scale"] == "log" and lo <= 0:
            E(f"{where}.range[0]", "> 0 (scale: log)", s._show(lo))
        if sw["method"] == "grid" and p["points"] is None:
            E(f"{where}.points", "the number of grid values over the range (method: grid)", "nothing (key missing)")
    for k, c in enumerate(sw["controllers"]):
        if c == "lqr" and spec.get("design_lqr") is None:
            E(f"sweep.controllers[{k}]", "a controller with a design section in the spec (add design_lqr)", "'lqr'")
        if c not in tuned and not bad_key:
            E(f"sweep.controllers[{k}]", "a controller that a parameter tunes (a key of its design section)",
              s._show(c))
    if sw["method"] == "latin_hypercube" and sw["samples"] is None:
        E("sweep.samples", "the number of points per controller (method: latin_hypercube)", "nothing (key missing)")
    if sw["method"] == "grid" and sw["samples"] is not None:
        E("sweep.samples", "no samples with method: grid (the grid sets the points)", s._show(sw["samples"]))
    sim = spec.get("simulate")
    for name, items in (("objectives", sw["objectives"]), ("constraints", sw["constraints"])):
        for i, o in enumerate(items):
            where = f"sweep.{name}[{i}]"
            problem = check_metric_name(o["metric"])
            if problem:
                E(f"{where}.metric", problem, s._show(o["metric"]))
                continue
            if metric_case(o["metric"]) and sim is None:
                E(f"{where}.metric", "a metric the study computes (case metrics need a simulate section)",
                  s._show(o["metric"]))
            if o["metric"] == "range" and not (sw["range_search"] and sim and sim.get("range_search")):
                E(f"{where}.metric", "a metric the points compute (range needs sweep.range_search: true and a "
                                     "simulate.range_search)", "'range'")
            if name == "constraints" and o["max"] is None and o["min"] is None:
                E(where, "a bound: max, min or both", "neither")
    if sim is not None:
        for k, c in enumerate(sw["controllers"]):
            if c not in sim["controllers"]:
                E(f"sweep.controllers[{k}]", "a controller of simulate.controllers (its points are simulated "
                                             "as the study's)", s._show(c))
    search = sw.get("search")
    if search is not None and search.get("controllers") is not None:
        for k, c in enumerate(search["controllers"]):
            if c not in sw["controllers"]:
                E(f"sweep.search.controllers[{k}]", f"a controller of sweep.controllers ({', '.join(sw['controllers'])})",
                  s._show(c))
    if len(errors) == n0:
        n = len(sweep_points(sw, integer_keys(sw, section_nodes)))
        m = 0
        if search is not None:
            from .search import evaluation_bound
            for c in search.get("controllers") or sw["controllers"]:
                dim = sum(SECTION_CONTROLLER[parse_key(p["key"])[0][0]] == c for p in sw["parameters"])
                m += evaluation_bound(search, dim) if dim else 0
        if n + m > MAX_SWEEP_POINTS:
            E("sweep", f"at most {MAX_SWEEP_POINTS} design points (sampled, and at most (search.maxiter + 1) x "
                       f"max(5, search.popsize x parameters) searched per controller)",
              f"{n} sampled + up to {m} searched")
