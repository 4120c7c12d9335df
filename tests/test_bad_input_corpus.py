"""The bad-input corpus: every spec key, broken four ways, through the real CLI.

Generated from the schemas (auvctl.spec STUDY_SCHEMA and VEHICLE_SCHEMA, nodes of
auvctl.schema): for every key of a study spec and of a vehicle spec (every record field,
list item [0], mapping entry) the corpus holds

- a wrong type (a text for a number, a number for a text, a list for a mapping, ...),
- a non-finite value (.nan; for vectors and matrices in the first element) for numeric keys,
- an out-of-range value (past the schema's bound, a text past its length or rule, a list
  past its length, an unknown option, an unknown key in a mapping),
- a deletion, where the key is required.

Each case must exit 1 through ``auvctl check`` with one ``Error:`` message that names the
file and the key, without a traceback; a sample also goes through ``auvctl linearize``,
which must write nothing. The expected outcome is the schema's own contract (each node's
``expected()``), so the corpus follows the schema when it changes.
"""

from __future__ import annotations

import copy
import math
import re
from pathlib import Path

import pytest
import yaml
from click.testing import CliRunner

from auvctl import schema as s
from auvctl.cli import main
from auvctl.spec import STUDY_SCHEMA, VEHICLE_SCHEMA, builtin_spec_path

BASE = {"study": yaml.safe_load(builtin_spec_path("study").read_text()),
        "vehicle": yaml.safe_load(builtin_spec_path("nps_auv2").read_text())}
# the default study has no sweep section: a valid one (auvctl sweep's), so that the corpus reaches its keys
BASE["study"]["sweep"] = {"controllers": ["smc"], "parameters": [{"key": "design_smc.rho", "values": [0.1, 0.3]}],
                          "objectives": [{"metric": "case_A.iae_sum", "goal": "min"}],
                          "constraints": [{"metric": "case_A.angle_limit_fraction", "max": 0.0}],
                          "search": {"method": "differential_evolution"}}  # its optional search, for its keys
# the optional robustness section, absent from the built-in study, so that its keys are broken from a valid base
BASE["study"]["robustness"] = {"parameters": [{"name": "hull.Muw", "relative": 0.3}],
                               "nonlinear": {"scenarios": ["A"],
                                             "pass_criteria": {"steady_state_error_max": 0.05, "peak_error_max": 0.12}}}
# the optional schedule section (examples/10_gain_schedule has one), so that its keys are broken from a valid base
BASE["study"]["schedule"] = {"speeds": [2.0, 3.0], "pitch": [0.0, 0.0]}
# the optional mission section (examples/10_gain_schedule's form), with a depth profile so that its keys are reached
BASE["study"]["mission"] = {"duration": 60.0, "waypoints": [[100.0, 0.0]],
                            "depth_profile": {"times": [0.0, 30.0], "values": [0.0, 5.0]},
                            "speed": {"start": 1.5, "target": 3.0, "ramp_time": 20.0}}
FILES = {"study": "study.yaml", "vehicle": "nps_auv2.yaml"}
DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)

#: a valid key for a mapping that is empty in the base specs
MAP_KEYS = {"operating_point.fins": "stern_top", "simulate.scenarios[0].perturbations": "Muw"}


def _default_for(node):
    """A valid value to create an absent optional container with."""
    if isinstance(node, s.Optional):
        if node.default is not None:
            return copy.deepcopy(node.default)
        node = node.node
    if isinstance(node, (s.Record, s.MapOf)):
        return {}
    return None


def _walk(node, path, steps):
    """Yield (path, node, steps, required) for every key; steps = [(container kind, key, node)]."""
    inner = node.node if isinstance(node, s.Optional) else node
    if path:
        yield path, inner, steps, not isinstance(node, s.Optional)
    if isinstance(inner, s.Record):
        for key, child in inner.fields.items():
            yield from _walk(child, f"{path}.{key}" if path else key, steps + [("key", key, child)])
    elif isinstance(inner, s.ListOf) and isinstance(inner.item, s.Record):
        yield from _walk(inner.item, f"{path}[0]", steps + [("index", 0, inner.item)])
    elif isinstance(inner, s.MapOf) and isinstance(inner.value, s.Record):
        yield from _walk(inner.value, f"{path}.<key>", steps + [("map", path, inner.value)])


