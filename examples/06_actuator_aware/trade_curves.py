"""Trade curves behind issue 12's fin targets: case-A IAE against the time a fin spends at its rate limit.

    auvctl run study_actuator_aware -o runs/aa
    python3 examples/06_actuator_aware/trade_curves.py runs/aa smc     # 192 SMC designs, a few minutes
    python3 examples/06_actuator_aware/trade_curves.py runs/aa mu      # 5 mu designs, about a minute each
    python3 examples/06_actuator_aware/trade_curves.py runs/aa noise   # noise alone, zero reference

Every design is made by the stage functions (``auvctl.stages.design_smc.run``,
``design_mu.run``) on ``specs/study_actuator_aware.yaml`` with some keys overridden, into
a scratch folder holding a copy of the run's linearize artifact, and simulated on the
nonlinear vehicle (case A of the spec; the metrics of ``auvctl.simulation.metrics``).
``smc`` prints, for each bound on the rate-limited time, the smallest IAE a design of the
grid reaches with no fin at its angle limit and overshoot under 10 %; ``mu`` prints the
corner, mu upper bound, IAE, overshoot and rate-limited time per rate margin; ``noise``
the rate-limited time of each controller of the run folder under case C's noise alone.
Results in docs/fin_targets.md.
"""

import copy
import itertools
import shutil
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

from auvctl.artifacts import read_artifact
from auvctl.simulation.controllers import LtiController, SmcController
from auvctl.simulation.metrics import channel_summary, run_metrics
from auvctl.simulation.runner import simulate
from auvctl.simulation.scenario import Scenario
from auvctl.spec import load_study
from auvctl.stages import design_mu, design_smc, linearize
from auvctl.stages import simulate as simulate_stage
from auvctl.threads import pin_threads
from auvctl.vehicle.compiled import pack
from auvctl.vehicle.model import build_model

STUDY = load_study("study_actuator_aware")
MODEL = build_model(STUDY.vehicle)
PACKED = pack(MODEL)
SETTINGS = simulate_stage.settings_from_spec(STUDY.spec["simulate"])
CASE_A = next(s for s in simulate_stage.scenarios_from_spec(STUDY.spec["simulate"]) if s.name == "A")
C = next(s for s in STUDY.spec["simulate"]["scenarios"] if s["name"] == "C")
NOISE = Scenario(name="noise", duration=C["duration"], references={}, noise_power=C["noise_power"], seed=C["seed"])


def _merge(d, u):
    for k, v in u.items():
        if isinstance(v, dict) and isinstance(d.get(k), dict):
            _merge(d[k], v)
        else:
            d[k] = v
    return d


def design(stage, section, overrides, run_dir, scratch):
    spec = _merge(copy.deepcopy(STUDY.spec), {section: overrides})
    for f in ("linearize.yaml", "linearize.npz"):
        shutil.copy(Path(run_dir) / f, Path(scratch) / f)
    art = read_artifact(stage.run(replace(STUDY, spec=spec), Path(scratch)), kind=stage.KIND)
    if stage is design_smc:
        return SmcController.from_arrays(art.arrays), art
    return LtiController.from_artifact(art.arrays), art


def case_a(controller, lin, scenario=CASE_A):
    res = simulate(MODEL, lin.arrays["x_trim"], lin.arrays["u_trim"], controller, scenario, SETTINGS, packed=PACKED)
    m = run_metrics(res, scenario)
    return channel_summary(m), m["fins"]


def smc_curve(run_dir, lin, scratch):
    rows = []
    for q, qr, pl, d, rho in itertools.product([100, 50, 25, 10], [1, 4], [0.5, 0.75, 1.0, 1.5, 2.0, 3.0],
                                               [0.01, 0.03], [0.1, 0.3]):
        over = {"Q_diagonal": [q, q, q, 1, 1, 1, qr, qr, qr], "phi_lambda": pl, "delta": d, "rho": rho,
                "integral_action": {"enabled": True, "Q_diagonal": [q * (pl / 10) ** 2] * 3}}
        try:
            c, _ = design(design_smc, "design_smc", over, run_dir, scratch)
        except Exception as exc:  # a design that fails its verification is not a point of the curve
            print(f"  skipped {over}: {exc}")
            continue
        cs, f = case_a(c, lin)
        rows.append((cs["iae_sum"], cs["overshoot_max_pct"], f["angle_limit_fraction"], f["rate_limit_fraction"], over))
    print(f"{len(rows)} SMC designs (integral action, the spec's estimator and feed-forward)")
    for bound in (0.0, 0.01, 0.02, 0.05, 0.10):
        ok = [r for r in rows if r[3] <= bound and r[2] == 0 and r[1] < 10]
        if ok:
            b = min(ok, key=lambda r: r[0])
            print(f"  rate-limited <= {100 * bound:4.1f} %: smallest IAE {b[0]:.3f} rad s (overshoot {b[1]:.1f} %, "
                  f"rate-limited {100 * b[3]:.1f} %) with {b[4]}")


def mu_curve(run_dir, lin, scratch):
    for margin in (0.9, 1.0, 1.2, 1.3, 1.5):
        c, art = design(design_mu, "design_mu", {"actuator_aware": {"rate_demand_margin": margin}}, run_dir, scratch)
        s = art.summary
        cs, f = case_a(c, lin)
        print(f"  rate margin {margin}: corner {s['weights']['actuator_aware']['corner_rad_s']:.3g} rad/s, mu upper "
              f"bound {s['mu_true_plant']['mu_upper_bound_peak']:.3f}, order {s['controller_order']}; case A IAE "
              f"{cs['iae_sum']:.3f} rad s, overshoot {cs['overshoot_max_pct']:.1f} %, angle limit "
              f"{100 * f['angle_limit_fraction']:.1f} %, rate-limited {100 * f['rate_limit_fraction']:.1f} %", flush=True)


def noise(run_dir, lin):
    names = STUDY.spec["simulate"]["controllers"]
    controllers, _ = simulate_stage.load_controllers(Path(run_dir), names)
    for c in controllers:
        _, f = case_a(c, lin, NOISE)
        print(f"  {c.name}: noise alone, a fin at its rate limit {100 * f['rate_limit_fraction']:.1f} % of the time")


if __name__ == "__main__":
    pin_threads()
    run_dir, what = sys.argv[1], sys.argv[2]
    lin = read_artifact(Path(run_dir) / linearize.MANIFEST, kind=linearize.KIND)
    with tempfile.TemporaryDirectory() as scratch:
        {"smc": lambda: smc_curve(run_dir, lin, scratch), "mu": lambda: mu_curve(run_dir, lin, scratch),
         "noise": lambda: noise(run_dir, lin)}[what]()
