"""Loop analysis (auvctl.analysis.loops) against closed forms."""

import control
import numpy as np
import pytest

from auvctl.analysis.loops import (
    closed_loop_poles,
    disk_margin_from_sensitivity,
    input_loop_responses,
    loop_margins,
    loop_responses,
    multivariable_disk_margin,
)

W = np.logspace(-3, 3, 600)


def test_integrator_loop_closed_forms():
    # L = k/s: S = s/(s+k), T = k/(s+k); |S - T| peaks at 1 (omega -> 0 and inf), so the
    # balanced disk margin is 2/1 = 2 (Seiler, Packard & Gahinet 2020, eq. for sigma = 0):
    # gain range [0, inf], phase margin 2 atan(1) = 90 deg; classical PM = 90 deg.
    k = 2.0
    G = control.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]])
    K = control.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[k]])
    lr = loop_responses(G, K, W)
    s = 1j * W
    assert np.allclose(lr.S[:, 0, 0], s / (s + k))
    assert np.allclose(lr.KS[:, 0, 0], k * s / (s + k))
    assert closed_loop_poles(G, K) == pytest.approx([-k])
    m = loop_margins(G, K, W, ["y"])[0]
    assert m.phase_margin == pytest.approx(90.0, abs=0.1)
    assert m.phase_margin_frequency == pytest.approx(k, rel=1e-3)
    assert m.disk_margin == pytest.approx(2.0, rel=1e-3)


def test_disk_margin_of_biproper_loop():
    # L(s) = 4 (s + 2)/(s + 1): S - T = (1 - L)/(1 + L) is a bilinear map of L, so its
    # peak magnitude on the circle L(j w) is attained at w = 0 (L = 8): 7/9, while at
    # w -> inf (L = 4) it is 3/5. Hence alpha = 2 / (7/9) = 18/7, gain range factor
    # [(2 - a)/(2 + a), (2 + a)/(2 - a)] degenerates (a >= 2): [0, inf].
    G = control.ss([[-1.0]], [[1.0]], [[1.0]], [[1.0]])  # (s + 2)/(s + 1)
    K = control.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[4.0]])
    m = loop_margins(G, K, np.logspace(-5, 5, 2000), ["y"])[0]
    assert m.disk_margin == pytest.approx(18.0 / 7.0, rel=1e-6)
    # and for a strictly proper loop |S - T| -> 1 at high frequency: alpha <= 2
    G2 = control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    assert loop_margins(G2, K, W, ["y"])[0].disk_margin == pytest.approx(2.0, rel=1e-3)


def test_multivariable_disk_margin_of_decoupled_loops_is_the_worst_loop():
    # For a diagonal plant and controller the simultaneous margin equals the worst loop's
    # (mu of a diagonal matrix with scalar blocks is its largest |entry|).
    G = control.ss(np.diag([-1.0, -2.0]), np.eye(2), np.eye(2), np.zeros((2, 2)))
    K = control.ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((2, 0)), np.diag([4.0, 1.0]))
    loops = loop_margins(G, K, W, ["a", "b"])
    mimo = multivariable_disk_margin(G, K, W)
    assert mimo["alpha_guaranteed"] == pytest.approx(min(m.disk_margin for m in loops), rel=1e-4)
    assert mimo["alpha_destabilising"] >= mimo["alpha_guaranteed"] * (1 - 1e-6)


def test_disk_margin_helper():
    assert disk_margin_from_sensitivity([0.5], [0.5]) == np.inf
    assert disk_margin_from_sensitivity([1.0 + 0j], [0.0]) == pytest.approx(2.0)


def test_input_loop_responses_closed_forms():
    # G = 1/(s + 1), K = 3: S_i = (s + 1)/(s + 4), T_i = 3/(s + 4), S_o G = 1/(s + 4)
    G = control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    K = control.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[3.0]])
    r = input_loop_responses(G, K, W)
    s = 1j * W
    assert np.allclose(r.Si[:, 0, 0], (s + 1) / (s + 4), rtol=1e-13)
    assert np.allclose(r.Ti[:, 0, 0], 3 / (s + 4), rtol=1e-13)
    assert np.allclose(r.SoG[:, 0, 0], 1 / (s + 4), rtol=1e-13)
    # a 2 x 5 plant: K G (5 x 5) has rank <= 2, so at least 5 - 2 = 3 of its eigenvalues are 0 and
    # S_i = (I + K G)^-1 has at least 3 eigenvalues equal to 1
    rng = np.random.default_rng(0)
    G2 = control.ss(-np.eye(3) + 0.1 * rng.normal(size=(3, 3)), rng.normal(size=(3, 5)), rng.normal(size=(2, 3)),
                    np.zeros((2, 5)))
    K2 = control.ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((5, 0)), rng.normal(size=(5, 2)))
    ev = np.linalg.eigvals(input_loop_responses(G2, K2, W).Si)
    assert np.sum(np.isclose(ev, 1.0, atol=1e-9), axis=1).min() >= 3


