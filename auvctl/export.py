"""Export a designed controller: MATLAB/Octave .mat, JSON, C99 (``auvctl export``, issue 14).

What is exported is the controller the simulator runs (:mod:`auvctl.simulation.closed_loop`,
loaded by :meth:`auvctl.api.Run.sampled_controller` as the ``simulate`` stage loads it):

- ``mu`` and ``lqr`` (linear, sampled at ``Ts``): with e = r - y_m [rad],
  u = C x + D e, cmd = clip(u + fin_trim, +/- max_angle),
  x+ = A x + B e + L (u_sat - u), where u_sat is cmd clipped to fin +/- aw_band (the
  band the fins can follow within a sample, around the current fin angle ``fin``;
  infinite when only the angle limit counts) and u_sat - u = u_sat - (u + fin_trim).
  With nothing saturated u_sat - u = 0 and (A, B, C, D) is the plain sampled
  controller: ``ss(A, B, C, D, Ts)`` in MATLAB/Octave. ``continuous`` holds the
  controller as designed (mu: the synthesised controller; lqr: LQI + continuous Kalman).
- ``smc``: the unit vector law with boundary layer and the current-form discrete Kalman
  estimator (method.md 3): x_filt = x_pred + M (y_m - C x_pred), e = [x_I; x_filt - x_ref],
  v = G e, cmd = clip(v[:m] + rho v[m:2m] / (||v[2m:]|| + delta) + fin_trim (+ F_ff x_ref),
  +/- max_angle), x_pred+ = Ad x_filt + Bd (cmd - fin_trim); integrators (when
  ``n_integrators`` > 0) x_I+ = x_I + kappa Ts (r - y_m), kappa = min(1, delta / ||v[2m:]||),
  held on a sample where a command is at its angle limit. A, B, C, D (Ts = 0) are its
  continuous small-signal equivalent (``analyze``).

Formats: ``mat`` (scipy.io.savemat, MATLAB 5 format: matrices, names as cell arrays,
nested structs), ``json`` (the same content; floats at full precision, Python's
shortest round-trip repr; non-finite numbers as the strings "inf", "-inf", "nan"),
``c`` (a header, a source file with the constants and ``init``/``step`` functions: no
malloc, doubles; and a harness ``<prefix>_main.c`` that reads one sample per line
from a file or stdin and prints the fin commands). Files are written atomically
(:func:`auvctl.atomic.write_files`: all or nothing) with a provenance record
(:func:`auvctl.artifacts.make_provenance`: spec hash, the artifacts read and their
sha256).
"""

from __future__ import annotations

import io
import json
import math
from pathlib import Path

import numpy as np

from .artifacts import make_provenance, to_plain
from .atomic import write_files
from .errors import ArtifactError, OutputError
from .simulation.controllers import LtiController, SmcController
from .simulation.runner import anti_windup_band

__all__ = ["FORMATS", "controller_data", "lti_data", "smc_data", "to_mat_bytes", "to_json_text", "c_sources",
           "export_controller"]

FORMATS = ("mat", "json", "c")

#: units of the exported content
UNITS = {
    "input": "rad (attitude error e = r - y_m; smc: measured attitude y_m and reference state x_ref)",
    "output": "rad (fin deflection from trim, u; the fin command is cmd = u + fin_trim)",
    "state": "controller state (no physical unit)",
    "Ts": "s", "sample_time": "s",
    "fin_trim": "rad", "max_angle": "rad", "max_rate": "rad/s", "aw_band": "rad",
    "x_trim": "x y z [m], phi theta psi [rad], u v w [m/s], p q r [rad/s]",
    "u_trim": "fins [rad], tau_X..Z [N], tau_K..N [N m], uc vc wc [m/s], *_dot [m/s^2]",
}


