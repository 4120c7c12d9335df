"""Stage ``linearize``: trim -> 12 x (n_fins + 12) Jacobians -> attitude model -> modal/frequency data."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import contract
from ..artifacts import make_provenance, write_artifact
from ..linearize import (
    dropped_coupling,
    frequency_analysis,
    jacobians,
    modal_analysis,
    published_derivative_check,
    reduce,
    trim,
)
from ..records import LinearizeRecord
from ..spec import Study
from ..vehicle.model import STATE_NAMES, build_model

__all__ = ["KIND", "MANIFEST", "run"]

KIND = contract.LINEARIZE.kind
MANIFEST = contract.LINEARIZE.manifest


def _mode_summary(modal, lin):
    modes = []
    for k in modal.detailed:
        lam = modal.poles[k]
        wn = abs(lam)
        modes.append({
            "pole": {"re": float(lam.real), "im": float(lam.imag)},
            "kind": modal.kinds[k],
            "natural_frequency_rad_s": float(wn),
            "damping_ratio": float(-lam.real / wn) if wn > 0 else None,
            "shape": {s: round(float(modal.shapes[i, k]), 4) for i, s in enumerate(lin.states)},
        })
    return modes


def run(study: Study, out_dir: Path, command: str = "auvctl linearize", progress=None) -> Path:
    """Run the stage; return the manifest path."""
    say = progress or (lambda msg: None)
    op = study.spec["operating_point"]
    cfg = study.spec["linearize"]
    model = build_model(study.vehicle)
    say(f"trim at {op['speed']} m/s ({model.name})")
    tp = trim(model, op)
    A, B = jacobians(model, tp.x, tp.u)
    lin = reduce(A, B, STATE_NAMES, model.input_names, cfg["states"], cfg["inputs"], cfg["outputs"])
    coupling = dropped_coupling(A, STATE_NAMES, cfg["states"])
    modal = modal_analysis(lin, cfg["slow_modes"])
    f = cfg["frequency"]
    omega = np.logspace(np.log10(f["min"]), np.log10(f["max"]), f["points"])
    freq = frequency_analysis(lin, omega)
    sv_B = np.linalg.svd(lin.B, compute_uv=False)
    rank_B = int(np.sum(sv_B > 1e-9 * max(sv_B[0], 1e-300)))
    say(f"{len(lin.states)}-state model, {modal.kinds.count('unstable')} unstable poles")

    summary = {
        "vehicle": {"name": model.name, "mass_kg": model.mass, "fins": list(model.fins.names),
                    "spec": str(study.vehicle_path)},
        "trim": {
            "speed_m_s": op["speed"],
            "free_inputs": {name: float(tp.u[model.input_names.index(name)]) for name in tp.free},
            "residual_max": tp.residual_norm,
            "iterations": tp.iterations,
        },
        "published_control_derivatives": published_derivative_check(
            model, model.share_speed, study.vehicle["published_control_derivatives"]),
        "full_model": {"states": list(STATE_NAMES), "inputs": list(model.input_names),
                       "shape_A": list(A.shape), "shape_B": list(B.shape)},
        "reduced_model": {
            "states": list(lin.states), "inputs": list(lin.inputs), "outputs": list(lin.outputs),
            "dropped_state_coupling": coupling,
            "B_singular_values": sv_B.tolist(),
            "B_rank": rank_B,
        },
        "poles": [
            {"re": float(l.real), "im": float(l.imag), "kind": k, "controllable": bool(c),
             "observable": bool(o)}
            for l, k, c, o in zip(modal.poles, modal.kinds, modal.controllable, modal.observable)
        ],
        "modes": _mode_summary(modal, lin),
        "frequency": {
            "grid_rad_s": [float(omega[0]), float(omega[-1]), int(len(omega))],
            "channels": [
                {"output": name,
                 "low_frequency_gain": float(freq.low_frequency_gain[i]),
                 "at_rad_s": float(omega[0]),
                 "low_frequency_slope_db_per_decade": float(freq.low_frequency_slope_db_per_decade[i]),
                 "integrating": bool(freq.integrating[i]),
                 "bandwidth_rad_s": float(freq.bandwidth[i]),
                 "bandwidth_definition": ("0 dB crossover" if freq.integrating[i]
                                          else "-3 dB below the low-frequency gain")}
                for i, name in enumerate(lin.outputs)
            ],
            "sigma_at_lowest_frequency": freq.sigma[0].tolist(),
            "dc_singular_values": None if freq.dc_sigma is None else freq.dc_sigma.tolist(),
        },
    }
    record = LinearizeRecord(
        A=lin.A, B=lin.B, C=lin.C, D=lin.D, states=lin.states, inputs=lin.inputs, outputs=lin.outputs,
        A_full=A, B_full=B, full_states=STATE_NAMES, full_inputs=model.input_names,
        x_trim=tp.x, u_trim=tp.u,
        poles=modal.poles, mode_shapes=modal.shapes, detailed_modes=np.array(modal.detailed, dtype=int),
        omega=omega, sigma=freq.sigma, channel_gain=freq.channel_gain,
    )
    prov = make_provenance(KIND, command, study,
                           {"operating_point": op, "linearize": cfg, "jacobian": "complex step, h=1e-30"})
    path = write_artifact(Path(out_dir) / MANIFEST, prov, summary, record.to_npz())
    say(f"wrote {path}")
    return path
