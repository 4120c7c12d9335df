"""Tests of auvctl.design.dscale_fit (stable, minimum-phase magnitude fits)."""

import control
import numpy as np
import pytest

from auvctl.design.dscale_fit import fit_magnitude
from auvctl.errors import DesignError

W = np.logspace(-3, 3, 61)

# Known rational functions (biproper, stable, minimum phase): the fit of their exact
# magnitude must recover them (closed form: zero residual at the true parameters).
KNOWN = {
    1: control.tf([2.0, 0.2], [1.0, 1.0]),
    2: 3 * control.tf([1.0, 0.4, 1.0], [1.0, 2.0, 4.0]),
    3: 0.5 * control.tf(np.polymul([1, 0.05], [1, 0.6, 9]), np.polymul([1, 0.5], [1, 3, 25])),
    4: control.tf(np.polymul([1, 0.02, 0.001], [1, 1.4, 100]),
                  np.polymul([1, 0.3, 0.09], [1, 20, 400])),
}


def mag(sys, w):
    return np.abs(np.squeeze(sys(1j * w)))


def roots_match(a, b, rtol):
    a, b = np.sort_complex(np.asarray(a)), np.sort_complex(np.asarray(b))
    return a.shape == b.shape and np.all(np.abs(a - b) <= rtol * np.maximum(1.0, np.abs(b)))


@pytest.mark.parametrize("order", [1, 2, 3, 4])
def test_recovers_known_rational_functions(order):
    d = KNOWN[order]
    f = fit_magnitude(W, mag(d, W), order)
    assert f.order == order
    assert f.error < 1e-8 and f.max_error < 1e-7
    assert roots_match(f.zeros, d.zeros(), 1e-5)
    assert roots_match(f.poles, d.poles(), 1e-5)
    assert f.gain == pytest.approx(abs(d(0.0)), rel=1e-7)
    # stable and minimum phase, both for d and its inverse
    assert np.all(f.poles.real < 0) and np.all(f.zeros.real < 0)
    for sys in (f.system, f.inverse):
        assert np.all(np.linalg.eigvals(sys.A).real < 0)
    # the state-space models realise the fit (and its inverse) off the grid too
    w2 = np.logspace(-3.5, 3.5, 37)
    np.testing.assert_allclose(mag(f.system, w2), mag(d, w2), rtol=1e-6)
    np.testing.assert_allclose(mag(f.inverse, w2) * mag(d, w2), 1.0, rtol=1e-6)
    np.testing.assert_allclose(f.magnitude_at(w2), mag(d, w2), rtol=1e-6)


@pytest.mark.parametrize("order", [1, 2, 3, 4])
def test_model_jacobian_matches_finite_differences(order):
    # the analytic Jacobian of ln|d(jw)| in the parameters against central differences
    from auvctl.design.dscale_fit import _Layout, _model
    lay = _Layout(order)
    th = np.random.default_rng(order).normal(scale=0.7, size=lay.size)
    val, J = _model(lay, th, W, jac=True)
    h = 1e-6
    for k in range(lay.size):
        e = np.zeros(lay.size)
        e[k] = h
        fd = (_model(lay, th + e, W) - _model(lay, th - e, W)) / (2 * h)
        np.testing.assert_allclose(J[:, k], fd, rtol=1e-6, atol=1e-8)
    # and the value is ln|d(jw)| of the state-space model built from the same parameters
    from auvctl.design.dscale_fit import _sections_ss
    np.testing.assert_allclose(val, np.log(mag(_sections_ss(lay, th), W)), rtol=1e-9, atol=1e-12)


def test_auto_order_is_the_lowest_that_meets_tol():
    # exact order-2 data: order 1 cannot fit it to 1e-6, order 2 can (closed form)
    f = fit_magnitude(W, mag(KNOWN[2], W), "auto", tol=1e-6)
    assert f.order == 2 and f.error < 1e-6
    # a loose tolerance accepts a lower order
    g = fit_magnitude(W, mag(KNOWN[2], W), "auto", tol=0.5)
    assert g.order < 2 and g.error <= 0.5


def test_order_zero_is_weighted_geometric_mean():
    # closed form: min sum v (ln g - ln m)^2 -> ln g = sum(v ln m) / sum(v)
    m = np.linspace(1.0, 4.0, W.size)
    v = np.linspace(0.5, 2.0, W.size)
    f = fit_magnitude(W, m, 0, weights=v)
    assert f.gain == pytest.approx(np.exp(np.sum(v * np.log(m)) / np.sum(v)), rel=1e-12)
    assert f.system.nstates == 0


def test_noisy_data_gives_stable_minimum_phase_fit():
    # D scales from a mu computation are not exactly rational; 2 % log-noise on a
    # known order-3 shape: error near the noise level, roots in the open LHP.
    rng = np.random.default_rng(3)
    m = mag(KNOWN[3], W) * np.exp(0.02 * rng.standard_normal(W.size))
    f = fit_magnitude(W, m, "auto", tol=0.03)
    assert f.error <= 0.03
    assert np.all(f.poles.real < 0) and np.all(f.zeros.real < 0)


def test_warm_start_reproduces_fit():
    d = KNOWN[3]
    first = fit_magnitude(W, mag(d, W), 3)
    again = fit_magnitude(W, mag(d, W) * 1.001, 3, warm_start=first)
    assert again.error < 1e-8
    np.testing.assert_allclose(again.fitted_magnitude, 1.001 * mag(d, W), rtol=1e-6)


def test_weights_move_the_error_where_they_are_small():
    # order-1 fit of order-2 data: heavy weight on the low band makes that band
    # better than with uniform weights.
    m = mag(KNOWN[4], W)
    low = W < 0.1
    v = np.where(low, 100.0, 1.0)
    f_w = fit_magnitude(W, m, 1, weights=v)
    f_u = fit_magnitude(W, m, 1)
    err = lambda f: np.sqrt(np.mean(np.log(f.fitted_magnitude[low] / m[low]) ** 2))
    assert err(f_w) < err(f_u)


def test_bad_input_is_rejected():
    with pytest.raises(DesignError, match="magnitude must be finite and > 0"):
        fit_magnitude(W, -np.ones_like(W), 1)
    with pytest.raises(DesignError, match="strictly increasing"):
        fit_magnitude(W[::-1], np.ones_like(W), 1)
    with pytest.raises(DesignError, match="order must be"):
        fit_magnitude(W, np.ones_like(W), 5)
    with pytest.raises(DesignError, match="needs at least"):
        fit_magnitude(W[:6], np.ones(6), 4)
