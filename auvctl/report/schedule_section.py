"""Report chapter "Gain schedule", from the ``schedule`` artifact (nothing is computed here).

Every number comes from ``schedule.yaml``, written by the ``schedule`` stage
(:mod:`auvctl.stages.schedule`): the points (speed, pitch, folder), per point and controller
the point's own analysis (the grid's diagonal: margins, mu bounds each labelled upper or lower),
the study point's designs at every point beside each point's own (``fixed_design``), and the
design-i / plant-j grid drawn as heat maps (:mod:`auvctl.report.schedule_figure`).
"""

from __future__ import annotations

import math

from .. import contract
from ..artifacts import fval
from ..schedule import own_designs
from ..schedule_records import FixedDesign, ScheduleSummary
from .analysis_section import controller_label
from .render import num
from .schedule_figure import design_grid
from .section import RunData, Section

__all__ = ["SECTION", "schedule_context", "SECTION_TITLE"]

SECTION_TITLE = "Gain schedule"
MANIFEST, KIND = contract.SCHEDULE.requires


def _g(v, spec=".3g") -> str:
    """A recorded number for a cell (:func:`auvctl.report.render.num`), n/a where it was not computed."""
    x = fval(v)
    return "n/a" if math.isnan(x) else num(x, spec)


def _at(record, name: str):
    """A field of a part of a grid entry, None when the part is (an unstable loop's)."""
    return None if record is None else getattr(record, name)


def _diagonal_rows(s: ScheduleSummary) -> list[dict]:
    rows = []
    for k, p, c, e in own_designs(s):
        m, mimo, rp, rs = e.min_loop_margins, e.multivariable_disk_margin, e.robust_performance, e.robust_stability
        rows.append({"point": p.name, "speed": _g(p.speed, "g"), "pitch": _g(p.pitch, ".3g"),
                     "controller": controller_label(c), "order": s.grid[c].orders[k],
                     "stable": e.closed_loop_stable, "pole": _g(e.closed_loop_max_real_pole, ".3g"),
                     "gm": _g(_at(m, "gain_margin_db"), ".3g"), "pm": _g(_at(m, "phase_margin_deg"), ".3g"),
                     "disk": _g(_at(m, "disk_margin"), ".3g"),
                     "mimo_upper": _g(_at(mimo, "alpha_guaranteed_from_mu_upper_bound"), ".3g"),
                     "mimo_lower": _g(_at(mimo, "alpha_destabilising_from_mu_lower_bound"), ".3g"),
                     "rs": _g(_at(rs, "mu_upper_bound_peak"), ".4g"),
                     "rp_upper": _g(_at(rp, "mu_upper_bound_peak"), ".4g"),
                     "rp_lower": _g(_at(rp, "mu_lower_bound_peak"), ".4g"),
                     "first": c == next(iter(s.grid))})
    return rows


def _fixed_rows(fixed: FixedDesign) -> list[dict]:
    rows = []
    for c, f in fixed.controllers.items():
        for r in f.plants:
            rows.append({"controller": controller_label(c), "plant": r.plant_point, "stable": r.stable,
                         "disk": _g(r.min_disk_margin), "own_disk": _g(r.own_min_disk_margin),
                         "mimo": _g(r.mimo_disk_margin_guaranteed),
                         "own_mimo": _g(r.own_mimo_disk_margin_guaranteed),
                         "rp_upper": _g(r.rp_mu_upper_bound, ".4g"), "rp_lower": _g(r.rp_mu_lower_bound, ".4g"),
                         "own_rp_upper": _g(r.own_rp_mu_upper_bound, ".4g"),
                         "own_rp_lower": _g(r.own_rp_mu_lower_bound, ".4g")})
    return rows


def _first_screen_text(s: ScheduleSummary) -> str:
    """One sentence: at the slowest point, the study point's designs beside that point's own."""
    names = s.design_points
    fixed = s.fixed_design
    speeds = ", ".join(_g(p.speed, "g") for p in s.points)
    if not fixed:
        return f"Gain schedule designed at {speeds} m/s (no point at the study's operating point)."
    j = 0 if names[0] != fixed.design_point else len(names) - 1
    other = names[j]
    parts = []
    for c, f in fixed.controllers.items():
        r = f.plants[j]
        if not r.stable:
            parts.append(f"{controller_label(c)} unstable")
        else:
            parts.append(f"{controller_label(c)} disk margin {_g(r.min_disk_margin)} (own design "
                         f"{_g(r.own_min_disk_margin)}), robust-performance mu upper bound "
                         f"{_g(r.rp_mu_upper_bound)} (own {_g(r.own_rp_mu_upper_bound)})")
    text = (f"Gain schedule over {speeds} m/s: the designs of {fixed.design_point} (the study's) on the plant "
            f"of {other}: " + "; ".join(parts) + ".")
    cells = [f"{controller_label(c)} of {w.design_point} on {w.plant_point} "
             + (f"unstable (pole {_g(w.max_real_pole)} 1/s)" if not w.stable else
                f"disk margin {_g(w.min_disk_margin)}, phase margin {_g(w.min_phase_margin_deg)} deg")
             for c, w in s.worst_transfer.items()]
    return text + (" Least margin of a design away from its point: " + "; ".join(cells) + "." if cells else "")


def schedule_context(run: RunData) -> dict:
    art = run[MANIFEST]
    s = ScheduleSummary.from_dict(art.summary, str(art.path))  # the summary through its typed record
    labels = [controller_label(c) for c in s.grid]

    def matrix(c, fn):
        return [[fn(e) for e in row] for row in s.grid[c].entries]

    svg = design_grid(
        list(s.design_points), labels,
        {controller_label(c): matrix(c, lambda e: _at(e.multivariable_disk_margin,
                                                      "alpha_guaranteed_from_mu_upper_bound")) for c in s.grid},
        {controller_label(c): matrix(c, lambda e: _at(e.robust_performance, "mu_upper_bound_peak")) for c in s.grid},
        {controller_label(c): matrix(c, lambda e: bool(e.closed_loop_stable)) for c in s.grid})
    fixed = s.fixed_design
    unstable = ([f"{controller_label(c)} at {', '.join(f.unstable_at)}" for c, f in fixed.controllers.items()
                 if f.unstable_at] if fixed else [])
    points = [{"name": p.name, "speed": _g(p.speed, "g"), "pitch": _g(p.pitch, ".3g"), "folder": p.folder,
               "stages": ", ".join(f"{k}: {v}" for k, v in (p.stages or {}).items())} for p in s.points]
    line = {"text": _first_screen_text(s), "href": "#schedule", "chapter": SECTION_TITLE}
    timing = s.timing_s
    return {"points": points, "rows": _diagonal_rows(s), "fixed": fixed,
            "fixed_rows": _fixed_rows(fixed) if fixed else [],
            "unstable": unstable, "svg": svg, "definitions": s.definitions,
            "weights": sorted(set(s.weights)), "timing": {k: _g(getattr(timing, k), ".3g") for k in ("points", "grid", "grid_cpu")},
            "first_screen_lines": [line],
            "key_numbers": [("gain schedule points", ", ".join(p.name for p in s.points))]}


SECTION = Section(key="schedule", title=SECTION_TITLE, stage="schedule", requires=(contract.SCHEDULE.requires,),
                  template="section_schedule.j2", context=schedule_context, spec_section="schedule")
