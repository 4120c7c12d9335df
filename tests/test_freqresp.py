"""The one frequency-response evaluator and the one frequency-grid rule (auvctl/freqresp.py).

Expected values: python-control 0.10.2's ``frequency_response`` (a second implementation,
slycot TB05AD / Hessenberg form) on random stable models, continuous and discrete; the closed
form 1/(s + a) of a first-order system; D at omega = inf (the limit of C (sI - A)^-1 B + D).
"""

import control
import numpy as np
import pytest

from auvctl.analysis.blocks import MuError
from auvctl.errors import DesignError
from auvctl.freqresp import StateSpaceResponse, check_omega, response, ss_response


def _random_stable(n, p, m, seed, dt=0):
    sys = control.drss(n, p, m, strictly_proper=False) if dt else control.rss(n, p, m, strictly_proper=False)
    rng = np.random.default_rng(seed)
    return control.ss(sys.A, sys.B, sys.C, rng.normal(size=(p, m)), dt)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_matches_python_control_continuous(seed):
    np.random.seed(seed)  # control.rss draws from numpy's global generator
    sys = _random_stable(7, 3, 2, seed)
    w = np.logspace(-3, 3, 50)
    ref = np.moveaxis(control.frequency_response(sys, w, squeeze=False).complex, -1, 0)
    np.testing.assert_allclose(response(sys, w), ref, rtol=1e-9, atol=1e-12)


def test_matches_python_control_discrete():
    np.random.seed(5)
    sys = _random_stable(5, 2, 2, 5, dt=0.1)
    w = np.linspace(0.01, np.pi / 0.1, 40)
    ref = np.moveaxis(control.frequency_response(sys, w, squeeze=False).complex, -1, 0)
    np.testing.assert_allclose(response(sys, w), ref, rtol=1e-9, atol=1e-12)


def test_first_order_closed_form_and_infinity():
    # G(s) = 1 / (s + 2) + 0.5: at w = 2, 1/(2 + 2j) + 0.5; at infinity D = 0.5
    g = ss_response([[-2.0]], [[1.0]], [[1.0]], [[0.5]], [2.0, np.inf])
    assert g.shape == (2, 1, 1)
    assert g[0, 0, 0] == pytest.approx(1 / (2 + 2j) + 0.5, rel=1e-14)
    assert g[1, 0, 0] == 0.5


def test_static_gain_and_pole_on_the_grid():
    # no states: G = D at every frequency; a pole at s = 0 evaluated at w = 0: singular
    D = np.array([[1.0, 2.0]])
    assert np.array_equal(ss_response(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), D, [1.0, 3.0]),
                          np.broadcast_to(D, (2, 1, 2)).astype(complex))
    with pytest.raises(np.linalg.LinAlgError, match="singular"):
        StateSpaceResponse.of([[0.0]], [[1.0]], [[1.0]], [[0.0]])([0.0, 1.0])


def test_one_grid_rule_with_the_callers_error():
    # the rule: 1-D, at least min_points, finite, >= 0 (> 0 with positive), strictly increasing
    assert np.array_equal(check_omega([0.0, 1.0, 2.0]), [0.0, 1.0, 2.0])
    with pytest.raises(MuError, match="omega must be finite, >= 0 and strictly increasing"):
        check_omega([1.0, 0.5], error=MuError)
    with pytest.raises(DesignError, match="final_omega must be finite, > 0 and strictly increasing"):
        check_omega([0.0, 1.0], "final_omega", positive=True, error=DesignError)
    with pytest.raises(DesignError, match="at least 8 frequencies"):
        check_omega(np.logspace(0, 1, 5), min_points=8, error=DesignError)
    with pytest.raises(ValueError, match="finite"):
        check_omega([1.0, np.nan])
