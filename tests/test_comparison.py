"""The comparison's rule and verdicts (auvctl.comparison), on hand-made numbers.

Expected outcomes follow from the rule as the module docstring states it,
|a - b| > max(band x max(|a|, |b|), resolution), worked by hand for each case; the
working-range numbers are the ones the default study measured (issue 10:
0.8406 / 0.8594 rad for SMC and 0.8227 / 0.8406 rad for mu, one bisection bracket apart).
"""

import copy
import math

import pytest

from auvctl.comparison import EQUAL_BAND, better, bracket_resolution, case_roles, judge
from auvctl.simulation.scenario import measurement_floor


def test_better_applies_the_band():
    # 0.177 vs 0.236: |diff| = 0.059 > 0.05 x 0.236 = 0.0118 -> the smaller (SMC) is better
    assert better(0.177, 0.236) == "smc"
    # 1.00 vs 1.04: |diff| = 0.04 <= 0.05 x 1.04 = 0.052 -> equal
    assert better(1.0, 1.04) == "equal"
    assert better(1.0, 1.06) == "smc" and better(1.06, 1.0) == "mu"
    # margins: larger is better
    assert better(2.0, 1.0, higher_is_better=True) == "smc"
    assert better(None, 1.0) is None and better("nan", 1.0) is None
    assert better(math.inf, 1.0) == "mu"
    assert better(1.0, 1.0) == "equal"


def test_better_applies_the_resolution():
    # 0.50 vs 0.60 differ by 0.10 > 0.05 x 0.6 = 0.03, but not by more than a resolution of 0.1
    assert better(0.5, 0.6, resolution=0.0) == "smc"
    assert better(0.5, 0.6, resolution=0.1) == "equal"
    assert better(0.5, 0.6, resolution=0.099) == "smc"


def test_working_ranges_of_the_issue_are_equal():
    # brackets [0.8406, 0.8594] (SMC) and [0.8227, 0.8406] (mu) touch: width 0.0188 and 0.0179
    ranges = {"smc": {"largest_passing": 0.840625, "smallest_failing": 0.859375},
              "mu": {"largest_passing": 0.82265625, "smallest_failing": 0.840625}}
    res = bracket_resolution(ranges)
    assert res == pytest.approx(0.01875)
    assert better(0.840625, 0.82265625, higher_is_better=True, resolution=res) == "equal"
    # separated brackets: 0.9 vs 0.3 -> SMC
    assert better(0.9, 0.3, True, resolution=bracket_resolution(
        {"smc": {"largest_passing": 0.9, "smallest_failing": 1.0},
         "mu": {"largest_passing": 0.3, "smallest_failing": 0.35}})) == "smc"
    # a range whose maximum passed has no bracket (width 0)
    assert bracket_resolution({"smc": {"largest_passing": 1.2, "smallest_failing": None}}) == 0.0


def test_overlapping_brackets_are_always_equal():
    # overlap of closed brackets implies |lp_a - lp_b| <= the wider width, whatever the band
    import itertools
    for a1, wa, b1, wb in itertools.product((0.3, 0.5, 0.52), (0.05, 0.2), (0.31, 0.49, 0.6), (0.05, 0.2)):
        ra = {"largest_passing": a1, "smallest_failing": a1 + wa}
        rb = {"largest_passing": b1, "smallest_failing": b1 + wb}
        overlap = a1 <= b1 + wb and b1 <= a1 + wa
        res = bracket_resolution({"smc": ra, "mu": rb})
        if overlap:
            assert better(a1, b1, True, band=0.0, resolution=res) == "equal"


def test_measurement_floor_closed_form():
    # y_m = (I + D) y with the anti-diagonal 0.5 D and r = 0.1 in every channel:
    # (I + D) y = r -> y_phi = y_psi = 0.1 / 1.5, y_theta = 0.1 / 1.5; error |y - r| = 0.0333
    p = {"output_uncertainty": [[0, 0, 0.5], [0, 0.5, 0], [0.5, 0, 0]],
         "references": {ch: {"kind": "ramp", "start": 0, "rate": 0.1, "amplitude": 0.1} for ch in ("phi", "theta",
                                                                                                  "psi")}}
    assert measurement_floor(p) == pytest.approx([0.1 - 0.1 / 1.5] * 3)
    assert measurement_floor({"references": {}}) is None


def test_case_roles_by_content():
    ramp = lambda a: {ch: {"kind": "ramp", "start": 0, "rate": 0.1, "amplitude": a} for ch in ("phi",)}
    params = {"X": {"references": ramp(0.3)}, "Y": {"references": ramp(0.1)},
              "Z": {"references": ramp(0.1), "noise_power": 1e-6}}
    assert case_roles(params) == {"A": "Y", "B": "X", "C": "Z"}


