"""Pareto fronts and rank correlations of sweep results (pure maths on arrays).

Definitions (Miettinen, *Nonlinear Multiobjective Optimization*, 1999, sec. 2.2):
with every objective to be minimised, point ``p`` dominates point ``q`` when
``f_i(p) <= f_i(q)`` for every objective ``i`` and ``f_j(p) < f_j(q)`` for at least one
``j``; the Pareto set is the set of candidate points no other candidate dominates. An
objective to be maximised is minimised negated.

Spearman's rank correlation (Spearman 1904) is the Pearson correlation of the ranks, ties
given their mean rank (scipy.stats.rankdata ``average``).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.stats import rankdata

__all__ = ["as_minimised", "dominates", "pareto_mask", "spearman"]


def as_minimised(values, goals) -> np.ndarray:
    """(points, objectives) array with each ``max`` objective negated (``goals``: 'min'/'max' per column)."""
    f = np.array(values, dtype=float, copy=True).reshape(len(values), len(goals))
    for j, g in enumerate(goals):
        if g == "max":
            f[:, j] = -f[:, j]
        elif g != "min":
            raise ValueError(f"goal must be 'min' or 'max', got {g!r}")
    return f


def dominates(a, b) -> bool:
    """Whether objective vector ``a`` dominates ``b`` (every objective minimised)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return bool(np.all(a <= b) and np.any(a < b))


def pareto_mask(f, candidates=None) -> np.ndarray:
    """Boolean mask of the non-dominated rows of ``f`` (points x objectives, all minimised).

    Only rows with ``candidates`` True (default: every row with finite objectives) take
    part: a non-candidate is never on the front and never dominates. Equal points do not
    dominate each other (both are on the front).
    """
    f = np.asarray(f, dtype=float)
    if f.ndim != 2:
        raise ValueError(f"f must be a 2-d array (points x objectives), got shape {f.shape}")
    ok = np.all(np.isfinite(f), axis=1)
    if candidates is not None:
        ok &= np.asarray(candidates, bool)
    idx = np.flatnonzero(ok)
    g = f[idx]
    # dom[i, k]: candidate k dominates candidate i
    le = np.all(g[None, :, :] <= g[:, None, :], axis=2)
    lt = np.any(g[None, :, :] < g[:, None, :], axis=2)
    dominated = np.any(le & lt, axis=1)
    mask = np.zeros(len(f), bool)
    mask[idx[~dominated]] = True
    return mask


def spearman(x, y) -> float:
    """Spearman's rank correlation of ``x`` and ``y`` over the pairs where both are finite.

    NaN when fewer than 3 such pairs or when either is constant over them (no ranking).
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 3:
        return math.nan
    rx, ry = rankdata(x[ok]), rankdata(y[ok])
    if np.ptp(rx) == 0 or np.ptp(ry) == 0:
        return math.nan
    return float(np.corrcoef(rx, ry)[0, 1])
