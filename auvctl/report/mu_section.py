"""Report chapter from the ``design mu`` artifact (method.md section 4).

The study's bounds (inverse weights) on S_o and M_o with the floors auvctl adds
to make them proper and stable, the block structure of the robust-performance
problem, the D-K iteration table (best iteration marked), the mu upper and
lower bounds over frequency on the true plant, the D-scale samples and their
rational fits, the controller order, the synthesis time, whether robust
performance is achieved and what the mu peak means in words. Every mu number
is shown as an upper or a lower bound (Packard & Doyle 1993: the upper bound
is certified by D scales, the lower bound by a perturbation that attains it).
"""

from __future__ import annotations

import math

import numpy as np

from markupsafe import Markup

from .. import contract
from ..design.weights import AsymptoteBound
from ..freqresp import magnitude
from ..records import read_record
from . import figures
from .section import RunData, Section

__all__ = ["SECTION", "mu_context", "bound_from_summary", "rp_meaning", "dfit_panels", "mu_span"]

#: frequency range of the bound figure [rad/s]: wide enough to show both floors
_BOUND_GRID = (1e-3, 1e6, 400)


def bound_from_summary(b: dict) -> AsymptoteBound:
    """The AsymptoteBound of a recorded ``weights.*_bound`` entry."""
    return AsymptoteBound(10.0 ** float(b["log10_corner_freq"]), float(b["level_db"]),
                          float(b["slope_db_per_decade"]), float(b["floor_db"]))


def _bound_row(name: str, transfer: str, b: dict) -> dict:
    ab = bound_from_summary(b)
    if ab.rising:
        shape = (f"flat at {ab.floor_db:g} dB up to {ab.floor_freq:.3g} rad/s (auvctl floor), rises at "
                 f"+{ab.slope_db_per_decade:g} dB/decade up to the corner, flat at {ab.level_db:g} dB above")
    else:
        shape = (f"flat at {ab.level_db:g} dB up to the corner, falls at {ab.slope_db_per_decade:g} dB/decade, "
                 f"flat at {ab.floor_db:g} dB above {ab.floor_freq:.3g} rad/s (auvctl floor)")
    return {"name": name, "transfer": transfer, "corner": ab.corner_freq, "log10_corner": b["log10_corner_freq"],
            "level_db": ab.level_db, "slope": ab.slope_db_per_decade, "floor_db": ab.floor_db,
            "floor_freq": ab.floor_freq, "shape": shape}


def _percent(fraction: float) -> str:
    return "less than 0.01 %" if abs(fraction) < 1e-4 else f"{100 * fraction:.2g} %"


def mu_span(value: float, bound: str, spec: str = ".4g") -> Markup:
    """A mu number as HTML, marked with the bound it is (``mu-upper`` / ``mu-lower``).

    The sentence or header around it must name the bound as well; the class
    lets a test find every printed mu number and check its label.
    """
    if bound not in ("upper", "lower"):
        raise ValueError(f"bound must be 'upper' or 'lower', got {bound!r}")
    return Markup('<span class="mu-{}">{}</span>').format(bound, format(float(value) + 0.0, spec))