def test_exact_margins_closed_form_third_order_loop():
    # L(s) = k / (s (s + 1) (s + 2)), k = 2: L(jw) = k / (-3 w^2 + j w (2 - w^2)), so the phase
    # crosses -180 deg at w^2 = 2 where L = -k/6: gain margin 6/k = 3 (closed form, Routh:
    # the loop is marginally stable at k = 6). The gain crossover solves
    # w^2 ((2 - w^2)^2 + 9 w^2) = k^2, a cubic in w^2 (solved here by numpy.roots, a second
    # computation), and pm = 180 deg + angle L(j wgc).
    from auvctl.analysis.loops import classical_margins, crossover_frequencies
    k = 2.0
    L = control.ss(control.tf([k], [1.0, 3.0, 2.0, 0.0]))
    gm, pm, wpc, wgc = classical_margins(L, 1e-4, 1e4)
    assert gm == pytest.approx(3.0, rel=1e-12)
    assert wpc == pytest.approx(np.sqrt(2.0), rel=1e-12)
    x = np.roots([1.0, 5.0, 4.0, -k ** 2])               # x = w^2: x^3 + 5 x^2 + 4 x - k^2 = 0
    w_c = float(np.sqrt(x[np.isreal(x) & (x.real > 0)].real[0]))
    Lc = k / (1j * w_c * (1j * w_c + 1) * (1j * w_c + 2))
    assert wgc == pytest.approx(w_c, rel=1e-12)
    assert pm == pytest.approx(180.0 + np.degrees(np.angle(Lc)), abs=1e-9)
    # no crossover in a band below both: inf margins and nan frequencies (stability_margins' convention)
    c = crossover_frequencies(L, 1e-4, 1e-2)
    assert c.gain.size == 0 and c.phase.size == 0
    gm0, pm0, wpc0, wgc0 = classical_margins(L, 1e-4, 1e-2)
    assert np.isinf(gm0) and np.isinf(pm0) and np.isnan(wpc0) and np.isnan(wgc0)


def test_exact_margins_match_python_control_on_a_high_order_mimo_loop():
    # Loop-at-a-time margins of a random stable 3x3 plant (12 states) with a 3x3 dynamic
    # controller (8 states): each broken loop has 20 states. Reference: python-control
    # stability_margins on the loop's FRD over a dense grid (spline interpolation,
    # an independent computation; the grid limits its accuracy to about 1e-6 here).
    from auvctl.analysis.loops import _response
    rng = np.random.default_rng(3)
    A = rng.normal(size=(12, 12))
    A -= (np.max(np.linalg.eigvals(A).real) + 0.3) * np.eye(12)      # stable, slowest pole at -0.3
    G = control.ss(A, rng.normal(size=(12, 3)), rng.normal(size=(3, 12)), np.zeros((3, 3)))
    K = control.ss(-np.eye(8) * 3.0 + 0.5 * rng.normal(size=(8, 8)), rng.normal(size=(8, 3)),
                   rng.normal(size=(3, 8)), np.zeros((3, 3)))
    omega = np.logspace(-3, 3, 200)
    ms = loop_margins(G, K, omega, ["a", "b", "c"])
    found = 0
    for i, m in enumerate(ms):
        Fb = np.diag([0.0 if j == i else 1.0 for j in range(3)])
        Li = control.feedback(G * K, Fb)[i, i]
        dense = np.geomspace(omega[0], omega[-1], 6000)
        gm, pm, _, wpc, wgc, _ = control.stability_margins(control.frd(_response(Li, dense)[:, 0, 0], dense))
        for mine, ref in ((m.gain_margin, gm), (m.phase_margin, pm), (m.gain_margin_frequency, wpc),
                          (m.phase_margin_frequency, wgc)):
            if np.isfinite(ref):
                found += 1
                assert mine == pytest.approx(ref, rel=1e-5, abs=1e-6)
            else:
                assert not np.isfinite(mine) or np.isnan(ref)
    assert found >= 8   # the example has crossovers to compare
