"""Two run folders side by side (``auvctl diff RUN_A RUN_B``): parameters and headline metrics.

Parameters: the spec sections and the vehicle each run was made from, key by key
(:func:`auvctl.keydiff.changes`, old -> new). They are read from the inputs
record of each artifact (``provenance.pipeline.spec_values`` and
``vehicle_values``); for an artifact written before those were recorded, from the
spec file named in its provenance when that file still hashes to the recorded
spec sha256 (otherwise the run's parameters are reported as not recorded).

Headline metrics, each as recorded in the artifacts (nothing recomputed): the mu
controller's mu upper and lower bound peaks on the true plant and its order; per
analysed controller its order, nominal performance, robust stability and the
robust-performance mu upper and lower bounds; per case and controller the IAE sum,
the largest overshoot and the fin angle and rate limit occupancy (the one
definition: :mod:`auvctl.simulation.metrics`); the working range of the range
search. Every artifact read is verified (:func:`auvctl.artifacts.read_artifact`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from .artifacts import fval, read_artifact
from .errors import ArtifactError
from .keydiff import Change, changes

__all__ = ["MetricRow", "RunDiff", "run_parameters", "headline_metrics", "diff_runs"]

#: manifests read, in pipeline order (the stages whose summaries hold the headline metrics first)
_MANIFESTS = ("linearize", "design_smc", "design_mu", "design_lqr", "analyze", "simulate", "compare", "report",
              "campaign")


@dataclass(frozen=True)
class MetricRow:
    """One headline metric of both runs: name, unit, value in A and in B (NaN where absent)."""

    name: str
    unit: str
    a: float
    b: float

    @property
    def delta(self) -> float:
        """B - A (NaN unless both are finite)."""
        return self.b - self.a if math.isfinite(self.a) and math.isfinite(self.b) else math.nan

    @property
    def relative(self) -> float:
        """(B - A) / |A| (NaN for A = 0 or an undefined delta)."""
        return self.delta / abs(self.a) if math.isfinite(self.delta) and self.a != 0 else math.nan

    def plain(self) -> dict:
        num = lambda v: v if math.isfinite(v) else None
        return {"name": self.name, "unit": self.unit, "a": num(self.a), "b": num(self.b),
                "delta": num(self.delta), "relative": num(self.relative)}


@dataclass(frozen=True)
class RunDiff:
    """Parameters (key-level changes A -> B) and headline metrics of two runs."""

    run_a: Path
    run_b: Path
    parameters: tuple[Change, ...]
    metrics: tuple[MetricRow, ...]
    notes: tuple[str, ...]

    def plain(self) -> dict:
        return {"run_a": str(self.run_a), "run_b": str(self.run_b),
                "parameters": [c.plain() for c in self.parameters],
                "metrics": [m.plain() for m in self.metrics], "notes": list(self.notes)}


def _artifacts(folder: Path) -> dict:
    if not folder.is_dir():
        raise ArtifactError(f"{folder}: not a run folder (no such folder)")
    found = {name: read_artifact(folder / f"{name}.yaml") for name in _MANIFESTS if (folder / f"{name}.yaml").exists()}
    if not found:
        raise ArtifactError(f"{folder}: a folder with no artifact of auvctl's stages (linearize.yaml, ...)")
    return found


def run_parameters(arts: dict, notes: list) -> dict:
    """``{section: value, ..., "(vehicle)": vehicle}`` the artifacts of one run were made from."""
    params, fallback_spec = {}, None
    for name, art in arts.items():
        rec = art.provenance.get("pipeline") or {}
        if "spec_values" in rec:
            for sec, value in rec["spec_values"].items():
                params.setdefault(sec, value)
            if "vehicle_values" in rec:
                params.setdefault("(vehicle)", rec["vehicle_values"])
        elif art.provenance.get("spec") and fallback_spec is None:
            fallback_spec = (name, art.provenance["spec"])
    if fallback_spec is not None and not params:
        name, spec = fallback_spec
        from .spec import load_study
        try:
            study = load_study(spec["path"], allow_external_vehicle=True)
        except Exception:  # noqa: BLE001 - any failure means: the parameters cannot be recovered
            study = None
        if study is not None and study.sha256 == spec["sha256"]:
            params = {**study.spec, "(vehicle)": study.vehicle}
        else:
            notes.append(f"{arts[name].path.parent}: the spec values are not recorded (artifacts of an older "
                         f"auvctl) and {spec['path']} no longer matches the recorded spec; rerun to compare them")
    return params


def _get(summary, *keys):
    for k in keys:
        if not isinstance(summary, dict) or k not in summary:
            return math.nan
        summary = summary[k]
    return fval(summary)


def headline_metrics(arts: dict) -> dict:
    """``{(name, unit): value}`` of the headline metrics of one run (see the module docstring)."""
    out = {}
    if "design_mu" in arts:
        s = arts["design_mu"].summary
        out[("design mu: mu upper bound peak (true plant)", "-")] = _get(s, "mu_true_plant", "mu_upper_bound_peak")
        out[("design mu: mu lower bound peak (true plant)", "-")] = _get(s, "mu_true_plant", "mu_lower_bound_peak")
        out[("design mu: controller order", "states")] = _get(s, "controller_order")
    if "analyze" in arts:
        for ctrl, c in (arts["analyze"].summary.get("controllers") or {}).items():
            out[(f"analyze {ctrl}: order", "states")] = _get(c, "order")
            out[(f"analyze {ctrl}: nominal performance", "-")] = _get(c, "nominal_performance", "value")
            out[(f"analyze {ctrl}: robust stability", "-")] = _get(c, "robust_stability", "value")
            out[(f"analyze {ctrl}: RP mu upper bound peak", "-")] = _get(c, "robust_performance", "mu_upper_bound_peak")
            out[(f"analyze {ctrl}: RP mu lower bound peak", "-")] = _get(c, "robust_performance", "mu_lower_bound_peak")
    if "simulate" in arts:
        from .simulation.metrics import channel_summary, saturation_rows
        s = arts["simulate"].summary
        sat = {(r.case, r.controller): r for r in saturation_rows(s)}
        for case, per in (s.get("cases") or {}).items():
            for ctrl, m in per.items():
                cs = channel_summary(m)
                head = f"case {case} {ctrl}"
                out[(f"{head}: IAE sum", "rad s")] = cs["iae_sum"]
                out[(f"{head}: overshoot (max over channels)", "%")] = cs["overshoot_max_pct"]
                out[(f"{head}: fin at angle limit", "% of time")] = sat[(str(case), str(ctrl))].angle_limit_pct
                out[(f"{head}: fin at rate limit", "% of time")] = sat[(str(case), str(ctrl))].rate_limit_pct
        for ctrl, r in ((s.get("range_search") or {}).get("results") or {}).items():
            out[(f"working range {ctrl}: largest passing amplitude", "rad")] = _get(r, "largest_passing_amplitude_rad")
    return out


def diff_runs(run_a, run_b) -> RunDiff:
    """Compare the run folders ``run_a`` and ``run_b`` (both verified).

    Raises
    ------
    ArtifactError
        A folder is missing or holds no artifact.
    IntegrityError
        An artifact of either run does not verify.
    """
    run_a, run_b = Path(run_a), Path(run_b)
    arts_a, arts_b = _artifacts(run_a), _artifacts(run_b)
    notes = []
    pa, pb = run_parameters(arts_a, notes), run_parameters(arts_b, notes)
    # a section only one run's artifacts read is not a difference of the specs: it is named in a note
    both = [k for k in pa if k in pb and k != "(vehicle)"]
    for name, mine, other in ((run_a, pa, pb), (run_b, pb, pa)):
        only = [k for k in mine if k not in other]
        if only:
            notes.append(f"recorded in {name} only (the other run has no artifact that reads them): "
                         + ", ".join(only))
    params = changes({k: pa[k] for k in both}, {k: pb[k] for k in both})
    if "(vehicle)" in pa and "(vehicle)" in pb:
        params += [Change(f"(vehicle) {c.key}", c.old, c.new) for c in changes(pa["(vehicle)"], pb["(vehicle)"])]
    ma, mb = headline_metrics(arts_a), headline_metrics(arts_b)
    keys = list(ma) + [k for k in mb if k not in ma]
    rows = tuple(MetricRow(name, unit, ma.get((name, unit), math.nan), mb.get((name, unit), math.nan))
                 for name, unit in keys)
    return RunDiff(run_a, run_b, tuple(params), rows, tuple(notes))
