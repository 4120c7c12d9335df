"""The figure of the chapter "Design sweep": numbers in, SVG text out.

One panel per controller: the first two objectives of every point of the sweep
(feasible points as open circles, infeasible ones as crosses; failed designs have no
numbers and are not drawn), the Pareto front joined in objective order, the best point
and the study's own design marked. Drawn like :mod:`auvctl.report.figures` (Agg canvas,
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
    xs = [float(p["objectives"][names[0]]) for p in points]
    ys = [float(p["objectives"][names[1]]) for p in points]
    keep = [i for i in range(len(points)) if math.isfinite(xs[i]) and math.isfinite(ys[i])]
    return [xs[i] for i in keep], [ys[i] for i in keep]


@figure
def pareto_scatter(panels: Sequence[dict], names: Sequence[str], labels: Sequence[str]) -> str:
    """Scatter of objective ``names[1]`` against ``names[0]``, one panel per controller.

    Parameters
    ----------
    panels : per controller ``{"title", "feasible": [point], "infeasible": [point], "front": [point]
        (in objective order), "best": point or None, "study": point or None}``; a point is
        a dict with ``objectives`` {name: value}
    names : the two objectives drawn (x, y)
    labels : their axis labels
    """
    if not panels or len(names) != 2:
        raise ValueError("pareto_scatter needs at least one panel and two objectives")
    with rc_context(_STYLE):
        fig = Figure(figsize=(3.6 * len(panels) + 0.6, 3.4), layout="constrained")
        FigureCanvasAgg(fig)
        axes = fig.subplots(1, len(panels), squeeze=False)[0]
        for ax, panel in zip(axes, panels):
            x, y = _xy(panel["feasible"], names)
            ax.plot(x, y, "o", mfc="none", mec="#777777", ms=4, label="feasible")
            x, y = _xy(panel["infeasible"], names)
            if x:
                ax.plot(x, y, "x", color="#aaaaaa", ms=4, label="infeasible")
            x, y = _xy(panel["front"], names)
            if x:
                ax.plot(x, y, "-o", color=PALETTE[2], ms=4.5, lw=1.0, label="Pareto front")
            if panel.get("best"):
                x, y = _xy([panel["best"]], names)
                if x:
                    ax.plot(x, y, "s", mfc="none", mec=PALETTE[1], ms=9, mew=1.3, label="best (first objective)")
            if panel.get("study"):
                x, y = _xy([panel["study"]], names)
                if x:
                    what = "" if panel["study"].get("feasible") else " (infeasible)"
                    ax.plot(x, y, "*", color=PALETTE[0], ms=10, label=f"the study's design{what}")
            ax.set_title(panel["title"])
            ax.set_xlabel(labels[0])
            ax.set_ylabel(labels[1])
            ax.legend(loc="best")
        buf = io.StringIO()
        fig.savefig(buf, format="svg", metadata={"Date": None})
    return buf.getvalue()