def _parent(doc, steps, base_name):
    """The container holding the last step (absent optional containers created valid)."""
    cur = doc
    for kind, key, node in steps[:-1]:
        if kind == "key":
            if cur.get(key) is None:
                cur[key] = _default_for(node)
            cur = cur[key]
        elif kind == "index":
            cur = cur[0]
        else:
            if not cur:
                name = MAP_KEYS[key]
                cur[name] = {}
            cur = cur[next(iter(cur))]
    return cur


def _last_key(parent, steps):
    kind, key, _ = steps[-1]
    if kind == "key":
        return key
    if kind == "index":
        return 0
    if not parent:
        parent[MAP_KEYS[key]] = {}
    return next(iter(parent))


def _real_path(path, parent_keys):
    """The key path with the mapping entries that were used."""
    for placeholder, key in parent_keys:
        path = path.replace("<key>", key, 1)
    return path


def _numeric(node):
    return isinstance(node, (s.Number, s.Integer, s.Vector, s.Matrix))


def _bad_number(node):
    """A value past the bound of a Number/Integer node."""
    lo, hi = (node._bounds() if isinstance(node, s.Number) else (node.minimum, node.maximum))
    if hi is not None:
        return hi * 10 + 1 if isinstance(node, s.Number) else hi + 1
    return lo - 1 if isinstance(node, s.Integer) else (lo - abs(lo) - 1.0)