def _check(name, fmt=None):
    from .api import CONTROLLERS
    if name not in CONTROLLERS:
        raise ArtifactError(f"--controller: expected one of {', '.join(CONTROLLERS)}, got {name!r}")
    if fmt is not None and fmt not in FORMATS:
        raise ArtifactError(f"--to: expected one of {', '.join(FORMATS)}, got {fmt!r}")


def _common(run, name: str) -> dict:
    from .api import CONTROLLERS
    from .vehicle.model import build_model
    study = run.study
    model = build_model(study.vehicle)
    op = run.operating_point()
    n = model.n_fins
    design = run.artifact(CONTROLLERS[name])
    lin = run.artifact("linearize")
    prov = make_provenance("controller_export", f"auvctl export --controller {name}", study,
                           {"controller": name}, parents=[lin.path, design.path])
    files = {str(design.path.parent / k): v for k, v in (design.manifest.get("files") or {}).items()}
    prov["data_files"] = [{"path": p, "sha256": h} for p, h in files.items()]
    return {
        "controller": name, "study": study.spec["name"],
        "operating_point": {"x_trim": op.x, "state_names": list(op.state_names), "u_trim": op.u,
                            "input_names": list(op.input_names)},
        "fins": {"names": list(model.fins.names), "trim": op.u[:n].copy(),
                 "max_angle": np.asarray(model.fins.max_angle, float),
                 "max_rate": np.asarray(model.fins.max_rate, float)},
        "units": dict(UNITS),
        "provenance": prov,
    }, model


def lti_data(ctrl: LtiController, fin_trim, max_angle, aw_band, *, input_names, output_names) -> dict:
    """The exported content of a sampled linear controller (the simulator's :class:`LtiController`).

    ``aw_band`` [rad]: the half-width of the band around the fin angle that u_sat is clipped
    to (:func:`auvctl.simulation.runner.anti_windup_band`; inf: the angle limit only).
    """
    L = ctrl.Lk
    nx, nu = ctrl.Ak.shape[0], ctrl.Ck.shape[0]
    return {
        "kind": "lti",
        "description": ("e = r - y_m; u = C x + D e; cmd = clip(u + fins.trim, +/- fins.max_angle); "
                        "x+ = A x + B e + L (u_sat - u), u_sat - u = clip(cmd, fin +/- aw_band) - (u + fins.trim) "
                        "(zero without anti-windup or when nothing saturates)"),
        "A": np.asarray(ctrl.Ak, float), "B": np.asarray(ctrl.Bk, float), "C": np.asarray(ctrl.Ck, float),
        "D": np.asarray(ctrl.Dk, float), "Ts": float(ctrl.dt), "sample_time": float(ctrl.dt),
        "L": np.asarray(L, float) if L.shape[1] else np.zeros((nx, 0)),
        "anti_windup": ctrl.anti_windup if L.shape[1] else "none",
        "aw_band": np.asarray(aw_band, float),
        "input_names": list(input_names), "output_names": list(output_names),
        "state_names": [f"x{i}" for i in range(nx)],
        "fin_trim": np.asarray(fin_trim, float), "max_angle": np.asarray(max_angle, float),
        "n_outputs": nu,
    }


def smc_data(ctrl: SmcController, fin_trim, max_angle, *, output_names) -> dict:
    """The exported content of the simulator's :class:`SmcController` (law + discrete Kalman)."""
    return {
        "kind": "smc",
        "description": ("x_filt = x_pred + M (y_m - C x_pred); e = [x_I; x_filt - x_ref]; v = G e; "
                        "cmd = clip(v[:m] + rho v[m:2m] / (||v[2m:]|| + delta) + fins.trim + F_ff x_ref, "
                        "+/- fins.max_angle); x_pred+ = Ad x_filt + Bd (cmd - fins.trim); "
                        "x_I+ = x_I + kappa Ts (x_ref[:n_I] - y_m[:n_I]), kappa = min(1, delta / ||v[2m:]||), "
                        "held when a command is at its angle limit"),
        "law": {"G": np.asarray(ctrl.G, float), "rho": float(ctrl.rho), "delta": float(ctrl.delta),
                "F_ff": np.asarray(ctrl.F_ff, float), "n_integrators": int(ctrl.n_integrators)},
        "estimator": {"Ad": np.asarray(ctrl.Ad, float), "Bd": np.asarray(ctrl.Bd, float),
                      "C": np.asarray(ctrl.C, float), "M": np.asarray(ctrl.M, float)},
        "sample_time": float(ctrl.dt),
        "output_names": list(output_names),
        "fin_trim": np.asarray(fin_trim, float), "max_angle": np.asarray(max_angle, float),
    }


