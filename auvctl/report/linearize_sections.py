"""Report chapters from the ``linearize`` artifact: vehicle and trim, open-loop analysis.

method.md section 2 (trim, reduction, poles, mode shapes, singular values) and
section 6 (the reference study's figures shown beside this vehicle's, with an
explanation of why they differ; never used to tune). The explanation is built
from the numbers of the artifact and of :mod:`auvctl.reference_study`, so it
stays true for any vehicle spec.
"""

from __future__ import annotations

import numpy as np

from .. import contract
from .. import reference_study as ref
from ..records import LinearizeRecord
from . import figures
from .section import RunData, Section, as_complex, pole_text, poles_text

__all__ = ["VEHICLE", "OPEN_LOOP", "vehicle_context", "open_loop_context", "input_unit",
           "dominant_states", "REFERENCE_LABEL"]

REFERENCE_LABEL = "reference study (its own, unpublished vehicle)"
_LIN = contract.LINEARIZE.manifest
#: a state takes part in a mode when its normalised eigenvector magnitude is at least this
DOMINANT = 0.3


def input_unit(name: str) -> str:
    """Unit of a full-model input: tau_X/Y/Z in N, tau_K/M/N in N m, fins in rad."""
    if name.startswith("tau_"):
        return "N" if name[-1] in "XYZ" else "N m"
    if name in ("uc", "vc", "wc"):
        return "m/s"
    if name.endswith("_dot"):
        return "m/s^2"
    return "rad"


def dominant_states(shape: dict, threshold: float = DOMINANT) -> list[str]:
    """States whose normalised eigenvector magnitude is >= threshold, largest first."""
    items = sorted(shape.items(), key=lambda kv: -kv[1])
    return [name for name, v in items if v >= threshold]


def _trim_rows(s):
    rows = []
    for name, value in s["trim"]["free_inputs"].items():
        unit = input_unit(name)
        ref_value = ref.TRIM_SURGE_FORCE if name == "tau_X" else None
        rows.append({"name": name, "value": f"{value:.2f}", "unit": unit,
                     "degrees": f"{np.degrees(value):.3f}" if unit == "rad" else None,
                     "reference": None if ref_value is None else f"{ref_value:g}"})
    return rows


def vehicle_context(run: RunData) -> dict:
    lin = run[_LIN]
    s = lin.summary
    veh = run.study.vehicle
    body = veh["body"]
    cg, cb = np.asarray(body["center_of_gravity"]), np.asarray(body["center_of_buoyancy"])
    fins = [{"name": f["name"], "position": f["position"], "normal": f["normal"], "area": f["area"],
             "lift_slope": f["lift_slope"], "max_angle_deg": f["max_angle_deg"],
             "max_rate_deg_s": f["max_rate_deg_s"]} for f in veh["fins"]]
    sources = {p["name"]: p.get("source", "") for p in veh.get("published_control_derivatives") or []}
    derivs = []
    for group in s.get("published_control_derivatives") or []:
        for v in group["values"]:
            rel = (v["model"] - v["published"]) / v["published"] if v["published"] else None
            derivs.append({"group": group["name"], "derivative": v["derivative"], "published": v["published"],
                           "model": v["model"], "relative_error": rel, "source": sources.get(group["name"], "")})
    trim_rows = _trim_rows(s)
    key_numbers = [(f"trim {r['name']}", f"{r['value']} {r['unit']}"
                    + (f" (reference study: {r['reference']} {r['unit']}, its own vehicle)" if r["reference"] else ""))
                   for r in trim_rows]
    return {
        "vehicle_name": s["vehicle"]["name"],
        "vehicle_description": veh.get("description", ""),
        "vehicle_spec": s["vehicle"]["spec"],
        "mass_kg": s["vehicle"]["mass_kg"],
        "length_m": body["length"], "weight_n": body["weight"], "buoyancy_n": body["buoyancy"],
        "cg": body["center_of_gravity"], "cb": body["center_of_buoyancy"],
        "bg_m": float(np.linalg.norm(cg - cb)),
        "fins": fins,
        "fins_source": veh.get("fins_source", ""),
        "operating_point": lin.provenance["parameters"]["operating_point"],
        "speed": s["trim"]["speed_m_s"],
        "trim_rows": trim_rows,
        "trim_residual": s["trim"]["residual_max"],
        "trim_iterations": s["trim"]["iterations"],
        "derivatives": derivs,
        "key_numbers": key_numbers,
    }


def _kind_counts(poles):
    zs = [as_complex(p) for p in poles]
    scale = max([1.0] + [abs(z) for z in zs])
    zero = sum(1 for z in zs if abs(z) < 1e-8 * scale)
    unstable = sum(1 for z in zs if z.real > 1e-8 * scale)
    return zero, unstable


