"""Given parameter sets on the nonlinear vehicle, judged by the campaign's criteria.

The robustness stage finds parameter sets on the linear model (the destabilising set
of the robust stability margin, the worst set of a worst-case gain); this module runs
them through the campaign's machinery, so that a worst case and a Monte Carlo sample
are perturbed, simulated and judged by the same code (it lives here, not in
``auvctl.campaign``, because it reads the LFT's parameters: the campaign depends on no
analysis):

- the vehicle is perturbed by :func:`auvctl.campaign.worker.perturb` (the
  campaign's perturbation), each parameter given as an absolute offset from its
  nominal (``fins.<attr>`` as a factor: its nominal is 1); an added-mass term
  ``hull.<E><v>dot``, which the campaign does not sample, is applied afterwards by
  :func:`auvctl.analysis.parametric.apply_parameters` (the mass matrix);
- the run is :func:`auvctl.simulation.runner.simulate` with the controller as the
  simulate stage builds it, and its metrics and verdict are
  :func:`auvctl.campaign.worker.evaluate_run` with the campaign's pass criteria.

:func:`sample_scalings` places campaign samples in the normalised parameter box of
:class:`auvctl.analysis.parametric.ParametricLFT` (``max_i |delta_i|``, the scaling of
the ranges a sample needs), so that the Monte Carlo success rate can be read beside
the guaranteed margin.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..campaign.worker import METRIC_NAMES, evaluate_run, perturb
from ..simulation.runner import simulate
from .parametric import apply_parameters

__all__ = ["SetRun", "perturbed_vehicle", "run_parameter_set", "sample_scalings", "is_added_mass"]


def is_added_mass(name: str) -> bool:
    """Whether ``name`` is an added-mass term ``hull.<E><v>dot`` (not in the campaign's vocabulary)."""
    return name.startswith("hull.") and name.endswith("dot") and len(name) == len("hull.") + 5


def perturbed_vehicle(vehicle: dict, x_trim, params, values) -> tuple:
    """(model, x0) of the vehicle with each parameter at its physical value.

    Parameters
    ----------
    vehicle : dict
        The validated vehicle spec.
    x_trim : (12,) array
        The nominal trim state (kept: the campaign starts perturbed vehicles there).
    params : sequence of auvctl.analysis.parametric.UncertainParameter
    values : sequence of float
        Physical values, one per parameter (``UncertainParameter.value``).
    """
    modes, camp, extra, extra_values = {}, {}, [], []
    for p, v in zip(params, values):
        if is_added_mass(p.name):
            extra.append(p)
            extra_values.append(float(v))
        elif p.name.startswith("fins."):
            modes[p.name], camp[p.name] = "relative", float(v)          # nominal factor 1
        else:
            modes[p.name], camp[p.name] = "absolute", float(v) - p.nominal
    model, x0, _ = perturb(vehicle, np.asarray(x_trim, float), modes, camp)
    if extra:
        model = apply_parameters(model, extra, extra_values)
    return model, x0


@dataclass(frozen=True)
class SetRun:
    """One parameter set in one scenario with one controller.

    Fields
    ------
    metrics : dict
        The campaign's metrics (:data:`auvctl.campaign.worker.METRIC_NAMES`): ``passed``
        and ``diverged`` as bool, the rest as float (rad, rad s, fraction, deg/s).
    result : auvctl.simulation.runner.SimulationResult
        The time series.
    """

    metrics: dict
    result: object

    @property
    def passed(self) -> bool:
        return self.metrics["passed"]


def run_parameter_set(vehicle, x_trim, u_trim, controller, scenario, settings, params, values, *,
                      criteria: dict, settling_band: float, final_window: float) -> SetRun:
    """Simulate one parameter set (physical ``values``) and judge it by the campaign's ``criteria``."""
    model, x0 = perturbed_vehicle(vehicle, x_trim, params, values)
    res = simulate(model, x0, np.asarray(u_trim, float), controller, scenario, settings)
    row = evaluate_run(res, scenario, criteria, settling_band, final_window)
    metrics = {k: (bool(v > 0.5) if k in ("passed", "diverged") else float(v)) for k, v in zip(METRIC_NAMES, row)}
    return SetRun(metrics=metrics, result=res)


def sample_scalings(params, campaign_parameters, names, values):
    """``max_i |delta_i|`` of each campaign sample in the normalised box of ``params``.

    Parameters
    ----------
    params : sequence of UncertainParameter
        The LFT's parameters; one that the campaign does not sample is at its nominal
        (delta 0) in every sample.
    campaign_parameters : sequence of dict
        The campaign's parameter entries (``name``, ``mode``), for the meaning of its values.
    names : sequence of str
        The campaign artifact's ``parameter_names`` (columns of ``values``).
    values : (N, n_campaign) array
        The sampled values (relative: factors on the nominal; absolute: offsets).

    Returns
    -------
    scalings : (N,) ndarray or None
        None when a parameter of ``params`` is sampled in a way that has no physical
        value here (``fins.<attr>`` as an absolute offset of every fin's own value).
    """
    names = [str(n) for n in names]
    modes = {p["name"]: p.get("mode", "relative") for p in campaign_parameters}
    values = np.asarray(values, float)
    out = np.zeros(values.shape[0])
    for p in params:
        if p.name not in names:
            continue
        col = values[:, names.index(p.name)]
        if modes.get(p.name, "relative") == "relative":
            phys = p.nominal * col
        elif p.name.startswith("fins."):
            return None
        else:
            phys = p.nominal + col
        out = np.maximum(out, np.abs(p.delta(phys)))
    return out
