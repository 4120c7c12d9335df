"""The figure of the chapter "Gain schedule": the design-i / plant-j grid as heat maps, numbers in, SVG out.

Two rows of panels, one column per controller: the guaranteed multivariable disk margin
(from the mu upper bound; larger is better) and the robust-performance mu upper bound
(log colour scale; smaller is better) of the controller designed at point i (row) on the
plant of point j (column). Each cell is written out too, so the figure reads in grey print;
an unstable loop is a hatched grey cell marked "unstable". Drawn like
:mod:`auvctl.report.figures` (Agg canvas, no pyplot; text as paths; deterministic SVG).
"""

from __future__ import annotations

import io
import math
from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib import colormaps, rc_context
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import LogNorm, Normalize
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

__all__ = ["design_grid"]

_STYLE = {"font.size": 8.0, "axes.titlesize": 8.5, "axes.grid": False, "svg.fonttype": "path",
          "svg.hashsalt": "auvctl-report-schedule"}


def _finite(values) -> np.ndarray:
    a = np.array([[math.nan if v is None else float(v) for v in row] for row in values], float)
    return a[np.isfinite(a)]


def _panel(fig, ax, values, stable, names, title, norm, cmap, fmt):
    n = len(names)
    a = np.array([[math.nan if v is None else float(v) for v in row] for row in values], float)
    shown = np.where(np.isfinite(a) & np.asarray(stable, bool), a, np.nan)
    cmap = colormaps[cmap]
    im = ax.imshow(np.ma.masked_invalid(shown), cmap=cmap, norm=norm, origin="upper")
    for i in range(n):
        for j in range(n):
            if not stable[i][j]:
                ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, facecolor="#d0d0d0", edgecolor="#555555",
                                       hatch="///", linewidth=0.5))
                ax.text(j, i, "unstable", ha="center", va="center", fontsize=7)
            elif math.isfinite(a[i, j]):
                r, g, b, _ = cmap(norm(a[i, j]))
                ax.text(j, i, format(a[i, j], fmt), ha="center", va="center", fontsize=7,
                        color="white" if 0.299 * r + 0.587 * g + 0.114 * b < 0.5 else "black")
        ax.add_patch(Rectangle((i - 0.5, i - 0.5), 1, 1, fill=False, edgecolor="black", linewidth=1.2))
    ax.set_xticks(range(n), names)
    ax.set_yticks(range(n), names)
    ax.set_xlabel("plant at point j")
    ax.set_ylabel("designed at point i")
    ax.set_title(title)
    fig.colorbar(im, ax=ax, shrink=0.8)


def design_grid(names: Sequence[str], controllers: Sequence[str], margin: Mapping, mu_upper: Mapping,
                stable: Mapping) -> str:
    """Heat maps of the design grid.

    Parameters
    ----------
    names : point names (rows: design point i, columns: plant point j)
    controllers : display labels, one column of panels each (keys of the mappings)
    margin, mu_upper : {label: n x n values} guaranteed multivariable disk margin and robust-performance mu
        upper bound (None or NaN: not computed)
    stable : {label: n x n bools} closed-loop stability of each cell
    """
    if not names or not controllers:
        raise ValueError("design_grid needs at least one point and one controller")
    k, n = len(controllers), len(names)
    side = 1.0 + 0.55 * n
    with rc_context(_STYLE):
        fig = Figure(figsize=(max(6.0, k * (side + 1.2)), 2 * side + 0.6), layout="constrained")
        FigureCanvasAgg(fig)
        axes = np.atleast_2d(fig.subplots(2, k, squeeze=False))
        m_all, u_all = (np.concatenate([_finite(d[c]) for c in controllers]) for d in (margin, mu_upper))
        m_norm = Normalize(vmin=0.0, vmax=float(max(m_all.max(), 1e-3)) if m_all.size else 1.0)
        u_norm = (LogNorm(vmin=float(u_all.min()), vmax=float(max(u_all.max(), u_all.min() * 1.01)))
                  if u_all.size and u_all.min() > 0 else Normalize(0.0, 1.0))
        for col, c in enumerate(controllers):
            _panel(fig, axes[0, col], margin[c], stable[c], names, f"{c}\nmultivariable disk margin (mu upper bound)",
                   m_norm, "viridis", ".2f")
            _panel(fig, axes[1, col], mu_upper[c], stable[c], names, f"{c}\nrobust performance, mu upper bound",
                   u_norm, "viridis_r", ".3g")
        buf = io.StringIO()
        fig.savefig(buf, format="svg", metadata={"Date": None})
    return buf.getvalue()
