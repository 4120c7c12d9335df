"""The figure of the chapter "Variants beside the study": numbers in, SVG text out.

One horizontal bar chart, two panels sharing the rows (one row per variant and
controller): the sum over the channels of the IAE of each case, and the time with a
fin at its rate limit in each case. Drawn like :mod:`auvctl.report.figures` (Agg
canvas, no pyplot; Okabe & Ito colours with a hatch per case, so it reads in grey
print; text as paths; deterministic SVG).
"""

from __future__ import annotations

import io
import math
from collections.abc import Mapping, Sequence

from matplotlib import rc_context
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .figure_pool import figure
from .figures import PALETTE

__all__ = ["case_bars"]

_STYLE = {"font.size": 8.5, "axes.titlesize": 9.0, "legend.fontsize": 8.0, "axes.grid": True,
          "grid.color": "#b0b0b0", "grid.linewidth": 0.5, "svg.fonttype": "path",
          "svg.hashsalt": "auvctl-report-variants"}
_HATCHES = ("", "///", "...")


@figure
def case_bars(labels: Sequence[str], cases: Sequence[str], iae: Mapping, rate: Mapping) -> str:
    """Grouped horizontal bars: per row and case, the IAE sum [rad s] and the time at the fin rate limit [%].

    Parameters
    ----------
    labels : row labels, top to bottom
    cases : case names (one bar per case in each row)
    iae, rate : {case: [value per row]} (NaN or None: no bar)
    """
    if not labels or not cases:
        raise ValueError("case_bars needs at least one row and one case")
    n, k = len(labels), len(cases)
    height = 0.8 / k
    with rc_context(_STYLE):
        fig = Figure(figsize=(8.0, 0.9 + 0.32 * n * max(k, 2) / 2), layout="constrained")
        FigureCanvasAgg(fig)
        axes = fig.subplots(1, 2, sharey=True)
        for ax, values, title, xlabel in ((axes[0], iae, "tracking", "sum of IAE over the channels [rad s]"),
                                          (axes[1], rate, "fins", "time with a fin at its rate limit [%]")):
            for j, case in enumerate(cases):
                ys = [i + (j - (k - 1) / 2) * height for i in range(n)]
                xs = [float("nan") if v is None else float(v) for v in values.get(case, [None] * n)]
                xs = [x if math.isfinite(x) else 0.0 for x in xs]
                ax.barh(ys, xs, height=height * 0.95, color=PALETTE[(j + 2) % len(PALETTE)], edgecolor="#333333",
                        linewidth=0.5, hatch=_HATCHES[j % len(_HATCHES)], label=f"case {case}")
            ax.set_title(title)
            ax.set_xlabel(xlabel)
            ax.set_xlim(left=0.0)
        axes[0].set_yticks(range(n), labels)
        axes[0].invert_yaxis()
        axes[1].legend(loc="lower right")
        buf = io.StringIO()
        fig.savefig(buf, format="svg", metadata={"Date": None})
    return buf.getvalue()
