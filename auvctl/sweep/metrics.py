"""The numbers a sweep may optimise or constrain, read from a row of a run folder's headline numbers.

A row is one controller's entry of :func:`auvctl.stages.variant_numbers.folder_rows` (the
numbers the chapter "Variants beside the study" shows, read from the artifacts of the
run folder). Each metric name points at one of its numbers:

- ``case_<A|B|C>.<field>``: the comparison's case role A, B or C (nominal small, nominal
  large, noise/uncertain; :func:`auvctl.comparison.case_roles`), field ``iae_sum`` (sum over
  the channels of the IAE [rad s]), ``overshoot_max_pct`` [%], ``angle_limit_fraction`` and
  ``rate_limit_fraction`` (fraction of the run with a fin at its angle or rate limit, [-]);
- ``mu_upper_bound`` / ``mu_lower_bound``: the robust-performance mu bounds of the analysis,
  computed with the weights of the point's own run folder (analyze reads design_mu): across
  points that change the mu weights (``design_mu.performance_bound``, ``control_bound``,
  ``actuator_aware``) they measure each design against its own requirement, not a common one;
- ``order``: the controller's order (states);
- ``range``: the largest reference amplitude that passed the range search [rad];
- ``fin_bias_settle_s``: time after which every attitude error stays within 0.01 rad after
  the analysis's constant fin bias [s].

A metric that a row does not hold (a case role the scenarios do not give, a range search
not run) is NaN, with the reason.
"""

from __future__ import annotations

import math

from ..artifacts import fval

__all__ = ["CASE_FIELDS", "CASE_ROLES", "METRIC_NAMES", "UNITS", "metric_value", "metric_case", "check_metric_name"]

CASE_ROLES = ("A", "B", "C")
#: the fields of a case (the row's ``cases[role]``) and their units
CASE_FIELDS = {"iae_sum": "rad s", "overshoot_max_pct": "%", "angle_limit_fraction": "-",
               "rate_limit_fraction": "-"}
_SCALARS = {"mu_upper_bound": "-", "mu_lower_bound": "-", "order": "states", "range": "rad",
            "fin_bias_settle_s": "s"}
#: every metric name, and its unit
UNITS = {**{f"case_{r}.{f}": u for r in CASE_ROLES for f, u in CASE_FIELDS.items()}, **_SCALARS}
METRIC_NAMES = tuple(UNITS)


def check_metric_name(name: str) -> str | None:
    """Why ``name`` is not a metric (the expected text for an error message), or None."""
    if name in UNITS:
        return None
    return ("a metric: case_<A|B|C>.<" + "|".join(CASE_FIELDS) + ">, " + ", ".join(_SCALARS))


def metric_case(name: str) -> str | None:
    """The case role a metric reads (``case_A.iae_sum`` -> ``A``), or None."""
    return name[5] if name.startswith("case_") else None


def metric_value(row: dict, name: str) -> tuple[float, str | None]:
    """(value, None), or (NaN, why it is missing) of metric ``name`` in ``row``.

    >>> metric_value({"mu_upper_bound": 1.5}, "mu_upper_bound")
    (1.5, None)
    >>> metric_value({"cases": {}}, "case_B.iae_sum")
    (nan, 'no case B in the comparison')
    """
    role = metric_case(name)
    if role is not None:
        case = (row.get("cases") or {}).get(role)
        if case is None:
            return math.nan, f"no case {role} in the comparison"
        value = fval(case.get(name.split(".", 1)[1]))
    elif name == "order":
        value = fval((row.get("design") or {}).get("order"))
    elif name == "range":
        r = row.get("range")
        if r is None:
            return math.nan, "no range search (sweep.range_search is false)"
        value = fval(r.get("largest_passing_rad"))
        if not math.isfinite(value):
            return math.nan, "no amplitude of the range search passed"
    elif name == "fin_bias_settle_s":
        value = fval((row.get("fin_bias") or {}).get("time_within_0p01_rad_s"))
    else:
        value = fval(row.get(name))
    return (value, None) if math.isfinite(value) else (math.nan, f"{name} is not a finite number")
