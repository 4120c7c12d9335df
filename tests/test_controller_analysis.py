"""The analysis of one controller (auvctl/analysis/controller_analysis.py), the library half of ``analyze``.

Expected values: closed forms of the SISO loop G = 1/(s + 1), K = k (S = (s + 1)/(s + 1 + k), K S = k S,
closed-loop pole -1 - k); ``weighted_peak`` by hand.
"""

import control
import numpy as np
import pytest

from auvctl.analysis.controller_analysis import analyse_controller, weighted_peak


def test_weighted_peak_by_hand():
    # sigma / bound = [0.5, 0.5, 2.0]: the peak is the last, at 3 rad/s
    p = weighted_peak([1.0, 2.0, 3.0], [0.5, 2.0, 1.0], [1.0, 4.0, 0.5])
    assert (p.value, p.frequency) == (2.0, 3.0)


class _P:
    """A generalized plant whose closed loop is S itself, one 1x1 complex block: mu = |S| (closed form)."""

    blocks = [[1, 1]]

    def __init__(self, S):
        self.S = S

    def closed_loop(self, K):
        return self.S


def test_first_order_loop_closed_forms():
    k = 4.0
    G = control.ss(-1.0, 1.0, 1.0, 0.0)
    K = control.ss([], [], [], [[k]])
    omega = np.logspace(-2, 2, 200)
    s = 1j * omega
    S = (s + 1) / (s + 1 + k)
    a = analyse_controller(G, K, omega, np.ones_like(omega), 2.0 * np.ones_like(omega),
                           _P(control.ss(-1 - k, 1.0, -k, 1.0)), ["y"], np.array([0.01]), np.zeros((1, 1)), [0.0])
    assert a.stable and a.order == 0
    np.testing.assert_allclose(a.poles, [-1 - k])
    np.testing.assert_allclose(a.sigma_S[:, 0], np.abs(S), rtol=1e-10)
    np.testing.assert_allclose(a.sigma_KS[:, 0], k * np.abs(S), rtol=1e-10)
    # |S| grows with frequency: the peaks are at the grid's end; NP = |S(j 100)|, RS = k |S(j 100)| / 2
    assert a.nominal_performance.frequency == omega[-1]
    assert a.nominal_performance.value == pytest.approx(abs(S[-1]), rel=1e-10)
    assert a.robust_stability.value == pytest.approx(k * abs(S[-1]) / 2.0, rel=1e-10)
    # robust performance: mu of the 1x1 block is |S|, the grid's peak refined (it can only grow)
    assert a.robust_performance.peak_upper >= abs(S[-1]) * (1 - 1e-9)
    assert a.robust_performance.peak_upper == pytest.approx(abs(S[-1]), rel=1e-3)