def rp_meaning(upper: float, lower: float, omega: float) -> list[Markup]:
    """Sentences saying what the robust-performance mu bounds mean (built from the numbers)."""
    gap = (upper - lower) / upper if upper > 0 else math.nan
    U, L = mu_span(upper, "upper", ".3g"), mu_span(lower, "lower", ".3g")
    out = []
    if upper < 1.0:
        out.append(Markup("Robust performance is achieved: the mu upper bound peak {U} is below 1. For every "
                          "additive plant perturbation inside the M_o bound, S_o stays inside its bound, with a "
                          "margin: both bounds could be tightened by a factor {inv} (1 / mu upper bound) and "
                          "this would still hold.").format(U=U, inv=f"{1 / upper:.3g}"))
    else:
        out.append(Markup("Robust performance is not achieved: the mu upper bound peak is {U} (at {w} rad/s), "
                          "not below 1. In words: in the worst case over the uncertainty set the bounds are "
                          "violated by a factor of up to {U} (the mu upper bound). The loop is guaranteed to keep "
                          "S_o within that factor of its bound (+{db} dB) only for perturbations that much "
                          "smaller than the M_o bound allows.").format(U=U, w=f"{omega:.3g}",
                                                                        db=f"{20 * math.log10(upper):.1f}"))
    if math.isfinite(gap):
        if gap < 0.01:
            out.append(Markup("The mu lower bound peak is {L}: a perturbation of size 1/{L} (1 / mu lower bound) "
                              "that attains it was found, so the factor is exact (upper and lower bound differ by "
                              "{gap} at the peak), not an artefact of a conservative bound.")
                       .format(L=L, gap=_percent(gap)))
        else:
            out.append(Markup("The mu lower bound peak is {L}: the true worst-case factor lies between {L} "
                              "(mu lower bound, attained by a perturbation) and {U} (mu upper bound); the bounds "
                              "differ by {gap} at the peak.").format(L=L, U=U, gap=_percent(gap)))
    return out


def dfit_panels(d_fits, iterations: list[dict]) -> list[tuple]:
    """(title, omega, samples, fitted) per recorded D-scale fit (the design's
    :class:`auvctl.records.DFitRecord` list), with its order and fit error."""
    panels = []
    for k, fit in enumerate(d_fits):
        w = np.asarray(fit.omega, float)
        d = np.asarray(fit.samples, float).reshape(len(w), -1)
        f = np.asarray(fit.fitted, float).reshape(len(w), -1)
        ok = (d > 0) & (f > 0)
        err = float(np.sqrt(np.mean(np.log(f[ok] / d[ok]) ** 2))) if np.any(ok) else math.nan
        nxt = next((r for r in iterations if r["iteration"] == k + 1), None)
        order = f", fit order {'/'.join(str(o) for o in nxt['d_orders'])}" if nxt else ""
        used = f" (used by iteration {k + 1})" if nxt else " (not used)"
        panels.append((f"iteration {k}{order}{used}\nRMS of ln(fit / sample): {err:.2g}", w, d, f))
    return panels


def _actuator_aware(s: dict, z) -> dict | None:
    """The actuator-aware weights' record (design_mu weights: actuator_aware), formatted; None otherwise."""
    w = s["weights"]
    if w.get("option") != "actuator_aware" or not w.get("actuator_aware"):
        return None
    a = w["actuator_aware"]
    cb = a["control_bound"]
    demand = s.get("fin_demand") or {}
    gam = a.get("subproblem_gammas") or {}
    return {"rule": a.get("corner_rule"), "corner": a.get("corner_rad_s"), "bracket": a.get("corner_bracket_rad_s"),
            "at_upper_limit": a.get("corner_at_upper_limit"), "scenario": a.get("reference_scenario"),
            "angle_level": cb.get("angle_level"), "rate_level": cb.get("rate_level"),
            "angle_level_db": cb.get("angle_level_db"), "rate_level_db": cb.get("rate_level_db"),
            "reference_corner": cb.get("reference_corner_rad_s"), "rolloff": cb.get("rolloff_freq_rad_s"),
            "disturbance_weight": a.get("disturbance_weight"),
            "gammas": [{"name": k, "gamma": v} for k, v in gam.items()],
            "gamma_definition": a.get("subproblem_definition"),
            "corner_demand": a.get("corner_fin_demand") or {}, "demand": demand}


