"""Campaign statistics: success rates with confidence intervals, percentiles, worst
samples, and the sensitivity of the metrics to each uncertain parameter.

- Success rate: Wilson score interval at 95 % (Wilson 1927), which stays inside [0, 1]
  and is accurate for rates near 0 or 1 where the normal approximation is not.
- Sensitivity: Spearman rank correlation between each sampled parameter and a metric
  (the definition of scipy.stats.spearmanr, computed with numpy): monotone influence,
  robust to the metric's scale.
"""

from __future__ import annotations

import math

import numpy as np

from .worker import METRIC_NAMES

__all__ = ["wilson_interval", "summarise", "spearman", "compare_success_rates"]


def wilson_interval(successes: int, n: int, z: float = 1.959963984540054):
    if n == 0:
        return (math.nan, math.nan)
    if successes == 0:
        return (0.0, z * z / n / (1 + z * z / n))
    if successes == n:
        return (1.0 / (1 + z * z / n), 1.0)
    p = successes / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, centre - half), min(1.0, centre + half))


def summarise(metrics, values, indices, scenarios, controllers, parameter_names, worst=5):
    """metrics (N, ns, nc, nm), values (N, np), indices (N,) -> plain dict."""
    out = {}
    m = {name: k for k, name in enumerate(METRIC_NAMES)}
    for i, sc in enumerate(scenarios):
        for j, ctrl in enumerate(controllers):
            M = metrics[:, i, j, :]
            n = M.shape[0]
            succ = int(np.sum(M[:, m["passed"]] > 0.5))
            lo, hi = wilson_interval(succ, n)
            entry = {
                "samples": n,
                "success_rate": succ / n if n else math.nan,
                "success_rate_ci95": [lo, hi],
                "diverged": int(np.sum(M[:, m["diverged"]] > 0.5)),
                "percentiles": {
                    name: {f"p{q}": float(np.percentile(M[:, m[name]], q)) for q in (5, 50, 95)}
                    for name in ("iae_sum", "peak_error_max", "steady_state_error_max",
                                 "fin_saturated_fraction")},
            }
            order = np.lexsort((-M[:, m["iae_sum"]], M[:, m["passed"]]))  # failed first, then worst IAE
            entry["worst"] = [
                {"sample": int(indices[k]), "passed": bool(M[k, m["passed"]] > 0.5),
                 "diverged": bool(M[k, m["diverged"]] > 0.5), "iae_sum": float(M[k, m["iae_sum"]]),
                 "peak_error_max": float(M[k, m["peak_error_max"]]),
                 "values": {p: float(values[k, q]) for q, p in enumerate(parameter_names)}}
                for k in order[:worst]]
            sens = {}
            for q, p in enumerate(parameter_names):
                x, y = values[:, q], M[:, m["iae_sum"]]
                if np.ptp(x) == 0 or np.ptp(y) == 0:
                    sens[p] = None
                else:
                    sens[p] = spearman(x, y)
            entry["sensitivity_spearman_iae"] = sens
            out.setdefault(sc, {})[ctrl] = entry
    return out


def compare_success_rates(results: dict, scenarios, controllers) -> list[dict]:
    """Per scenario and pair of controllers: do their 95 % Wilson intervals separate them?

    The rule: controller a passes more often than b when the lower end of a's interval lies above the
    upper end of b's; when the intervals overlap the samples do not separate the two. ``results``:
    :func:`summarise`'s dict (its ``success_rate_ci95``). Returns one dict per (scenario, a, b), a before
    b in ``controllers``' order: ``scenario``, ``controllers`` [a, b], ``separated`` (bool) and
    ``better`` (the controller passing more often, None when they overlap).
    """
    out = []
    for sc in scenarios:
        for k, a in enumerate(controllers):
            for b in controllers[k + 1:]:
                (la, ha), (lb, hb) = (tuple(float(v) for v in results[sc][c]["success_rate_ci95"]) for c in (a, b))
                better = a if la > hb else b if lb > ha else None
                out.append({"scenario": sc, "controllers": [a, b], "separated": better is not None, "better": better})
    return out


def _average_ranks(x):
    """Ranks 1..n of ``x``, ties given their average rank (as ``scipy.stats.rankdata``)."""
    _, inv, counts = np.unique(x, return_inverse=True, return_counts=True)
    ends = np.cumsum(counts)
    return ((ends - (counts - 1) / 2.0))[inv.ravel()]


def spearman(x, y) -> float:
    """Spearman rank correlation: the Pearson correlation of the average ranks.

    The definition ``scipy.stats.spearmanr`` computes (numpy only here: importing
    scipy.stats costs about 0.5 s of every campaign command).
    """
    rx, ry = _average_ranks(np.asarray(x, float)), _average_ranks(np.asarray(y, float))
    rx, ry = rx - rx.mean(), ry - ry.mean()
    return float(np.dot(rx, ry) / np.sqrt(np.dot(rx, rx) * np.dot(ry, ry)))