def controller_data(run, name: str) -> dict:
    """Everything exported for controller ``name`` of ``run`` (an :class:`auvctl.api.Run`)."""
    _check(name)
    base, model = _common(run, name)
    ctrl = run.sampled_controller(name)
    fins = base["fins"]
    inputs = [f"e_{o}" for o in ("phi", "theta", "psi")]
    outputs = [f"delta_{f}" for f in fins["names"]]
    if isinstance(ctrl, LtiController):
        settings = run.settings()
        band = anti_windup_band(model.fins.max_rate if ctrl.aw_rate_limit else np.full(model.n_fins, np.inf),
                                settings.actuator_time_constant, ctrl.dt)
        data = lti_data(ctrl, fins["trim"], fins["max_angle"], band, input_names=inputs, output_names=outputs)
        K = run.controller(name)
        data["continuous"] = {"A": K.A, "B": K.B, "C": K.C, "D": K.D}
    else:
        data = smc_data(ctrl, fins["trim"], fins["max_angle"], output_names=outputs)
        K = run.controller(name).linearized()
        data.update({"A": K.A, "B": K.B, "C": K.C, "D": K.D, "Ts": 0.0, "input_names": inputs,
                     "state_names": [f"x{i}" for i in range(K.nstates)],
                     "linearized": "A, B, C, D: the continuous small-signal equivalent u = K(s) e inside "
                                   "the boundary layer (analyze); the controller that runs is law + estimator"})
    data.update(base)
    return data


# --- .mat and JSON -------------------------------------------------------------------------------------


def _for_mat(obj):
    """Content as savemat takes it: dicts -> structs, lists of text -> cell arrays, None dropped."""
    if isinstance(obj, dict):
        return {str(k): _for_mat(v) for k, v in obj.items() if v is not None}
    if isinstance(obj, (list, tuple)):
        if all(isinstance(v, str) for v in obj):
            cell = np.empty((1, len(obj)), dtype=object)
            cell[0, :] = list(obj)
            return cell
        return np.asarray(obj, float)
    if isinstance(obj, (bool, np.bool_)):
        return int(obj)
    return obj


def to_mat_bytes(data: dict) -> bytes:
    """The content as a MATLAB 5 .mat file (scipy.io.savemat); ``provenance`` as a struct of text
    fields plus ``provenance_json`` (the full record)."""
    from scipy.io import savemat
    prov = data.get("provenance") or {}
    spec = prov.get("spec") or {}
    flat = {"spec_path": spec.get("path"), "spec_sha256": spec.get("sha256"),
            "vehicle_sha256": spec.get("vehicle_sha256"), "auvctl": (prov.get("tool") or {}).get("auvctl"),
            "git_commit": (prov.get("tool") or {}).get("git_commit") or "", "created": prov.get("created")}
    for i, p in enumerate(prov.get("parents") or []):
        flat[f"artifact{i}_path"], flat[f"artifact{i}_sha256"] = p["path"], p["sha256"]
    content = {k: v for k, v in data.items() if k != "provenance"}
    content["provenance"] = flat
    content["provenance_json"] = json.dumps(to_plain(prov), sort_keys=True)
    buf = io.BytesIO()
    savemat(buf, _for_mat(content), do_compression=False, oned_as="column")
    return buf.getvalue()