def _ratio_text(mine: float, theirs: float) -> str:
    r = mine / theirs
    if 0.9 <= r <= 1.1:
        return f"close (ratio {r:.2f}) although the vehicles differ, so not a validation of the model"
    return f"{r:.2g} times the study's value"


def explanation(s: dict, vehicle_name: str, speed: float) -> list[str]:
    """Paragraphs comparing this vehicle's open-loop numbers with the reference study's."""
    poles = [as_complex(p) for p in s["poles"]]
    zero, unstable = _kind_counts(poles)
    ref_zero, ref_unstable = _kind_counts(ref.POLES)
    ref_unstable_text = poles_text([p for p in ref.POLES if as_complex(p).real > 0])
    modes = s.get("modes") or []
    out = [
        f"Two sets of numbers appear in this chapter. Those labelled \"this vehicle\" are computed "
        f"by auvctl from the vehicle spec ({vehicle_name}) linearised at {speed:g} m/s. Those labelled "
        f"\"{REFERENCE_LABEL}\" are the values the reference study reports for its own vehicle, "
        f"whose data are not published: they are shown for comparison, and no number of this vehicle "
        f"was tuned to match them."
    ]
    mine = (f"This vehicle has {unstable} unstable pole{'s' if unstable != 1 else ''} and "
            f"{zero} pole{'s' if zero != 1 else ''} at s = 0")
    if unstable == 0:
        mine += ": it is open-loop stable apart from the integrator at the origin"
    else:
        mine += (": " + poles_text([p for p in poles if p.real > 0]) + " are unstable")
    zero_modes = [m for m in modes if m["kind"] == "zero"]
    if zero_modes:
        dom = dominant_states(zero_modes[0]["shape"])
        mine += f". Its zero mode lives in {', '.join(dom)}"
        if dom[:1] == ["psi"]:
            mine += " (yaw has no restoring moment, so heading integrates the yaw rate)"
    mine += (f". The study's model has {ref_unstable} unstable poles ({ref_unstable_text}) and "
             f"{ref_zero} at s = 0.")
    out.append(mine)
    why = ("A straight-line mode is unstable when the destabilising hydrodynamic forces and moments of "
           "the hull (such as the Munk moment) outweigh its damping, the lift of the fins and the "
           "gravity-buoyancy restoring moment; whether they do depends on each vehicle's coefficients, "
           "mass distribution and fin layout.")
    if unstable != ref_unstable:
        count = "they do not for any mode" if unstable == 0 else f"they do for {unstable}"
        out.append(f"The pole counts differ because the models describe different vehicles. {why} In the "
                   f"{vehicle_name} data at this speed {count}; in the study's vehicle they do for "
                   f"{ref_unstable}. The study's figures therefore cannot serve as a check of this model, "
                   f"only as the context of the design problem.")
    else:
        here = poles_text([p for p in poles if p.real > 0]) or "none"
        out.append(f"Both models have {unstable} unstable pole{'s' if unstable != 1 else ''}, at different "
                   f"places ({here} here, {ref_unstable_text or 'none'} in the study), because they describe "
                   f"different vehicles. {why} The same count is therefore no check of this model; the "
                   f"study's figures are the context of the design problem.")
    chans = {c["output"]: c for c in s["frequency"]["channels"]}
    parts = []
    for name, gain in ref.LOW_FREQUENCY_GAIN.items():
        if name in chans:
            c = chans[name]
            parts.append(f"{name}: {c['low_frequency_gain']:.3g} here against {gain:g} in the study, "
                         f"{_ratio_text(c['low_frequency_gain'], gain)}")
    if "psi" in chans:
        c = chans["psi"]
        parts.append(f"psi: slope {c['low_frequency_slope_db_per_decade']:.1f} dB/decade here against "
                     f"{ref.YAW_SLOPE_DB_PER_DECADE:g} dB/decade in the study"
                     + (" (both integrate in yaw)" if c["integrating"] else ""))
    if parts:
        lowest = next(iter(chans.values()))["at_rad_s"]
        out.append(f"Low-frequency gains (channel row norms at {lowest:g} rad/s): " + "; ".join(parts) + ".")
    slow = [m for m in modes if m["kind"] == "stable"]
    bw = ", ".join(f"{c['output']} {c['bandwidth_rad_s']:.3g}" for c in chans.values())
    text = f"Bandwidths here: {bw} rad/s, against about {ref.BANDWIDTH:g} rad/s in the study."
    if slow:
        m = min(slow, key=lambda m: m["natural_frequency_rad_s"])
        dom = dominant_states(m["shape"])
        wn = m["natural_frequency_rad_s"]
        text += (f" The slowest stable mode (s = {pole_text(m['pole'])} 1/s) lives mostly in {', '.join(dom)}")
        near = [c["output"] for c in chans.values() if c["output"] in dom and not c["integrating"]
                and 0.5 <= c["bandwidth_rad_s"] / wn <= 2.0]
        if near:
            text += (f"; it sets the {', '.join(near)} bandwidth (within a factor 2 of its "
                     f"{wn:.3g} rad/s) and the large gain below it")
        text += "."
    out.append(text)
    return out


