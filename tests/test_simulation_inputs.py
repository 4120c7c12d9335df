"""simulate() checks controller sizes and the sample time against the model before the compiled loop.

Today's compiled loop indexes the controller's output by the model's fin count: a controller with
fewer outputs than fins made it read past the end of an array (finding 5).
"""

from dataclasses import replace

import numpy as np
import pytest

from auvctl.errors import SimulationError
from auvctl.simulation.controllers import LtiController, SmcController
from auvctl.simulation.runner import simulate
from auvctl.simulation.scenario import Scenario
from auvctl.spec import load_study
from auvctl.vehicle.model import build_model


@pytest.fixture(scope="module")
def model():
    return build_model(load_study("study").vehicle)


SC = Scenario(name="S", duration=0.5, references={"psi": {"kind": "step", "time": 0.1, "value": 0.05}})
X0 = np.zeros(12)
X0[6] = 3.0
U0 = np.zeros(14)


def _static(rows, cols=3, dt=0.01):
    # a static gain u = D e (no states): the simplest LTI controller
    return LtiController.from_continuous(np.zeros((0, 0)), np.zeros((0, cols)), np.zeros((rows, 0)),
                                         0.01 * np.ones((rows, cols)), dt)


def test_a_controller_with_too_few_outputs_is_refused(model):
    # 4 outputs for the 8 fins of the NPS AUV II
    with pytest.raises(SimulationError, match=r"controller 'mu' does not fit the model \(8 fins\): Ck .* must be "
                                              r"8x0, got 4x0; Dk .* must be 8x3, got 4x3"):
        simulate(model, X0, U0, _static(4), SC)


def test_a_controller_with_the_wrong_error_width_is_refused(model):
    with pytest.raises(SimulationError, match=r"Dk .* must be 8x3, got 8x2"):
        simulate(model, X0, U0, _static(8, cols=2), SC)


@pytest.mark.parametrize("dt, message", [(0.0, "must be a finite number > 0"), (float("nan"), "finite number > 0"),
                                         (1.0, "must not exceed the scenario duration 0.5 s")])
def test_the_sample_time_is_checked(model, dt, message):
    with pytest.raises(SimulationError, match=message):
        simulate(model, X0, U0, _static(8, dt=dt), SC)


def test_an_smc_law_for_another_fin_count_is_refused(model):
    # an SMC law sized for 4 fins: G has 2*4 + 3 rows, Bd 4 columns
    smc = SmcController(G=np.zeros((11, 9)), rho=0.1, delta=0.01, F_ff=np.zeros((0, 9)), Ad=np.eye(9),
                        Bd=np.zeros((9, 4)), C=np.zeros((3, 9)), M=np.zeros((9, 3)), dt=0.01)
    with pytest.raises(SimulationError, match=r"G must have more than 2 x 8 rows .* got 11; Bd .* must be 9x8, "
                                              r"got 9x4"):
        simulate(model, X0, U0, smc, SC)


def test_a_fitting_controller_still_runs(model):
    # the check must not refuse a correct controller: 8 outputs, 3 errors; the run completes
    res = simulate(model, X0, U0, _static(8), replace(SC, references={}))
    assert res.status == "completed" and res.commands.shape == (50, 8)