def mu_context(run: RunData) -> dict:
    art = run[contract.DESIGN_MU.manifest]
    s, z = art.summary, read_record(art)  # the design's NPZ data through its typed record
    w = s["weights"]
    n_out, n_fin = (int(v) for v in s["blocks"]["structure"][0])  # Delta_A is outputs x fins (see blocks below)
    bounds = [_bound_row("performance bound", f"S_o = (I + G K)^-1, each of the {n_out} outputs",
                         w["performance_bound"]),
              _bound_row("control bound", f"M_o = K (I + G K)^-1, each of the {n_fin} fins", w["control_bound"])]
    grid = np.logspace(np.log10(_BOUND_GRID[0]), np.log10(_BOUND_GRID[1]), _BOUND_GRID[2])
    aware = _actuator_aware(s, z)
    curves = []
    for label, key in (("S_o bound", "performance_bound"), ("M_o bound", "control_bound")):
        ab = bound_from_summary(w[key])
        if key == "control_bound" and aware is not None:
            # the M_o bound the design used comes from the fin limits; its asymptotes are the fin envelope
            om, mag = np.asarray(z.bound_omega, float), np.asarray(z.bound_M, float)
            db = 20.0 * np.log10(np.interp(np.log(grid), np.log(om), mag))
            curves.append(("M_o bound (from the fin limits)", db, db))
            bounds[1] = {**bounds[1], "name": "control bound (study's, not used)"}
            continue
        mag = magnitude(ab.bound(), grid)
        curves.append((label, ab.asymptote_db(grid), 20.0 * np.log10(mag)))
    bounds_svg = figures.design_bounds(grid, curves)

    names = s["blocks"]["names"]
    blocks = []
    for i, (k1, k2) in enumerate(s["blocks"]["structure"]):
        blocks.append({"name": names[i] if i < len(names) else f"block {i + 1}",
                       "delta": f"{k1} x {k2}", "transfer": f"{k2} x {k1}"})
    iterations = [dict(r, best=(r["iteration"] == s["best_iteration"])) for r in s["iterations"]]
    true, syn = s["mu_true_plant"], s["mu_synthesis_plant"]
    mu_svg = figures.mu_bounds([{"label": "", "omega": z.mu_omega, "upper": z.mu_upper,
                                 "lower": z.mu_lower}],
                               title="Robust performance mu of the mu controller on the true plant")
    panels = dfit_panels(z.d_fits, s["iterations"])
    dfit_svg = figures.dscale_fits(panels) if panels else None
    up, lo = true["mu_upper_bound_peak"], true["mu_lower_bound_peak"]
    first = s["iterations"][0]["mu_upper_bound_peak"] if s["iterations"] else math.nan
    best = next((r for r in s["iterations"] if r["iteration"] == s["best_iteration"]), None)
    rp = bool(s["robust_performance_achieved"])
    return {
        "bounds": bounds, "bounds_svg": bounds_svg,
        "integrator_shift": w.get("integrator_shift_1_s"),
        "blocks": blocks, "n_outputs": n_out, "n_fins": n_fin, "actuator_aware": aware,
        "iterations": iterations, "best_iteration": s["best_iteration"], "stop_reason": s["stop_reason"],
        "first_peak": first, "best_peak": best["mu_upper_bound_peak"] if best else math.nan,
        "controller_order": s["controller_order"], "full_order": s["full_order"], "reduced": s["reduced"],
        "synthesis_time": s["synthesis_time_s"], "sample_time": s["sample_time_s"],
        "true_plant": true, "synthesis": syn,
        "rp_achieved": rp, "meaning": rp_meaning(up, lo, true["peak_frequency_rad_s"]),
        "verification": s["verification"],
        "n_verification": int(np.asarray(z.mu_omega).size),
        "mu_svg": mu_svg, "dfit_svg": dfit_svg, "n_dfits": len(panels),
        "key_numbers": [
            ("mu design: robust performance (true plant)",
             Markup("mu upper bound peak {}, mu lower bound peak {} ({})").format(
                 mu_span(up, "upper"), mu_span(lo, "lower"), "achieved, < 1" if rp else "not achieved, not below 1")),
            ("mu controller", f"order {s['controller_order']}, {len(s['iterations'])} D-K iterations, "
                              f"{s['synthesis_time_s']:.1f} s"),
        ],
    }


SECTION = Section(key="design-mu", title="mu synthesis", stage="design mu",
                  requires=(contract.DESIGN_MU.requires,),
                  template="section_design_mu.j2", context=mu_context)
