"""Exact LFT of the attitude model in real parameters (auvctl.analysis.parametric).

The reference of every check is a second implementation of the perturbed vehicle:
the campaign's own perturbation (auvctl.campaign.worker._apply), a vehicle rebuilt
from an edited vehicle spec (build_model), then a fresh trim, complex-step
linearisation and reduction (auvctl.linearize), as the linearize stage does.
"""

import copy

import numpy as np
import pytest

from auvctl.analysis.parametric import (parameters_from_campaign, parse_parameters, study_lft,
                                        upper_lft)
from auvctl.campaign.worker import CampaignJob, _apply
from auvctl.errors import ModelError, SpecError
from auvctl.linearize import jacobians, reduce, trim
from auvctl.spec import load_study
from auvctl.vehicle.model import STATE_NAMES, build_model


@pytest.fixture(scope="module", params=["study", "symmetric_study"])
def study(request):
    return load_study(request.param)


def _fresh(study, model):
    """Trim, linearise and reduce a (perturbed) vehicle as the linearize stage does."""
    tp = trim(model, study.spec["operating_point"])
    A, B = jacobians(model, tp.x, tp.u)
    cfg = study.spec["linearize"]
    lin = reduce(A, B, STATE_NAMES, model.input_names, cfg["states"], cfg["inputs"], cfg["outputs"])
    return lin.A, lin.B, lin.C, lin.D


def _campaign_model(study, params, values, vehicle=None):
    """The campaign's perturbed vehicle for relative-mode values (factors of the nominal)."""
    vehicle = study.vehicle if vehicle is None else vehicle
    model = build_model(vehicle)
    tp = trim(model, study.spec["operating_point"])
    job = CampaignJob(vehicle=vehicle, x_trim=tp.x, u_trim=tp.u, controllers=(), scenarios=(),
                      settings=None, parameters=tuple({"name": n, "mode": "relative"} for n in params),
                      seed=0, criteria={}, settling_band=0.0, final_window=0.0)
    return _apply(job, values)[0], tp


def _rel(a, b):
    return np.abs(np.asarray(a) - np.asarray(b)).max() / max(np.abs(b).max(), 1e-300)


ADDED_MASS = ("Zwdot", "Mqdot", "Yvdot", "Nrdot")


def test_lft_matches_fresh_linearisation_campaign_parameters(study):
    # each study's campaign parameters (default: 7 hull terms, all fins' lift slope, zg;
    # symmetric: Kp, lift slope, zg) plus, on the symmetric vehicle (explicit added-mass
    # Coriolis), four added-mass terms (rational through M^-1). Reference: the vehicle
    # spec with the added-mass coefficients edited, the campaign's perturbation of the
    # rest, then a fresh trim, linearisation and reduction.
    model = build_model(study.vehicle)
    params = parameters_from_campaign(study.spec["campaign"]["parameters"], model)
    symmetric = study.spec["name"] != "nps_auv2_3ms"
    if symmetric:
        assert [p.name for p in params] == ["hull.Kp", "fins.lift_slope", "body.zg"]
        params = params + parse_parameters([{"name": f"hull.{c}", "relative": [-0.25, 0.35]}
                                            for c in ADDED_MASS], model)
    else:
        assert [p.name for p in params][:2] == ["hull.Muw", "hull.Nv"] and len(params) == 9
    lft = study_lft(study, params)
    # a hull velocity term changes one force equation: rank 1 (an added-mass term with an
    # explicit C_A also changes the Coriolis forces, so its rank is larger)
    assert all(r == 1 for p, r in zip(params, lft.repeats)
               if p.name.startswith("hull.") and p.name[5:] not in ADDED_MASS)
    rng = np.random.default_rng(11)
    for _ in range(3):
        d = rng.uniform(-1, 1, len(params))
        vals = lft.values(d)
        vehicle = copy.deepcopy(study.vehicle)
        factors = {}
        for p in params:
            coef = p.name[5:]
            if coef in ADDED_MASS:
                vehicle["hydrodynamics"]["coefficients"][coef] *= vals[p.name] / p.nominal
            else:
                factors[p.name] = vals[p.name] / p.nominal
        ref = _fresh(study, _campaign_model(study, list(factors), factors, vehicle)[0])
        got = lft.evaluate(d)
        for g, r in zip(got[:3], ref[:3]):
            assert _rel(g, r) < 1e-8


def test_lft_matches_retrimmed_vehicle_hull_and_fins(study):
    # hull and fin parameters keep the trim feasible: a re-trimmed perturbed vehicle
    # (second trim, then a fresh linearisation) must give the LFT's model to 1e-8
    model = build_model(study.vehicle)
    params = parse_parameters([{"name": "hull.Xu|u|", "relative": 0.3},
                               {"name": "hull.Kp", "relative": [-0.2, 0.4]},
                               {"name": "fins.lift_slope", "relative": 0.3}], model)
    # Xu|u| also moves the trim surge force, which the re-trim absorbs (tau enters additively)
    lft = study_lft(study, params)
    d = np.array([0.8, -0.6, 0.95])
    vals = lft.values(d)
    pert = _campaign_model(study, [p.name for p in params], {p.name: vals[p.name] / p.nominal for p in params})[0]
    A, B, C, _ = _fresh(study, pert)
    got = lft.evaluate(d)
    assert _rel(got[0], A) < 1e-8 and _rel(got[1], B) < 1e-8 and _rel(got[2], C) < 1e-15