def open_loop_context(run: RunData) -> dict:
    lin = run[_LIN]
    s, z = lin.summary, LinearizeRecord.from_npz(lin.arrays, lin.path.with_suffix(".npz"))
    states = list(z.states)
    poles = np.asarray(z.poles, dtype=complex)
    zero, unstable = _kind_counts(poles)
    pole_rows = []
    for p in s["poles"]:
        lam = as_complex(p)
        wn = abs(lam)
        pole_rows.append({"pole": pole_text(lam), "kind": p["kind"], "wn": wn,
                          "zeta": (-lam.real / wn) if wn > 0 else None,
                          "controllable": p["controllable"], "observable": p["observable"]})
    detailed = [int(k) for k in z.detailed_modes]
    titles = [f"s = {pole_text(poles[k], '.3g')} ({s['poles'][k]['kind']})" for k in detailed]
    mode_rows = [{"pole": pole_text(m["pole"]), "kind": m["kind"], "wn": m["natural_frequency_rad_s"],
                  "zeta": m["damping_ratio"], "dominant": ", ".join(dominant_states(m["shape"]))}
                 for m in s.get("modes") or []]
    pole_svg = figures.pole_map([("this vehicle", poles), (REFERENCE_LABEL, ref.POLES)],
                                title="Open-loop poles of the attitude model")
    modes_svg = figures.mode_shapes(np.asarray(z.mode_shapes)[:, detailed], states, titles) if detailed else None
    sv_svg = figures.singular_values(z.omega, z.sigma, z.channel_gain, list(z.outputs),
                                     reference={"flat_gains": ref.LOW_FREQUENCY_GAIN, "bandwidth": ref.BANDWIDTH})
    channels = []
    for c in s["frequency"]["channels"]:
        name = c["output"]
        if name in ref.LOW_FREQUENCY_GAIN:
            ref_gain, ref_slope = f"{ref.LOW_FREQUENCY_GAIN[name]:g}", "flat (0)"
        elif name == "psi":
            ref_gain, ref_slope = "not flat (integrates)", f"{ref.YAW_SLOPE_DB_PER_DECADE:g}"
        else:
            ref_gain, ref_slope = "not reported", "not reported"
        channels.append({**c, "ref_gain": ref_gain, "ref_slope": ref_slope})
    red = s["reduced_model"]
    return {
        "pole_rows": pole_rows,
        "n_unstable": unstable, "n_zero": zero,
        "reference_label": REFERENCE_LABEL,
        "reference_poles": poles_text(ref.POLES),
        "reference_unstable": _kind_counts(ref.POLES)[1],
        "pole_svg": pole_svg,
        "modes_svg": modes_svg,
        "mode_rows": mode_rows,
        "dominant_threshold": DOMINANT,
        "sv_svg": sv_svg,
        "channels": channels,
        "reference_bandwidth": f"about {ref.BANDWIDTH:g} (one figure, not per channel)",
        "sigma_low": s["frequency"]["sigma_at_lowest_frequency"],
        "grid": s["frequency"]["grid_rad_s"],
        "explanation": explanation(s, s["vehicle"]["name"], s["trim"]["speed_m_s"]),
        "states": red["states"], "inputs": red["inputs"], "outputs": red["outputs"],
        "B_rank": red["B_rank"], "B_singular_values": red["B_singular_values"],
        "dropped_coupling": red["dropped_state_coupling"],
        "full_shape_A": s["full_model"]["shape_A"], "full_shape_B": s["full_model"]["shape_B"],
        "key_numbers": [
            ("open-loop poles", poles_text(poles)),
            ("unstable open-loop poles", f"{unstable} (reference study: {_kind_counts(ref.POLES)[1]}, its own vehicle)"),
        ],
    }


VEHICLE = Section(key="vehicle", title="Vehicle and trim", stage="linearize",
                  requires=(contract.LINEARIZE.requires,),
                  template="section_vehicle.j2", context=vehicle_context)
OPEN_LOOP = Section(key="open-loop", title="Open-loop analysis", stage="linearize",
                    requires=(contract.LINEARIZE.requires,),
                    template="section_open_loop.j2", context=open_loop_context)