def _run(iae, coupling, status="completed", angle=0.0, rate=0.0, overshoot=0.0):
    ch = {c: {"iae": iae / 3, "peak_error": 0.05, "cross_coupling_peak": coupling, "steady_state_error": 0.001,
              "settling_time": 3.0, "overshoot_pct": overshoot} for c in ("phi", "theta", "psi")}
    return {"status": status, "channels": ch, "fins": {"angle_limit_fraction": angle, "rate_limit_fraction": rate,
                                                       "rate_rms_deg_s": 5.0, "chattering_reversals_per_s": 0.0}}


def _data():
    """A hand-made gather() result: case A, B, C with both controllers, a range search, no analysis."""
    from auvctl.comparison import _run_numbers  # the one conversion gather() uses
    cases = {}
    for name, amp in (("A", 0.1), ("B", 0.3), ("C", 0.1)):
        cases[name] = {"amplitude": amp, "floor": None,
                       "results": {"smc": _run_numbers(_run(0.2, 0.002)), "mu": _run_numbers(_run(0.2, 0.002))},
                       "linear": {}}
    effort = {"smc": {"order": 9, "knobs": [["Q_diagonal", 9], ["phi_lambda", 1], ["rho", 1], ["delta", 1],
                                            ["estimator W_diagonal", 9], ["estimator V_diagonal", 3]],
                      "estimator_states": 9, "measurements": 3, "design_time_s": 0.1},
              "mu": {"order": 40, "knobs": [["performance_bound (S_o)", 4], ["control_bound (M_o)", 4]],
                     "iterations": 4, "best_iteration": 2, "first_peak": 3.0, "stop_reason": "converged",
                     "design_time_s": 5.0, "stable": True, "rp_upper": 2.5, "rp_lower": 2.49, "s_corner": 19.5}}
    return {"effort": effort, "robust": None, "input_side": None, "cases": cases,
            "roles": {"A": "A", "B": "B", "C": "C"},
            "range": {"smc": {"largest_passing": 0.84, "smallest_failing": 0.86, "failing_reason": None},
                      "mu": {"largest_passing": 0.82, "smallest_failing": 0.84, "failing_reason": None}},
            "range_scenario": "A", "fin_limits": None, "criteria": {"tolerance": 0.1, "saturation_limit": 0.2}}


def _verdict(comparison, key):
    return next(c.verdict for c in comparison.conclusions if c.key == key)


def test_verdict_a_follows_case_a():
    d = _data()
    assert _verdict(judge(d), "a") == "does not hold"  # equal numbers: mu is not better
    res = d["cases"]["A"]["results"]
    res["mu"]["iae_sum"], res["mu"]["coupling_max"] = 0.1, 0.001  # mu better in both
    assert _verdict(judge(d), "a") == "holds"
    res["mu"]["coupling_max"] = 0.004
    assert _verdict(judge(d), "a") == "partly holds"
    res["mu"]["status"] = "diverged"
    assert _verdict(judge(d), "a") == "does not hold"


def test_verdict_b_uses_the_bracket_and_names_the_fins():
    d = _data()
    d["cases"]["B"]["results"]["smc"]["iae_sum"] = 0.1  # SMC tracks better in B
    c = judge(d)
    # ranges 0.84 vs 0.82 lie within one bracket (0.02): equal -> only case B counts -> partly
    assert _verdict(c, "b") == "partly holds"
    assert "equal" in next(x.headline for x in c.conclusions if x.key == "b")
    d["range"]["smc"].update(largest_passing=1.0, smallest_failing=1.1)
    assert _verdict(judge(d), "b") == "holds"
    d["range"]["smc"]["failing_reason"] = d["range"]["mu"]["failing_reason"] = "fins saturated 100% of the final 10 s"
    head = next(x.headline for x in judge(d).conclusions if x.key == "b")
    assert "fins' authority" in head
    d["range"] = None
    d["cases"].pop("B")
    d["roles"]["B"] = None
    assert _verdict(judge(d), "b") == "not tested here"


def test_verdict_c_counts_the_angle_limit():
    d = _data()
    assert _verdict(judge(d), "c") == "holds"
    d["cases"]["C"]["results"]["mu"]["angle_limit"] = 0.5  # a fin at its angle limit half of the time
    assert _verdict(judge(d), "c") == "partly holds"


def test_headlines_name_the_limits_and_the_linear_prediction():
    d = _data()
    res = d["cases"]["A"]["results"]
    res["smc"]["rate_limit"], res["mu"]["rate_limit"] = 0.04, 0.11
    res["mu"]["iae_sum"] = 0.3
    lin = copy.deepcopy(d["cases"]["A"]["results"])
    lin["mu"]["iae_sum"] = 0.1  # on the linear plant mu would be better: the fins decide
    d["cases"]["A"]["linear"] = lin
    head = next(x.headline for x in judge(d).conclusions if x.key == "a")
    assert "rate limit SMC 4 %, mu 11 %" in head
    assert "the other way" in head and "the fin limits decide" in head


def test_every_row_uses_the_same_rule():
    c = judge(_data())
    for r in c.rows:
        if r.judged and not isinstance(r.smc, str):
            assert r.winner == better(r.smc, r.mu, r.higher_is_better, EQUAL_BAND, r.resolution)
    assert "overlapping brackets are equal" in c.rule