def _mutations(node, value, required):
    """(label, new value or DELETE) for one key."""
    out = []
    wrong = {s.Text: 12345, s.Choice: {"not": "an option"}, s.Record: ["a list"], s.MapOf: ["a list"],
             s.Partial: ["a list"]}
    out.append(("wrong-type", next((v for t, v in wrong.items() if isinstance(node, t)), "not-a-value")))
    if isinstance(node, (s.Number, s.Integer)):
        out.append(("non-finite", math.nan))
        out.append(("out-of-range", _bad_number(node)))
    elif isinstance(node, s.Vector):
        n = node.length or (len(value) if isinstance(value, list) and value else 1)
        out.append(("non-finite", [math.nan] + [0.0] * (n - 1)))
        item = node._item()
        out.append(("out-of-range", [_bad_number(item)] + [0.0] * (n - 1)))
    elif isinstance(node, s.Matrix):
        out.append(("non-finite", [[math.nan, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]))
        big = (node.maximum or s.DEFAULT_MAGNITUDE) * 10
        out.append(("out-of-range", [[big, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]))
    elif isinstance(node, s.AnyOf):   # a number or a list: the first option's bound
        out.append(("non-finite", math.nan))
        out.append(("out-of-range", _bad_number(node.options[0])))
    elif isinstance(node, s.Text):
        out.append(("out-of-range", "x" * (node.max_length + 1)))
    elif isinstance(node, s.Choice):
        out.append(("out-of-range", "no-such-option"))
    elif isinstance(node, s.ListOf):
        item = value[0] if isinstance(value, list) and value else "x"
        out.append(("out-of-range", [copy.deepcopy(item)] * (node.max_length + 1)))
    elif isinstance(node, s.MapOf):
        out.append(("out-of-range", {f"k{i}": 0.0 for i in range(node.max_items + 1)}))
    elif isinstance(node, (s.Record, s.Partial)):  # a partial record (an override) refuses unknown keys too
        out.append(("out-of-range", {**(value if isinstance(value, dict) else {}), "no_such_key_zz": 1}))
    if required:
        out.append(("deletion", "DELETE"))
    return out


def _corpus():
    cases = []
    for spec, schema in (("study", STUDY_SCHEMA), ("vehicle", VEHICLE_SCHEMA)):
        for path, node, steps, required in _walk(schema, "", []):
            doc = copy.deepcopy(BASE[spec])
            parent = _parent(doc, steps, spec)
            key = _last_key(parent, steps)
            used = [(None, k) for k in _map_keys_used(doc, steps)]
            real = _real_path(path, used)
            value = parent.get(key) if isinstance(parent, dict) else parent[key]
            required = required and steps[-1][0] == "key"  # a list item or mapping entry is not a required key
            for label, bad in _mutations(node, value, required):
                cases.append(pytest.param(spec, steps, bad, real, id=f"{spec}:{real}:{label}"))
    return cases


def _map_keys_used(doc, steps):
    keys, cur = [], doc
    for kind, key, node in steps[:-1]:
        if kind == "key":
            cur = cur[key] if cur.get(key) is not None else _default_for(node)
        elif kind == "index":
            cur = cur[0]
        else:
            name = next(iter(cur)) if cur else MAP_KEYS[key]
            keys.append(name)
            cur = cur.get(name, {})
    kind, key, _ = steps[-1]
    if kind == "map":
        keys.append(next(iter(cur)) if cur else MAP_KEYS[key])
    return keys


CORPUS = _corpus()


def _write(tmp_path, spec, steps, bad):
    docs = copy.deepcopy(BASE)
    parent = _parent(docs[spec], steps, spec)
    key = _last_key(parent, steps)
    if bad == "DELETE":
        del parent[key]
    else:
        parent[key] = bad
    for name, doc in docs.items():
        (tmp_path / FILES[name]).write_text(yaml.dump(doc, Dumper=DUMPER, sort_keys=False))
    return tmp_path / FILES["study"], tmp_path / FILES[spec]


def _assert_refused(res, file, key):
    assert res.exit_code == 1, res.output
    assert "Traceback" not in res.output and res.exception is None or isinstance(res.exception, SystemExit)
    assert res.output.startswith("Error: "), res.output
    # `check` writes FILE:LINE: where the key has a line (tests/test_cli_check.py tests the lines)
    out = re.sub(rf"({re.escape(str(file))}):\d+: ", r"\1: ", res.output)
    assert f"{file}: {key}" in out or (f"{file}: " in out and key in out), res.output


def test_corpus_covers_every_key():
    # every key of the spec reference (schema.describe, the independent flattening behind
    # docs/spec-reference.md) has its cases; numeric keys all four, required keys a deletion
    by_key = {}
    for p in CORPUS:
        spec_key, label = p.id.rsplit(":", 1)
        by_key.setdefault(spec_key, set()).add(label)
    for spec, schema in (("study", STUDY_SCHEMA), ("vehicle", VEHICLE_SCHEMA)):
        for path, expected, unit, doc in s.describe(schema):
            # a named entry (variants.<name>) is broken in the base spec's first entry of that mapping
            first = next(iter(BASE[spec].get("variants") or {"-": 0}))
            named = path.replace("[i]", "[0]").replace("variants.<name>", f"variants.{first}")
            labels = by_key.get(f"{spec}:{named}")
            assert labels and "wrong-type" in labels, (spec, path)
            if not expected.startswith("true or false"):  # a boolean has no range
                assert "out-of-range" in labels, (spec, path)
            if expected.startswith(("a finite number", "an integer", "a list of 3 finite", "a list of finite")):
                assert "non-finite" in labels, (spec, path)
            if not expected.endswith("(optional)") and "[i]" not in path.rsplit(".", 1)[-1]:
                assert "deletion" in labels, (spec, path)
    assert len(CORPUS) > 500


@pytest.mark.parametrize("spec, steps, bad, key", CORPUS)
def test_check_refuses(tmp_path, spec, steps, bad, key):
    study, file = _write(tmp_path, spec, steps, bad)
    res = CliRunner().invoke(main, ["check", str(study)])
    _assert_refused(res, file, key)


@pytest.mark.parametrize("spec, steps, bad, key", CORPUS[::23])
def test_linearize_refuses_and_writes_nothing(tmp_path, spec, steps, bad, key):
    study, file = _write(tmp_path, spec, steps, bad)
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["linearize", str(study), "-o", str(out)])
    _assert_refused(res, file, key)
    assert not out.exists()
