"""Report chapter "SMC and mu compared", from the ``compare`` artifact (nothing is computed here).

Every row, verdict, rule and headline comes from ``compare.yaml``, written by
the ``compare`` stage with :func:`auvctl.comparison.compare`. This module only
groups the rows for the table, marks each mu number with the bound it is, and
hands the headlines and the fin-limit summary to the report's first screen.
"""

from __future__ import annotations

import math

from markupsafe import Markup

from .. import contract
from ..comparison import Comparison
from .analysis_section import controller_label, fval
from .mu_section import mu_span
from .section import RunData, Section

__all__ = ["SECTION", "comparison_context", "evidence_html"]

_MISSING = {"analysis": "closed-loop analysis", "simulation": "nonlinear simulation"}


def evidence_html(item) -> Markup:
    """One evidence item as HTML: a string, or ``{"text": ..., "mu": [[value, bound], ...]}``."""
    if isinstance(item, str):
        return Markup.escape(item)
    return Markup.escape(item["text"]).format(*(mu_span(fval(v), bound) for v, bound in item["mu"]))


def _cell(v, spec=".4g") -> str:
    if v is None:
        return "n/a"
    if isinstance(v, str):
        return v
    x = fval(v)
    return "n/a" if math.isnan(x) else format(x + 0.0, spec)


def _groups(rows) -> list[dict]:
    groups: dict = {}
    for r in rows:
        mu_cls = "mu-upper" if "mu upper bound" in r.label else "mu-lower" if "mu lower bound" in r.label else ""
        groups.setdefault(r.group, []).append({
            "label": r.label, "unit": r.unit, "smc": _cell(r.smc), "mu": _cell(r.mu), "cls": mu_cls,
            "baseline": _cell(r.baseline),
            "winner": r.winner, "resolution": r.resolution,
            "better": {"smc": "SMC", "mu": "mu", "equal": "equal", None: ""}[r.winner]})
    return [{"title": t, "rows": rs} for t, rs in groups.items()]


def comparison_context(run: RunData) -> dict:
    art = run[contract.COMPARE.manifest]
    s = Comparison.from_dict(art.summary, str(art.path))  # the summary through its typed record
    kinds = {p.get("kind") for p in art.provenance.get("parents") or []}
    missing = [text for kind, text in _MISSING.items() if kind not in kinds]
    conclusions = [{"key": c.key, "claim": c.claim, "verdict": c.verdict, "rule": c.rule, "headline": c.headline,
                    "css": "verdict-" + c.verdict.replace(" ", "-"), "evidence": [evidence_html(e) for e in c.evidence]}
                   for c in s.conclusions]
    saturation = [{**r, "controller": controller_label(r["controller"])} for r in s.saturation]
    first = {"headlines": [c.headline for c in s.conclusions],
             "verdicts": [{"key": c["key"], "verdict": c["verdict"], "css": c["css"],
                           "text": c["headline"].split(": ", 1)[-1]} for c in conclusions],
             "findings": list(s.findings),
             "rule": s.rule, "saturation": saturation}
    key = [("study's conclusions", "; ".join(f"({c.key}) {c.verdict}" for c in s.conclusions))]
    base = s.baseline
    return {"groups": _groups(s.rows), "conclusions": conclusions, "missing": missing, "rule": s.rule,
            "baseline": None if not base else {"label": controller_label(base["controller"]),
                                               "headline": base["headline"]},
            "band": s.equal_band, "key_numbers": key, "first_screen": first}


SECTION = Section(key="comparison", title="SMC and mu compared", stage="compare",
                  requires=(contract.COMPARE.requires,),
                  template="section_comparison.j2", context=comparison_context)
