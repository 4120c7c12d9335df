"""The sweep's optional search: differential evolution over a controller's design parameters.

The optimiser is :func:`scipy.optimize.differential_evolution` (Storn & Price 1997,
"Differential evolution - a simple and efficient heuristic for global optimization over
continuous spaces", J. Global Optim. 11), run over the unit cube of the controller's
parameters: a unit coordinate maps to a value exactly as a Latin hypercube coordinate
does (:meth:`auvctl.sweep.points.Parameter.sample`: lin, log, or the ``floor(u n)``-th of
``n`` listed values; rounded to 6 significant digits), so a searched point is an ordinary
design point with the same id and folder as a sampled point of the same values.

Settings fixed here, so that the search is deterministic for a seed and independent of
the number of workers: ``rng = seed``, ``init = 'latinhypercube'``, ``updating =
'deferred'`` (the whole trial population is evaluated at once, through the caller's
batch evaluator: the sweep's executor), ``polish = False`` (no gradient step on a
simulated objective), ``strategy = 'best1bin'``, scipy's default ``mutation`` (0.5, 1)
and ``recombination`` 0.7. The population has ``max(5, popsize * d)`` members (d: the
number of parameters; scipy's rule), so at most ``(maxiter + 1) * max(5, popsize * d)``
evaluations.

The scalar objective (:func:`scalar_objective`) is the rule that picks a sweep's best
point, with the constraints as a penalty:

- a feasible point (:mod:`auvctl.sweep.results`): its first objective (negated when the
  goal is ``max``);
- a point whose design and runs succeeded but that is infeasible: ``PENALTY`` plus, for
  each violated constraint, its relative excess ``|value - bound| / max(|bound|, 1)``
  capped at 1, plus 1 for each other reason (a case that did not complete, an objective
  that is not a finite number);
- a point whose spec, design or runs failed: ``2 * PENALTY``.

So every feasible point beats every infeasible one, an infeasible point closer to the
constraints beats one further away, and a failed design is worst; the first objectives of
feasible points must stay below ``PENALTY`` in magnitude (checked).

Resumable: each evaluation is a point folder ``sweep/<id>/`` that a rerun finds up to date
(or its failure record), so a search interrupted at any generation replays the same
generations from its seed and only computes what is missing. Within a run, a point seen
before is not evaluated again (:class:`Evaluations`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import AuvctlError

__all__ = ["PENALTY", "SearchResult", "Evaluations", "scalar_objective", "evaluation_bound", "run_search"]

#: offset of an infeasible point's scalar objective (a failed design: twice this)
PENALTY = 1.0e6


def scalar_objective(judged: dict, sweep: dict, failed: bool) -> float:
    """The search's scalar objective of a judged point (:func:`auvctl.sweep.results.judge_row` output).

    >>> sw = {"objectives": [{"metric": "m", "goal": "min"}], "constraints": []}
    >>> scalar_objective({"objectives": {"m": 0.5}, "feasible": True, "constraints": [], "reasons": []}, sw, False)
    0.5
    """
    if failed:
        return 2.0 * PENALTY
    first = sweep["objectives"][0]
    if judged["feasible"]:
        v = float(judged["objectives"][first["metric"]])
        v = -v if first["goal"] == "max" else v
        if not abs(v) < PENALTY:
            raise AuvctlError(f"sweep.search: the first objective {first['metric']} = {v:g} of a feasible point is "
                              f"not below the search's penalty {PENALTY:g} in magnitude; the search cannot rank it "
                              f"(use another first objective)")
        return v
    excess, counted = 0.0, 0
    for c in judged["constraints"]:
        if c["met"]:
            continue
        counted += 1
        value = float(c["value"])
        if not math.isfinite(value):
            excess += 1.0
            continue
        bound = c["max"] if c["max"] is not None and value > c["max"] else c["min"]
        excess += min(1.0, abs(value - bound) / max(abs(bound), 1.0))
    others = max(0, len(judged["reasons"]) - counted)
    return PENALTY + excess + float(others)


def evaluation_bound(search: dict, dim: int) -> int:
    """The most evaluations a search of ``dim`` parameters makes (scipy's population rule)."""
    return (int(search["maxiter"]) + 1) * max(5, int(search["popsize"]) * max(1, dim))


@dataclass(frozen=True)
class SearchResult:
    """What a search found: the best key and scalar, scipy's iterations, calls (nfev, repeats included) and
    message, every distinct key it asked for in first-asked order (found in the cache or evaluated)."""

    best: object
    fun: float
    nit: int
    nfev: int
    message: str
    evaluated: tuple
    #: the position of the best in ``evaluated`` (1-based): the distinct points asked for until it was found
    best_at: int


class Evaluations:
    """Batch evaluation with a cache: unit vectors -> keys (``key_of``) -> scalars (``evaluate_keys``).

    ``evaluate_keys(list of (key, unit vector))`` is called once per generation with the
    keys not seen before (in first-seen order) and returns {key: scalar}.
    """

    def __init__(self, key_of, evaluate_keys):
        self.key_of, self.evaluate_keys = key_of, evaluate_keys
        #: scalar by key (may be filled beforehand: those keys are not evaluated again)
        self.values: dict = {}
        #: every key the search asked for, in first-asked order
        self.order: list = []
        #: how many keys were evaluated (not found in ``values``)
        self.computed = 0

    def batch(self, xs) -> list[float]:
        keys = [self.key_of(np.asarray(x, float)) for x in xs]
        asked = set(self.order)
        self.order += [k for k in dict.fromkeys(keys) if k not in asked]
        new = list(dict.fromkeys(k for k in keys if k not in self.values))
        if new:
            first = {k: x for k, x in zip(keys, xs) if k in new}
            got = self.evaluate_keys([(k, first[k]) for k in new])
            for k in new:
                self.values[k] = float(got[k])
            self.computed += len(new)
        return [self.values[k] for k in keys]

    def __call__(self, x) -> float:
        return self.batch([x])[0]


def run_search(evaluations: Evaluations, dim: int, search: dict) -> SearchResult:
    """Differential evolution over ``[0, 1]^dim`` (settings in the module docstring).

    ``search``: the validated ``sweep.search`` section (``maxiter``, ``popsize``, ``seed``, ``tol``).
    """
    from scipy.optimize import differential_evolution
    res = differential_evolution(
        evaluations, bounds=[(0.0, 1.0)] * max(1, dim), maxiter=int(search["maxiter"]),
        popsize=int(search["popsize"]), tol=float(search["tol"]), rng=np.random.default_rng(int(search["seed"])),
        init="latinhypercube", updating="deferred", polish=False, strategy="best1bin",
        workers=lambda func, xs: evaluations.batch(list(xs)))
    # the best: the smallest scalar the search asked for (ties: the earlier), so the result names one point
    fun = min(evaluations.values[k] for k in evaluations.order)
    best_at = 1 + next(i for i, k in enumerate(evaluations.order) if evaluations.values[k] == fun)
    best = evaluations.order[best_at - 1]
    return SearchResult(best=best, fun=fun, nit=int(res.nit), nfev=int(res.nfev), message=str(res.message),
                        evaluated=tuple(evaluations.order), best_at=best_at)