def to_json_text(data: dict) -> str:
    """The content as JSON (floats as Python's shortest round-trip repr: full precision)."""
    return json.dumps(to_plain(data), indent=1, allow_nan=False) + "\n"


# --- C99 -----------------------------------------------------------------------------------------------


def _num(v) -> str:
    v = float(v)
    if math.isnan(v):
        return "NAN"
    if math.isinf(v):
        return "INFINITY" if v > 0 else "(-INFINITY)"
    return repr(v)


def _const(name: str, a, comment: str) -> str:
    a = np.atleast_1d(np.asarray(a, float))
    values = ", ".join(_num(v) for v in a.ravel()) or "0.0"
    shape = "x".join(str(s) for s in a.shape)
    return f"/* {comment} ({shape}, row-major) */\nstatic const double {name}[{max(a.size, 1)}] = {{{values}}};\n"


def _matvec_c(out: str, M: str, rows: int, cols: int, v: str, indent: str = "    ") -> str:
    """C loop: out[i] = M[i, :] v (accumulated from 0.0 in column order, as the simulator)."""
    lines = [f"for (i = 0; i < {rows}; ++i) {{", "    double acc = 0.0;",
             f"    for (j = 0; j < {cols}; ++j) acc += {M}[i * {cols} + j] * {v}[j];", f"    {out}[i] = acc;", "}"]
    return "".join(indent + line + "\n" for line in lines)


def _header(data: dict, prefix: str, body: str) -> str:
    prov = data.get("provenance") or {}
    spec = prov.get("spec") or {}
    parents = "\n".join(f" *   {p['path']} sha256 {p['sha256']}" for p in prov.get("parents") or [])
    return (f"/* {prefix}: controller '{data['controller']}' of study '{data.get('study')}', exported by auvctl "
            f"{(prov.get('tool') or {}).get('auvctl')}\n"
            f" * spec {spec.get('path')} sha256 {spec.get('sha256')}\n"
            f" * from the artifacts\n{parents}\n"
            f" * {body}\n */\n")


