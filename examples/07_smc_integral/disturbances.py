"""Constant disturbances on the nonlinear vehicle for the SMC of one or more run folders.

    python3 examples/07_smc_integral/disturbances.py runs/nps_auv2_3ms runs/example7

For each folder (after ``auvctl run``): the sliding mode controller of its
``design_smc`` artifact, held at the trim with

- a 1 deg bias on each rudder fin from t = 0 (analyze's fin bias: the trim's fin angles
  shifted, unknown to the controller and its estimator), 100 s;
- the 0.5 m/s beam current of analyze (scenario key ``current``), 100 s;
- case C's output uncertainty y_m = (I + Delta_o) y without noise, the study's 0.1 rad ramps,
  60 s, against the sensor floor |(I + Delta_o)^-1 r - r|.

Prints the peak (case C: after the ramps) and final attitude error per channel [rad] and
the time after which the heading error stays within 0.01 rad [s].
"""

import sys
from pathlib import Path

import numpy as np

from auvctl.analysis.input_side import fin_group
from auvctl.artifacts import read_artifact
from auvctl.simulation.controllers import SmcController
from auvctl.simulation.runner import simulate
from auvctl.simulation.scenario import Scenario, measurement_floor, study_manoeuvre
from auvctl.spec import load_study
from auvctl.vehicle.model import build_model

DELTA_O = ((0.0, 0.0, 0.5), (0.0, 0.5, 0.0), (0.5, 0.0, 0.0))


def time_within(t, err, band=0.01):
    out = np.flatnonzero(np.abs(err) > band)
    return 0.0 if out.size == 0 else float(t[min(out[-1] + 1, len(t) - 1)])


def main(folders):
    np.set_printoptions(formatter={"float": "{:.3e}".format})
    model = build_model(load_study("study").vehicle)
    print(f"sensor floor of case C: {measurement_floor({'references': study_manoeuvre(0.1), 'output_uncertainty': DELTA_O})}")
    for folder in folders:
        lin = read_artifact(Path(folder) / "linearize.yaml", kind="linear_model").arrays
        ctrl = SmcController.from_arrays(read_artifact(Path(folder) / "design_smc.yaml", kind="smc_design").arrays)
        x_trim, u_trim = lin["x_trim"], lin["u_trim"]
        group = fin_group(lin["B"], lin["states"], lin["inputs"], "rudder")
        biased = u_trim.copy()
        biased[:model.n_fins] += group.weights * np.radians(1.0)
        cases = (("fin bias", biased, Scenario("fin_bias", 100.0, {})),
                 ("current", u_trim, Scenario("current", 100.0, {}, current=(0.0, 0.5, 0.0))),
                 ("C quiet", u_trim, Scenario("C_quiet", 60.0, study_manoeuvre(0.1), output_uncertainty=DELTA_O)))
        print(f"{folder} (integrators: {ctrl.n_integrators})")
        for name, u, sc in cases:
            res = simulate(model, x_trim, u, ctrl, sc)
            e = res.attitude - res.references
            start = 0 if name != "C quiet" else int(25.0 / ctrl.dt)  # after the ramps
            line = f"  {name:9s} peak {np.abs(e[start:]).max(0)} final {e[-1]}"
            if name != "C quiet":
                line += f" heading within 0.01 rad after {time_within(res.t, e[:, 2]):.2f} s"
            print(line)


if __name__ == "__main__":
    main(sys.argv[1:])
