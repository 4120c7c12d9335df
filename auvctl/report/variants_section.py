"""Report chapter "Variants beside the study", from the ``variants`` artifact (nothing is computed here).

Every number comes from ``variants.yaml``, written by the ``variants`` stage
(:mod:`auvctl.stages.variants`), which read it from the artifacts of the study's and
each variant's run folder. This module orders the rows (the study's first), leaves
out the rows of a variant whose design is the study's own (marked
``same_design_as_study``: the same controller), formats the cells, marks each mu
number with its bound (the cell's class and its column heading), and draws the case bars (:mod:`auvctl.report.variants_figure`).
"""

from __future__ import annotations

import math

from .. import contract
from ..artifacts import fval
from ..variant_records import FinBiasNumbers, RangeNumbers, VariantRow, VariantsSummary
from .section import RunData, Section
from .variants_figure import case_bars

__all__ = ["SECTION", "variants_context"]

SECTION_TITLE = "Variants beside the study"
#: the cases of the table, the comparison's roles (auvctl.comparison.case_roles)
CASES = ("A", "B", "C")


def _num(v, spec=".3g") -> str:
    x = fval(v)
    return "n/a" if not math.isfinite(x) else format(x + 0.0, spec)


def _pct(v, spec=".3g") -> str:
    x = fval(v)
    return "n/a" if not math.isfinite(x) else format(100.0 * x + 0.0, spec)


def _mu(v) -> str | None:
    """A mu bound for a cell whose class and column heading name the bound (None: not computed)."""
    x = fval(v)
    return None if not math.isfinite(x) else format(x + 0.0, ".4g")


def _range(r: RangeNumbers | None) -> str:
    if r is None or r.largest_passing_rad is None:
        return "n/a" if r is None else "none passed"
    lo, hi = r.largest_passing_rad, r.smallest_failing_rad
    return f"{_num(lo, '.4g')} (fails at {_num(hi, '.4g')})" if hi is not None else f"{_num(lo, '.4g')} (the largest tried)"


def _horizons(rows) -> list[str]:
    """The fin-bias horizons [s] of the rows (the analysis's), in increasing order."""
    found = {h for r in rows if r.fin_bias is not None for h in r.fin_bias.error_at_s}
    return sorted(found, key=fval)


def _fin_bias(fb: FinBiasNumbers | None, horizons) -> tuple[list[str], str]:
    """(heading error at each horizon, time after which every attitude error stays within 0.01 rad) as text."""
    if fb is None or not fb.error_at_s:
        return ["n/a"] * len(horizons), "n/a"
    errors = [_num(fb.error_at_s.get(h), ".2g") for h in horizons]
    t = fval(fb.time_within_0p01_rad_s)
    last = horizons[-1] if horizons else "n/a"
    within = f"never in {_num(last, 'g')} s" if math.isnan(t) else "at once (0)" if t == 0 else _num(t, ".3g")
    return errors, within


def _row(r: VariantRow, shown_cases, horizons) -> dict:
    cases = []
    for c in shown_cases:
        m = r.cases.get(c)
        cases.append({"iae": _num(m.iae_sum, ".3g") if m else "n/a",
                      "overshoot": _num(m.overshoot_max_pct, ".3g") if m else "n/a",
                      "limits": f"{_pct(m.angle_limit_fraction)} / {_pct(m.rate_limit_fraction)}" if m else "n/a",
                      "status": m.status if m else None})
    bias, within = _fin_bias(r.fin_bias, horizons)
    return {"variant": "the study" if r.variant == "study" else r.variant, "label": r.label,
            "short": r.design.get("short") or r.design["note"], "note": r.design["note"],
            "weights": {"study": "study's", "actuator_aware": "actuator-aware"}.get(
                r.analysis_weights, r.analysis_weights or "n/a"),
            "mu_upper": _mu(r.mu_upper_bound), "mu_lower": _mu(r.mu_lower_bound),
            "order": r.design["order"], "cases": cases, "range": _range(r.range),
            "bias": bias, "bias_within": within, "study": r.variant == "study"}


def variants_context(run: RunData) -> dict:
    art = run[contract.VARIANTS.manifest]
    s = VariantsSummary.from_dict(art.summary, str(art.path))  # the summary through its typed record
    shown = [r for r in s.rows if not r.same_design_as_study]
    same = [f"{r.label} of {r.variant}" for r in s.rows if r.same_design_as_study]  # numbers: variants.yaml
    cases = [c for c in CASES if any(c in r.cases for r in shown)]
    horizons = _horizons(shown)
    rows = [_row(r, cases, horizons) for r in shown]
    svg = None
    if cases and shown:
        labels = [f"{'study' if r.variant == 'study' else r.variant}: {r.label}" for r in shown]

        def case_field(r, c, name):
            m = r.cases.get(c)
            return None if m is None else getattr(m, name)
        svg = case_bars(labels, cases, {c: [case_field(r, c, "iae_sum") for r in shown] for c in cases},
                        {c: [100.0 * fval(case_field(r, c, "rate_limit_fraction")) for r in shown] for c in cases})
    variants = [{"name": n, "description": v.description, "folder": v.folder,
                 "overrides": _overrides_text(v.overrides),
                 "stages": [f"{k}: {w}" for k, w in v.stages.items()]} for n, v in s.variants.items()]
    line = {"text": _first_screen_text(shown), "href": "#variants", "chapter": SECTION_TITLE}
    return {"rows": rows, "cases": cases, "horizons": horizons, "variants": variants, "same": same, "svg": svg,
            "definitions": s.definitions, "first_screen_lines": [line],
            "key_numbers": [("study variants", ", ".join(v["name"] for v in variants))]}


def _first_screen_text(rows) -> str:
    """One sentence: case A of each variant's controllers beside the study's controller of the same kind."""
    study = {r.controller: r for r in rows if r.variant == "study"}

    def case_a(r):
        a = r.cases.get("A")
        return None if a is None else (f"{_num(a.iae_sum)} rad s, {_pct(a.rate_limit_fraction, '.2g')} %")

    parts = []
    for r in rows:
        if r.variant == "study" or case_a(r) is None:
            continue
        ref = study.get(r.controller)
        beside = f" (the study's {ref.label}: {case_a(ref)})" if ref is not None and case_a(ref) else ""
        parts.append(f"{r.variant}, {r.label}: {case_a(r)}{beside}")
    if not parts:
        return "The study's variants run beside it."
    return ("The study's variants beside it, case A (sum of IAE; time with a fin at its rate limit): "
            + "; ".join(parts) + ".")


def _overrides_text(overrides: dict, prefix: str = "") -> str:
    """``design_mu.weights = actuator_aware; ...`` (the leaves of the overrides)."""
    parts = []
    for k, v in overrides.items():
        key = f"{prefix}.{k}" if prefix else str(k)
        if isinstance(v, dict) and v:
            parts.append(_overrides_text(v, key))
        else:
            parts.append(f"{key} = {v}")
    return "; ".join(parts)


SECTION = Section(key="variants", title=SECTION_TITLE, stage="variants",
                  requires=(contract.VARIANTS.requires,),
                  template="section_variants.j2", context=variants_context, spec_section="variants")