def _lti_c(data: dict, prefix: str) -> dict:
    P = prefix.upper()
    A, B, C, D, L = (np.atleast_2d(np.asarray(data[k], float)) for k in ("A", "B", "C", "D", "L"))
    nx, ny, nu = A.shape[0] if A.size else 0, D.shape[1], D.shape[0]
    aw = L.shape[1] == nu and nx > 0
    doc = ("Sampled linear controller (the simulator's): e = r - y_m; u = C x + D e;\n"
           " * cmd = clip(u + FIN_TRIM, +/- MAX_ANGLE); x+ = A x + B e + L (u_sat - u) with\n"
           " * u_sat - u = clip(cmd, fin +/- AW_BAND) - (u + FIN_TRIM) (anti-windup: "
           f"{data.get('anti_windup')}).\n"
           f" * Units: r, y_m [rad] (phi, theta, psi relative to the trim), fin and cmd [rad] (absolute fin\n"
           f" * angles), sample time {data['Ts']!r} s: call {prefix}_step once per sample.")
    h = _header(data, prefix, doc) + (
        f"#ifndef {P}_H\n#define {P}_H\n\n"
        f"#define {P}_NX {nx}      /* controller states */\n"
        f"#define {P}_NY {ny}      /* attitude errors (phi, theta, psi) */\n"
        f"#define {P}_NU {nu}      /* fins: {', '.join(data['output_names'])} */\n"
        f"#define {P}_TS {data['Ts']!r}  /* sample time [s] */\n\n"
        f"typedef struct {{\n    double x[{max(nx, 1)}];\n}} {prefix}_state;\n\n"
        f"/* zero state (the simulator's initial state) */\n"
        f"void {prefix}_init({prefix}_state *s);\n"
        f"/* one sample: reference r[NY] and measurement y_m[NY] [rad], the fins' angles fin[NU] at the\n"
        f" * sample [rad] (used by the anti-windup); writes the fin commands cmd[NU] [rad] */\n"
        f"void {prefix}_step({prefix}_state *s, const double r[{P}_NY], const double y_m[{P}_NY],\n"
        f"                 const double fin[{P}_NU], double cmd[{P}_NU]);\n\n#endif\n")
    consts = "".join([
        _const("A", A, "x+ = A x + ..."), _const("B", B, "... + B e"), _const("C", C, "u = C x + ..."),
        _const("D", D, "... + D e"), _const("L", L, "anti-windup gain on u_sat - u") if aw else "",
        _const("FIN_TRIM", data["fin_trim"], "fin angles at trim [rad]"),
        _const("MAX_ANGLE", data["max_angle"], "fin angle limits [rad]"),
        _const("AW_BAND", data["aw_band"], "band around the fin angle the fins follow within a sample [rad]")
        if aw else ""])
    step = [f"void {prefix}_step({prefix}_state *s, const double r[{P}_NY], const double y_m[{P}_NY],\n"
            f"                 const double fin[{P}_NU], double cmd[{P}_NU])\n{{\n"
            f"    double e[{ny}], ux[{nu}], ue[{nu}], u[{nu}], xa[{max(nx, 1)}], xb[{max(nx, 1)}];\n"
            f"    int i, j;\n"
            f"    for (i = 0; i < {ny}; ++i) e[i] = r[i] - y_m[i];\n",
            _matvec_c("ux", "C", nu, nx, "s->x"), _matvec_c("ue", "D", nu, ny, "e"),
            f"    for (i = 0; i < {nu}; ++i) {{\n        u[i] = ux[i] + ue[i];\n"
            f"        cmd[i] = u[i] + FIN_TRIM[i];\n"
            f"        if (cmd[i] > MAX_ANGLE[i]) cmd[i] = MAX_ANGLE[i];\n"
            f"        else if (cmd[i] < -MAX_ANGLE[i]) cmd[i] = -MAX_ANGLE[i];\n    }}\n",
            _matvec_c("xa", "A", nx, nx, "s->x"), _matvec_c("xb", "B", nx, ny, "e"),
            f"    for (i = 0; i < {nx}; ++i) xa[i] += xb[i];\n"]
    if aw:
        step.append(
            f"    {{\n        double dsat[{nu}], xl[{nx}];\n        int active = 0;\n"
            f"        for (i = 0; i < {nu}; ++i) {{\n            double c = cmd[i];\n"
            f"            if (c > fin[i] + AW_BAND[i]) c = fin[i] + AW_BAND[i];\n"
            f"            else if (c < fin[i] - AW_BAND[i]) c = fin[i] - AW_BAND[i];\n"
            f"            dsat[i] = c - (u[i] + FIN_TRIM[i]);\n            if (dsat[i] != 0.0) active = 1;\n"
            f"        }}\n        if (active) {{\n"
            + _matvec_c("xl", "L", nx, nu, "dsat", " " * 12)
            + f"            for (i = 0; i < {nx}; ++i) xa[i] += xl[i];\n        }}\n    }}\n")
    else:
        step.append("    (void)fin;\n")
    step.append(f"    for (i = 0; i < {nx}; ++i) s->x[i] = xa[i];\n}}\n")
    c = (_header(data, prefix, "Generated code: do not edit (re-export instead).")
         + f'#include <math.h>\n#include "{prefix}.h"\n\n' + consts
         + f"\nvoid {prefix}_init({prefix}_state *s)\n{{\n    int i;\n"
           f"    for (i = 0; i < {max(nx, 1)}; ++i) s->x[i] = 0.0;\n}}\n\n" + "".join(step))
    main = _harness(prefix, [("r", f"{P}_NY"), ("y_m", f"{P}_NY"), ("fin", f"{P}_NU")], f"{P}_NU",
                    f"{prefix}_step(&s, r, y_m, fin, cmd);",
                    "one sample per line: r[NY] y_m[NY] fin[NU] (rad)")
    return {f"{prefix}.h": h, f"{prefix}.c": c, f"{prefix}_main.c": main}