def test_lft_added_mass_and_mass_properties_from_rebuilt_spec():
    # added mass and inertia enter M^-1 (rational): reference = the vehicle rebuilt from an
    # edited vehicle spec (NPS AUV II: added-mass Coriolis in the derivatives, so the hull
    # table does not depend on M_A) and a fresh linearisation
    study = load_study("study")
    model = build_model(study.vehicle)
    params = parse_parameters([{"name": "hull.Zwdot", "relative": [-0.3, 0.2]},
                               {"name": "hull.Mqdot", "relative": 0.3},
                               {"name": "body.Iyy", "relative": 0.25},
                               {"name": "hull.Muq", "relative": 0.3}], model)
    lft = study_lft(study, params)
    assert lft.repeats[0] == 1 and lft.repeats[1] == 1     # one entry of M: rank 1
    d = np.array([-0.9, 0.7, 0.5, -0.4])
    vals = lft.values(d)
    spec = copy.deepcopy(study.vehicle)
    coef = spec["hydrodynamics"]["coefficients"]
    coef["Zwdot"] *= vals["hull.Zwdot"] / params[0].nominal
    coef["Mqdot"] *= vals["hull.Mqdot"] / params[1].nominal
    spec["body"]["inertia"]["Iyy"] = vals["body.Iyy"]
    rebuilt = build_model(spec)
    C = rebuilt.hull.coefficients.copy()
    k = list(rebuilt.hull.names).index("Muq")
    C[4, k] = vals["hull.Muq"]
    from dataclasses import replace
    rebuilt = replace(rebuilt, hull=rebuilt.hull.with_coefficients(C))
    A, B, _, _ = _fresh(study, rebuilt)
    got = lft.evaluate(d)
    assert _rel(got[0], A) < 1e-8 and _rel(got[1], B) < 1e-8
    # nominal: Delta = 0 is the linearize stage's model
    A0, B0, _, _ = _fresh(study, model)
    assert _rel(lft.evaluate(np.zeros(4))[0], A0) < 1e-12


def test_bilinear_pairs_and_bad_input_are_refused():
    study = load_study("study")
    model = build_model(study.vehicle)
    with pytest.raises(ModelError, match="fins.area and fins.lift_slope interact"):
        study_lft(study, parse_parameters([{"name": "fins.area", "relative": 0.2},
                                           {"name": "fins.lift_slope", "relative": 0.2}], model))
    with pytest.raises(ModelError, match="hull.Mvv does not change the linear model"):
        # v^2 term: zero first derivative at v = 0 (closed form)
        study_lft(study, parse_parameters([{"name": "hull.Mvv", "relative": 0.2}], model))
    cases = [
        ([{"name": "hull.Mq", "relative": 0.3}], r"uncertainty.parameters\[0\].name: expected a hull coefficient"),
        ([{"name": "hull.Muq", "relative": 1.5}], r"\[0\].relative: expected a fraction 0 < r < 1"),
        ([{"name": "hull.Muq"}], r"\[0\]\.relative: expected exactly one of relative or absolute, got neither"),
        ([{"name": "body.Iyy", "absolute": [2000, 4000]}], r"\[0\].absolute: expected \[low, high\] with low < nominal"),
        ([{"name": "body.zg", "relative": 0.1}, {"name": "body.zg", "relative": 0.2}], r"\[1\].name: expected a parameter not listed"),
        ([{"name": "fins.span", "relative": 0.1}], r"\[0\].name: expected one of hull"),
        ([{"name": "hull.Muq", "relative": 0.3, "dist": 1}], r"\[0\].dist: expected one of the keys"),
    ]
    for entries, msg in cases:
        with pytest.raises(SpecError, match=msg):
            parse_parameters(entries, model)


def test_bilinear_normalisation_maps_the_range():
    # closed form: p = p0 + g d / (1 + c d) gives low, nominal, high at d = -1, 0, 1
    model = build_model(load_study("study").vehicle)
    (p,) = parse_parameters([{"name": "body.zg", "relative": [-0.1, 0.4]}], model)
    assert np.allclose(p.value([-1.0, 0.0, 1.0]), [p.low, p.nominal, p.high], rtol=1e-14)
    assert np.allclose(p.delta(p.value(0.37)), 0.37)


def test_upper_lft_closed_form():
    # F_u of a scalar loop: x' = a x + w, z = x + d w, w = delta z gives
    # a + delta / (1 - d delta) (closed form)
    import control
    P = control.ss([[-2.0]], [[1.0, 0.0]], [[1.0], [1.0]], [[0.5, 0.0], [0.0, 0.0]])
    A, *_ = upper_lft(P, 1, np.array([[0.8]]))
    assert np.isclose(A[0, 0], -2.0 + 0.8 / (1 - 0.5 * 0.8))
