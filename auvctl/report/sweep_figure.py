"""The figure of the chapter "Design sweep": numbers in, SVG text out.

One column per controller (SMC and mu side by side), one row per objective pair: the
second objective against the first (tracking vs fin usage in the shipped specs) and, with
three objectives, the third against the first (tracking vs robustness). Every point of
the sweep (feasible points as open circles, infeasible ones as crosses; failed designs
have no numbers and are not drawn), the search's points, the Pareto front (non-dominated
over all objectives, so not a line in a plane of two), the best sampled point, the tuned
design and the study's own design marked. Drawn like :mod:`auvctl.report.figures` (Agg canvas,
no pyplot; Okabe & Ito colours, markers that read in grey print; text as paths;
deterministic SVG).
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence

from matplotlib import rc_context
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .figure_pool import figure
from .figures import PALETTE

__all__ = ["pareto_scatter"]

_STYLE = {"font.size": 8.5, "axes.titlesize": 9.0, "legend.fontsize": 7.5, "axes.grid": True,
          "grid.color": "#b0b0b0", "grid.linewidth": 0.5, "svg.fonttype": "path",
          "svg.hashsalt": "auvctl-report-sweep"}


def _xy(points, names):
    xs = [float(p.objectives[names[0]]) for p in points]
    ys = [float(p.objectives[names[1]]) for p in points]
    keep = [i for i in range(len(points)) if math.isfinite(xs[i]) and math.isfinite(ys[i])]
    return [xs[i] for i in keep], [ys[i] for i in keep]


@figure
def pareto_scatter(panels: Sequence[dict], names: Sequence[str], labels: Sequence[str]) -> str:
    """Scatter of the objectives ``names[1:]`` against ``names[0]``, one column per controller.

    Parameters
    ----------
    panels : per controller ``{"title", "feasible": [point], "infeasible": [point], "front": [point]
        (in objective order), "best": point or None, "study": point or None, and optionally
        "search": [point] (the search's points that were not sampled) and "tuned": point or None}``;
        a point is a record with ``objectives`` {name: value} and ``feasible``
        (:class:`auvctl.sweep_records.SweepPoint` or :class:`~auvctl.sweep_records.StudyDesign`)
    names : the objectives drawn: 2 (one row: names[1] against names[0]) or 3 (a second row:
        names[2] against names[0])
    labels : their axis labels
    """
    if not panels or len(names) not in (2, 3) or len(labels) != len(names):
        raise ValueError("pareto_scatter needs at least one panel and two or three objectives with their labels")
    pairs = [(0, k) for k in range(1, len(names))]
    with rc_context(_STYLE):
        fig = Figure(figsize=(3.6 * len(panels) + 0.6, 3.2 * len(pairs) + 0.2), layout="constrained")
        FigureCanvasAgg(fig)
        grid = fig.subplots(len(pairs), len(panels), squeeze=False)
        for row, (i, j) in enumerate(pairs):
            pair = (names[i], names[j])
            for ax, panel in zip(grid[row], panels):
                x, y = _xy(panel["feasible"], pair)
                ax.plot(x, y, "o", mfc="none", mec="#777777", ms=4, label="feasible")
                x, y = _xy(panel["infeasible"], pair)
                if x:
                    ax.plot(x, y, "x", color="#aaaaaa", ms=4, label="infeasible")
                x, y = _xy(panel.get("search") or [], pair)
                if x:
                    ax.plot(x, y, "+", color=PALETTE[4 % len(PALETTE)], ms=5, label="searched (not sampled)")
                x, y = _xy(panel["front"], pair)
                if x:
                    ax.plot(x, y, "o", color=PALETTE[2], ms=4.5, label="Pareto front (all objectives)")
                if panel.get("best"):
                    x, y = _xy([panel["best"]], pair)
                    if x:
                        ax.plot(x, y, "s", mfc="none", mec=PALETTE[1], ms=9, mew=1.3, label="best sampled")
                if panel.get("tuned"):
                    x, y = _xy([panel["tuned"]], pair)
                    if x:
                        ax.plot(x, y, "D", mfc="none", mec=PALETTE[3 % len(PALETTE)], ms=8, mew=1.3,
                                label="tuned (sampled or searched)")
                if panel.get("study"):
                    x, y = _xy([panel["study"]], pair)
                    if x:
                        what = "" if panel["study"].feasible else " (infeasible)"
                        ax.plot(x, y, "*", color=PALETTE[0], ms=10, label=f"the study's design{what}")
                ax.set_title(panel["title"])
                ax.set_xlabel(labels[i])
                ax.set_ylabel(labels[j])
                if row == 0:
                    ax.legend(loc="best")
        buf = io.StringIO()
        fig.savefig(buf, format="svg", metadata={"Date": None})
    return buf.getvalue()