def _smc_c(data: dict, prefix: str) -> dict:
    P = prefix.upper()
    law, est = data["law"], data["estimator"]
    G, F = np.atleast_2d(law["G"]), np.asarray(law["F_ff"], float)
    Ad, Bd, Cm, M = (np.atleast_2d(est[k]) for k in ("Ad", "Bd", "C", "M"))
    nx, ny, nu, ni, ng = Ad.shape[0], Cm.shape[0], Bd.shape[1], int(law["n_integrators"]), G.shape[0]
    ff = F.ndim == 2 and F.shape[0] == nu
    doc = ("Sliding mode controller (the simulator's): current-form Kalman filter\n"
           " * x_filt = x_pred + M (y_m - C x_pred); e = [x_I; x_filt - x_ref]; v = G e;\n"
           " * cmd = clip(v[:NU] + RHO v[NU:2NU] / (||v[2NU:]|| + DELTA) + FIN_TRIM + F_FF x_ref, +/- MAX_ANGLE);\n"
           " * x_pred+ = Ad x_filt + Bd (cmd - FIN_TRIM); x_I+ = x_I + kappa TS (x_ref[i] - y_m[i]),\n"
           " * kappa = min(1, DELTA / ||v[2NU:]||), held while a command is at its angle limit.\n"
           f" * Units: y_m [rad] (phi, theta, psi relative to the trim), x_ref [rad, m/s, rad/s] the\n"
           f" * reference state (deviation from the trim), cmd [rad] (absolute fin angles);\n"
           f" * sample time {data['sample_time']!r} s: call {prefix}_step once per sample.")
    h = _header(data, prefix, doc) + (
        f"#ifndef {P}_H\n#define {P}_H\n\n"
        f"#define {P}_NX {nx}      /* estimator states */\n"
        f"#define {P}_NI {ni}      /* integrators of the attitude error */\n"
        f"#define {P}_NY {ny}      /* measured attitude (phi, theta, psi) */\n"
        f"#define {P}_NU {nu}      /* fins: {', '.join(data['output_names'])} */\n"
        f"#define {P}_TS {data['sample_time']!r}  /* sample time [s] */\n\n"
        f"typedef struct {{\n    double x_pred[{nx}];   /* predicted state estimate */\n"
        f"    double x_int[{max(ni, 1)}];    /* integrators */\n}} {prefix}_state;\n\n"
        f"/* zero state (the simulator's initial state) */\n"
        f"void {prefix}_init({prefix}_state *s);\n"
        f"/* one sample: reference state x_ref[NX] and measurement y_m[NY]; writes cmd[NU] [rad] */\n"
        f"void {prefix}_step({prefix}_state *s, const double x_ref[{P}_NX], const double y_m[{P}_NY],\n"
        f"                 double cmd[{P}_NU]);\n\n#endif\n")
    consts = "".join([
        _const("G", G, "stacked law gain: linear part, N, M"),
        _const("F_FF", F, "reference feed-forward") if ff else "",
        _const("AD", Ad, "estimator"), _const("BD", Bd, "estimator input"), _const("CM", Cm, "measurement"),
        _const("MK", M, "Kalman gain (current form)"),
        _const("FIN_TRIM", data["fin_trim"], "fin angles at trim [rad]"),
        _const("MAX_ANGLE", data["max_angle"], "fin angle limits [rad]"),
        f"static const double RHO = {_num(law['rho'])};\nstatic const double DELTA = {_num(law['delta'])};\n"
        f"static const double TS = {_num(data['sample_time'])};\n"])
    body = (f"void {prefix}_step({prefix}_state *s, const double x_ref[{P}_NX], const double y_m[{P}_NY],\n"
            f"                 double cmd[{P}_NU])\n{{\n"
            f"    double innov[{ny}], xf[{nx}], e[{ni + nx}], v[{ng}], du[{nu}], xa[{nx}], xb[{nx}];\n"
            f"    double nm = 0.0, kappa, den;\n    int i, j, clipped = 0;\n"
            f"    for (i = 0; i < {ny}; ++i) {{\n        double acc = y_m[i];\n"
            f"        for (j = 0; j < {nx}; ++j) acc -= CM[i * {nx} + j] * s->x_pred[j];\n"
            f"        innov[i] = acc;\n    }}\n"
            f"    for (i = 0; i < {nx}; ++i) {{\n        xf[i] = s->x_pred[i];\n"
            f"        for (j = 0; j < {ny}; ++j) xf[i] += MK[i * {ny} + j] * innov[j];\n    }}\n"
            f"    for (i = 0; i < {ni}; ++i) e[i] = s->x_int[i];\n"
            f"    for (i = 0; i < {nx}; ++i) e[{ni} + i] = xf[i] - x_ref[i];\n"
            + _matvec_c("v", "G", ng, ni + nx, "e")
            + f"    for (i = {2 * nu}; i < {ng}; ++i) nm += v[i] * v[i];\n"
              f"    kappa = sqrt(nm) <= DELTA ? 1.0 : DELTA / sqrt(nm);\n"
              f"    den = sqrt(nm) + DELTA;\n"
              f"    for (i = 0; i < {nu}; ++i) {{\n        double c = v[i];\n"
              f"        if (den > 0.0) c += RHO / den * v[{nu} + i];\n        cmd[i] = c + FIN_TRIM[i];\n    }}\n")
    if ff:
        body += (f"    {{\n        double f[{nu}];\n"
                 + _matvec_c("f", "F_FF", nu, nx, "x_ref", " " * 8)
                 + f"        for (i = 0; i < {nu}; ++i) cmd[i] += f[i];\n    }}\n")
    body += (f"    for (i = 0; i < {nu}; ++i) {{\n"
             f"        if (cmd[i] > MAX_ANGLE[i]) cmd[i] = MAX_ANGLE[i];\n"
             f"        else if (cmd[i] < -MAX_ANGLE[i]) cmd[i] = -MAX_ANGLE[i];\n"
             f"        du[i] = cmd[i] - FIN_TRIM[i];\n"
             f"        if (fabs(cmd[i]) >= MAX_ANGLE[i]) clipped = 1;\n    }}\n"
             + _matvec_c("xa", "AD", nx, nx, "xf") + _matvec_c("xb", "BD", nx, nu, "du")
             + f"    for (i = 0; i < {nx}; ++i) s->x_pred[i] = xa[i] + xb[i];\n"
               f"    if (!clipped)\n        for (i = 0; i < {ni}; ++i) s->x_int[i] += kappa * TS * (x_ref[i] - y_m[i]);\n"
               "}\n")
    c = (_header(data, prefix, "Generated code: do not edit (re-export instead).")
         + f'#include <math.h>\n#include "{prefix}.h"\n\n' + consts
         + f"\nvoid {prefix}_init({prefix}_state *s)\n{{\n    int i;\n"
           f"    for (i = 0; i < {nx}; ++i) s->x_pred[i] = 0.0;\n"
           f"    for (i = 0; i < {max(ni, 1)}; ++i) s->x_int[i] = 0.0;\n}}\n\n" + body)
    main = _harness(prefix, [("x_ref", f"{P}_NX"), ("y_m", f"{P}_NY")], f"{P}_NU",
                    f"{prefix}_step(&s, x_ref, y_m, cmd);", "one sample per line: x_ref[NX] y_m[NY]")
    return {f"{prefix}.h": h, f"{prefix}.c": c, f"{prefix}_main.c": main}


