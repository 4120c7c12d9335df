"""The figures of the chapter "Mission": numbers in, SVG text out.

Drawn like :mod:`auvctl.report.figures` (Agg canvas, no pyplot; Okabe & Ito colours with a line
style per run, so they read in grey print; text as paths; deterministic SVG):

- :func:`plan_view`: north over east (a map), the waypoints and the start, the path of every run;
- :func:`mission_profiles`: depth, surge speed and cross-track error over time, each run beside the
  references (depth and speed references are the same for every run).
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib import rc_context

from .figures import _STYLE, PALETTE, _new_figure

__all__ = ["plan_view", "mission_profiles"]

_LINES = ("-", "--", ":", "-.", (0, (5, 1, 1, 1)), (0, (1, 1)))


def _svg(fig) -> str:
    buf = io.StringIO()
    fig.savefig(buf, format="svg", metadata={"Date": None})
    return buf.getvalue()


def _style(i: int) -> dict:
    return {"color": PALETTE[(i + 1) % len(PALETTE)], "linestyle": _LINES[i % len(_LINES)], "linewidth": 1.3}


def plan_view(waypoints, start, series: Sequence[Mapping]) -> str:
    """Plan view: north [m] over east [m]; ``series``: dicts with ``label``, ``north``, ``east``."""
    with rc_context({**_STYLE, "svg.hashsalt": "auvctl-report-mission"}):
        fig = _new_figure(6.4, 5.6)
        ax = fig.add_subplot(1, 1, 1)
        wp = np.asarray(waypoints, float).reshape(-1, 2)
        st = np.asarray(start, float)[:2]
        path = np.vstack([st, wp])
        ax.plot(path[:, 1], path[:, 0], color="#777777", linestyle=(0, (2, 2)), linewidth=1.0, label="legs")
        ax.plot(wp[:, 1], wp[:, 0], "s", markerfacecolor="none", markeredgecolor="#000000", markersize=7,
                label="waypoints")
        for k, (n, e) in enumerate(wp):
            ax.annotate(str(k + 1), (e, n), textcoords="offset points", xytext=(6, 4), fontsize=8)
        ax.plot([st[1]], [st[0]], "^", color="#000000", markersize=7, label="start")
        for i, s in enumerate(series):
            ax.plot(s["east"], s["north"], label=s["label"], **_style(i))
        ax.set_xlabel("east [m]")
        ax.set_ylabel("north [m]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.legend(loc="best")
        return _svg(fig)


def mission_profiles(series: Sequence[Mapping], t_ref, depth_ref, speed_ref) -> str:
    """Depth [m] (down), surge speed [m/s] and cross-track error [m] over time [s].

    ``series``: dicts with ``label``, ``t``, ``depth``, ``speed``, ``cross_track``.
    """
    with rc_context({**_STYLE, "svg.hashsalt": "auvctl-report-mission"}):
        fig = _new_figure(7.2, 7.0)
        axes = fig.subplots(3, 1, sharex=True)
        axes[0].plot(t_ref, depth_ref, color="#000000", linewidth=1.0, label="depth reference")
        axes[1].plot(t_ref, speed_ref, color="#000000", linewidth=1.0, label="speed reference")
        for i, s in enumerate(series):
            axes[0].plot(s["t"], s["depth"], label=s["label"], **_style(i))
            axes[1].plot(s["t"], s["speed"], label=s["label"], **_style(i))
            axes[2].plot(s["t"], s["cross_track"], label=s["label"], **_style(i))
        axes[0].invert_yaxis()
        axes[0].set_ylabel("depth z [m]")
        axes[1].set_ylabel("surge speed u [m/s]")
        axes[2].set_ylabel("cross-track error [m]")
        axes[2].set_xlabel("time [s]")
        axes[0].legend(loc="best", ncols=2)
        return _svg(fig)