def _harness(prefix: str, inputs, n_out: str, call: str, line: str) -> str:
    decl = "\n".join(f"    double {n}[{size}];" for n, size in inputs)
    reads = "".join(f"        if (read_values(in, {n}, {size}, &got) != 0) break;\n" for n, size in inputs)
    return (f"/* Harness of {prefix}: {line}, from the file given as argument or stdin;\n"
            f" * prints the fin commands of each sample (cmd[{n_out}], rad, %.17g) on one line.\n"
            f" * Build: cc -std=c99 -O2 -o {prefix} {prefix}.c {prefix}_main.c -lm */\n"
            f'#include <stdio.h>\n#include "{prefix}.h"\n\n'
            "/* read n doubles; 0: all read, 1: end of input before the first, 2: a partial line */\n"
            "static int read_values(FILE *in, double *v, int n, int *got)\n{\n    int i;\n"
            "    for (i = 0; i < n; ++i) {\n        if (fscanf(in, \"%lf\", &v[i]) != 1)\n"
            "            return (i == 0 && *got == 0) ? 1 : 2;\n        ++*got;\n    }\n    return 0;\n}\n\n"
            "int main(int argc, char **argv)\n{\n"
            f"    FILE *in = stdin;\n    {prefix}_state s;\n{decl}\n    double cmd[{n_out}];\n"
            "    int i, got, status = 0;\n"
            "    if (argc > 1 && (in = fopen(argv[1], \"r\")) == NULL) {\n"
            "        perror(argv[1]);\n        return 1;\n    }\n"
            f"    {prefix}_init(&s);\n    for (;;) {{\n        got = 0;\n{reads}"
            f"        {call}\n"
            f"        for (i = 0; i < {n_out}; ++i) printf(i ? \" %.17g\" : \"%.17g\", cmd[i]);\n"
            "        printf(\"\\n\");\n    }\n"
            "    if (got != 0) {\n        fprintf(stderr, \"incomplete sample at the end of the input\\n\");\n"
            "        status = 2;\n    }\n"
            "    if (in != stdin) fclose(in);\n    return status;\n}\n")


def c_sources(data: dict, prefix: str | None = None) -> dict:
    """C99 sources ``{file name: text}``: ``<prefix>.h``, ``<prefix>.c``, ``<prefix>_main.c``."""
    prefix = prefix or f"auvctl_{data['controller']}"
    return _lti_c(data, prefix) if data["kind"] == "lti" else _smc_c(data, prefix)


# --- files ---------------------------------------------------------------------------------------------


def export_controller(run, controller: str, to: str, out=None) -> list[Path]:
    """Export ``controller`` of ``run`` (a :class:`auvctl.api.Run` or a run folder) as ``to``.

    ``out``: the file (``mat``, ``json``; a folder: the default name inside it) or the
    folder (``c``) to write; default ``<study>_<controller>.<to>`` or
    ``<study>_<controller>_c/`` in the current folder. Returns the paths written
    (atomically, all or nothing).

    Raises
    ------
    ArtifactError
        Unknown controller or format, or a missing design artifact (naming the command).
    OutputError
        The output cannot be written (nothing is written then).
    """
    from .api import Run
    _check(controller, to)
    run = run if isinstance(run, Run) else Run(run)
    data = controller_data(run, controller)
    stem = f"{data['study']}_{controller}"
    if to == "c":
        folder = Path(out) if out is not None else Path.cwd() / f"{stem}_c"
        if folder.exists() and not folder.is_dir():
            raise OutputError(f"{folder}: cannot write the C sources there (a file, not a folder)")
        files = [(folder / name, text.encode("utf-8")) for name, text in c_sources(data).items()]
    else:
        path = Path(out) if out is not None else Path.cwd() / f"{stem}.{to}"
        if path.is_dir():
            path = path / f"{stem}.{to}"
        payload = to_mat_bytes(data) if to == "mat" else to_json_text(data).encode("utf-8")
        files = [(path, payload)]
    for parent in files[0][0].parents:
        if parent.exists():
            if not parent.is_dir():
                raise OutputError(f"{files[0][0]}: cannot write: {parent} is a file, not a folder; nothing was written")
            break
    write_files(files)
    return [p for p, _ in files]
