"""Report figures: pure functions, numbers in, SVG text out.

Each function takes plain arrays and labels, draws one matplotlib figure on an
Agg canvas (never pyplot, so no GUI backend and no global figure state) and
returns the SVG document as text. The report embeds it as a ``data:`` URI, so
the HTML stays one self-contained file. Each is decorated with
:func:`auvctl.report.figure_pool.figure`: inside the report stage it is drawn in a
worker process (called anywhere else, it draws at once, as before).

Print readability: every series differs by marker or line style as well as by
colour (Okabe & Ito colour-blind safe palette), so the figures read in grey
print; text is drawn as paths (``svg.fonttype = path``) so no font has to be
installed where the report is opened; axes carry their units. Log-axis tick labels are plain
text with Unicode superscripts (no mathtext) and log axes wider than five decades carry major
ticks only: together about a third of the drawing time (docs/benchmarks.md, Pipeline). Output is
deterministic for the same data (fixed SVG id salt, no date in the metadata).

Figures follow method.md section 2 (pole map, mode-shape bar charts, singular
values over frequency), section 3 (closed-loop poles of the sliding mode
design), section 4 (the bounds of the mu design, mu upper and lower bounds over
frequency, D scales and their rational fits, closed-loop singular values against
the bounds) and section 5 (attitude responses against the references, fin
angles and rates, the working-range probes).
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib import rc_context
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, LogFormatterSciNotation, NullLocator

from .figure_pool import figure

__all__ = ["pole_map", "mode_shapes", "singular_values", "design_bounds", "mu_bounds", "robust_stability_mu",
           "dscale_fits",
           "loop_gains", "attitude_responses", "fin_angles", "range_probes", "envelope", "PALETTE"]

#: Okabe & Ito (2008) colour-blind safe palette; black first.
PALETTE = ("#000000", "#D55E00", "#0072B2", "#009E73", "#E69F00", "#CC79A7", "#56B4E9")
#: (marker, filled) per series; paired with PALETTE by index
_MARKERS = (("x", True), ("o", False), ("s", False), ("^", False), ("D", False), ("+", True), ("v", False))
_LINESTYLES = ("-", "--", ":", "-.")

_STYLE = {
    "font.size": 9.0,
    "axes.titlesize": 9.5,
    "axes.labelsize": 9.0,
    "legend.fontsize": 8.0,
    "xtick.labelsize": 8.0,
    "ytick.labelsize": 8.0,
    "axes.grid": True,
    "grid.color": "#b0b0b0",
    "grid.linewidth": 0.5,
    "grid.alpha": 0.6,
    "axes.edgecolor": "#333333",
    "axes.linewidth": 0.8,
    "lines.linewidth": 1.4,
    "svg.fonttype": "path",
    "svg.hashsalt": "auvctl-report",
    "figure.dpi": 100.0,
}


def _new_figure(width_in: float, height_in: float) -> Figure:
    fig = Figure(figsize=(width_in, height_in), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


_SUPERSCRIPT = str.maketrans("0123456789-+", "\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076\u2077\u2078\u2079\u207b\u207a")


class _LogFormatterText(LogFormatterSciNotation):
    """Log-axis tick labels as plain text with Unicode superscripts ("10\u207b\u2074", "2\u00d710\u00b3").

    Same ticks and labels as matplotlib's default LogFormatterSciNotation, without mathtext:
    each SVG renderer has its own mathtext parser cache, so every figure parsed its tick labels
    again (about a third of the report's drawing time). DejaVu Sans, the font drawn, has the glyphs.
    """

    def __call__(self, x, pos=None):
        return _math_to_text(super().__call__(x, pos))


def _math_to_text(label: str) -> str:
    if not (label.startswith("$") and label.endswith("$")):
        return label
    body = label[1:-1]
    if body.startswith("\\mathdefault{") and body.endswith("}"):
        body = body[len("\\mathdefault{"):-1]
    body = body.replace("\\times", "\u00d7").replace("{", "").replace("}", "")
    head, _, exp = body.partition("^")
    text = head.replace("-", "\u2212") + exp.translate(_SUPERSCRIPT)
    if "\\" in text or "^" in text:   # anything else: keep matplotlib's mathtext label
        return label
    return text


#: log axes spanning more decades than this get no minor ticks (8 per decade, each a tick object
#: with its lines and label: a fifth of the report's drawing time; the major ticks and their grid stay)
MINOR_TICKS_MAX_DECADES = 5.0


def _log_ticks(fig: Figure) -> None:
    """Log-axis ticks: labels without mathtext (:class:`_LogFormatterText`) and no minor ticks
    on axes wider than :data:`MINOR_TICKS_MAX_DECADES` decades."""
    for ax in fig.axes:
        for axis, lim in ((ax.xaxis, ax.get_xlim()), (ax.yaxis, ax.get_ylim())):
            for get, put in ((axis.get_major_formatter, axis.set_major_formatter),
                             (axis.get_minor_formatter, axis.set_minor_formatter)):
                f = get()
                if type(f) is LogFormatterSciNotation:
                    put(_LogFormatterText(base=f._base, labelOnlyBase=f.labelOnlyBase,
                                          minor_thresholds=f.minor_thresholds, linthresh=f._linthresh))
            lo, hi = sorted(lim)
            if axis.get_scale() == "log" and lo > 0 and np.log10(hi / lo) > MINOR_TICKS_MAX_DECADES:
                axis.set_minor_locator(NullLocator())


def _to_svg(fig: Figure) -> str:
    _log_ticks(fig)
    buf = io.StringIO()
    fig.savefig(buf, format="svg", metadata={"Date": None})
    return buf.getvalue()


@figure
def pole_map(series: Sequence[tuple[str, Sequence[complex]]], *, title: str,
             symlog: bool = False, linthresh: float = 0.01) -> str:
    """Poles in the complex plane, one marker style per series.

    Parameters
    ----------
    series : sequence of (label, poles)
        Each label is shown in the legend (with the number of poles); poles are
        complex numbers [1/s].
    title : str
    symlog : bool
        Symmetric-log real axis, for poles spread over several decades (the
        linear region |Re| < ``linthresh`` is marked in the axis label).
    linthresh : float
        Linear range of the symmetric-log axis [1/s].

    Returns
    -------
    str
        SVG document.
    """
    with rc_context(_STYLE):
        fig = _new_figure(6.4, 3.6)
        ax = fig.add_subplot()
        reals = []
        for k, (label, poles) in enumerate(series):
            p = np.asarray(list(poles), dtype=complex).ravel()
            if p.size == 0:
                continue
            reals.extend(p.real.tolist())
            marker, filled = _MARKERS[k % len(_MARKERS)]
            colour = PALETTE[k % len(PALETTE)]
            style = ({"color": colour} if filled else {"facecolors": "none", "edgecolors": colour})
            ax.scatter(p.real, p.imag, s=50, marker=marker, linewidths=1.3, zorder=3 + k,
                       label=f"{label} ({p.size})", **style)
        ax.axvline(0.0, color="#555555", linewidth=0.9, zorder=1)
        ax.axhline(0.0, color="#555555", linewidth=0.6, zorder=1)
        if reals and max(reals) > 0:
            ax.axvspan(0.0, max(max(reals) * 1.15, 1e-3), color="#D55E00", alpha=0.07, zorder=0,
                       label="right half-plane (unstable)")
        if symlog:
            ax.set_xscale("symlog", linthresh=linthresh)
            if reals:  # fit the data: a decade-wide margin would waste half the axis
                lo, hi = min(reals), max(reals)
                ax.set_xlim(lo * 1.6 if lo < -linthresh else -2 * linthresh,
                            hi * 1.6 if hi > linthresh else linthresh)
            ax.set_xlabel(f"Re(s) [1/s] (symmetric log scale, linear for |Re| < {linthresh:g})")
        else:
            ax.set_xlabel("Re(s) [1/s]")
        ax.set_ylabel("Im(s) [rad/s]")
        ymax = max([abs(v) for _, poles in series for v in np.imag(np.asarray(list(poles), complex))] + [0.0])
        ax.set_ylim(-1.25 * ymax - 0.05, 1.25 * ymax + 0.05)
        ax.set_title(title)
        ax.legend(loc="best", frameon=True, framealpha=0.9)
        return _to_svg(fig)


@figure
def mode_shapes(shapes, states: Sequence[str], titles: Sequence[str]) -> str:
    """Bar charts of eigenvector magnitudes, one panel per mode.

    Parameters
    ----------
    shapes : array (n_states, n_modes)
        |eigenvector component|, normalised so the largest is 1 in each mode.
    states : sequence of str
        State names (bar labels).
    titles : sequence of str
        One title per mode (e.g. the pole and its kind).

    Returns
    -------
    str
        SVG document.
    """
    shapes = np.asarray(shapes, dtype=float)
    if shapes.ndim != 2 or shapes.shape[0] != len(states) or shapes.shape[1] != len(titles):
        raise ValueError(f"shapes must be (len(states), len(titles)) = ({len(states)}, {len(titles)}), "
                         f"got {shapes.shape}")
    n = shapes.shape[1]
    cols = min(n, 2)
    rows = int(np.ceil(n / cols))
    with rc_context(_STYLE):
        fig = _new_figure(6.4, 2.1 * rows + 0.3)
        axes = fig.subplots(rows, cols, squeeze=False, sharey=True)
        x = np.arange(len(states))
        for k in range(rows * cols):
            ax = axes[k // cols][k % cols]
            if k >= n:
                ax.set_visible(False)
                continue
            ax.bar(x, shapes[:, k], color=PALETTE[2], edgecolor="#000000", linewidth=0.5, width=0.7)
            ax.set_xticks(x, list(states))
            ax.set_ylim(0.0, 1.08)
            ax.set_title(titles[k])
            ax.grid(axis="x", visible=False)
            if k % cols == 0:
                ax.set_ylabel("|component| [-]\n(largest = 1)")
            if k // cols == rows - 1:
                ax.set_xlabel("state")
        return _to_svg(fig)


@figure
def singular_values(omega, sigma, channel_gain, outputs: Sequence[str], *,
                    reference: Mapping | None = None) -> str:
    """Singular values and per-output channel gains of the fin-to-attitude transfer.

    Parameters
    ----------
    omega : array (n_freq,)
        Frequencies [rad/s] (log-spaced).
    sigma : array (n_freq, n_sv)
        Singular values of G(j omega) [rad/rad] (absolute, not dB).
    channel_gain : array (n_freq, n_outputs)
        Euclidean norm of each output's row of G(j omega) [rad/rad].
    outputs : sequence of str
        Output names (legend of the channel gains).
    reference : mapping, optional
        The reference study's reported figures, drawn in grey and labelled as
        such: ``flat_gains`` (output name -> gain) and ``bandwidth`` [rad/s].

    Returns
    -------
    str
        SVG document.
    """
    omega = np.asarray(omega, dtype=float)
    sigma = np.asarray(sigma, dtype=float)
    chan = np.asarray(channel_gain, dtype=float)
    floor = 1e-300

    def db(x):
        return 20.0 * np.log10(np.maximum(x, floor))

    with rc_context(_STYLE):
        fig = _new_figure(6.4, 3.8)
        ax = fig.add_subplot()
        for i in range(sigma.shape[1]):  # wide light lines under the channel gains
            ax.semilogx(omega, db(sigma[:, i]), color="#9a9a9a", linestyle="-", linewidth=3.2,
                        solid_capstyle="butt", zorder=2, label="singular values" if i == 0 else None)
        for i, name in enumerate(outputs):
            ax.semilogx(omega, db(chan[:, i]), color=PALETTE[1 + i % (len(PALETTE) - 1)],
                        linestyle=_LINESTYLES[(1 + i) % len(_LINESTYLES)], linewidth=1.5, zorder=3,
                        label=f"channel gain {name} (row norm)")
        if reference:
            flat = dict(reference.get("flat_gains") or {})
            bw = reference.get("bandwidth")
            if flat:
                x_end = bw if bw else omega[-1]
                for j, gain in enumerate(flat.values()):
                    ax.hlines(db(gain), omega[0], x_end, color="#222222", linewidth=1.1,
                              linestyles=(0, (1, 1.5)), zorder=4,
                              label=None if j else "reference study: flat low-frequency gains")
                top = max(flat.values())
                ax.annotate("reference study: " + ", ".join(f"{n} {g:g}" for n, g in flat.items()),
                            xy=(omega[0], db(top)), xytext=(4, 4), textcoords="offset points",
                            fontsize=7.5, color="#222222", zorder=5)
            if bw:
                ax.axvline(bw, color="#222222", linewidth=0.9, linestyle=(0, (5, 3)), zorder=4,
                           label=f"reference study: bandwidth about {bw:g} rad/s")
        ax.axhline(0.0, color="#555555", linewidth=0.6, zorder=1)
        ax.set_xlim(omega[0], omega[-1])
        ax.set_xlabel(r"frequency $\omega$ [rad/s]")
        ax.set_ylabel("gain [dB] (20 log10 of rad/rad)")
        ax.set_title(r"Fin-to-attitude transfer $G(j\omega)$")
        ax.legend(loc="lower left", frameon=True, framealpha=0.9)
        return _to_svg(fig)


# --- closed loop: mu design, loop analysis, simulation (method.md sections 4 and 5) ---------------

def _db(x):
    return 20.0 * np.log10(np.maximum(np.asarray(x, dtype=float), 1e-300))


def envelope(t, y, bins: int = 300):
    """Thin a time series for plotting without losing its extremes.

    The samples are split into ``bins`` consecutive groups; each keeps its
    first sample and the samples where each column of ``y`` is smallest and
    largest, in time order. At print resolution (a few hundred pixels across)
    the plot is the same as that of every sample, noise and chattering
    included, for a fraction of the SVG size. Series with fewer than
    ``3 * bins`` samples are returned unchanged.

    Parameters
    ----------
    t : array (n,)
    y : array (n,) or (n, m)
    bins : int

    Returns
    -------
    (t, y) thinned, same column count.
    """
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    n = t.size
    if n < 3 * bins:
        return t, y
    y2 = y.reshape(n, -1)
    edges = np.linspace(0, n, bins + 1).astype(int)
    keep = [np.array([0, n - 1])]
    for a, b in zip(edges[:-1], edges[1:]):
        if b <= a:
            continue
        seg = y2[a:b]
        keep.append(a + np.concatenate(([0], np.argmin(seg, axis=0), np.argmax(seg, axis=0))))
    idx = np.unique(np.concatenate(keep))
    return t[idx], y[idx]


@figure
def design_bounds(omega, bounds: Sequence[tuple[str, Sequence[float], Sequence[float]]]) -> str:
    """The bounds of the mu design (inverse weights): rational bound and straight-line asymptotes.

    Parameters
    ----------
    omega : array (n_freq,)
        Frequencies [rad/s].
    bounds : sequence of (label, asymptote_db, rational_db)
        Per bound: the straight-line (Bode asymptote) bound as the study states it
        and the rational bound used by the design (with its floor), both in dB.

    Returns
    -------
    str
        SVG document.
    """
    omega = np.asarray(omega, dtype=float)
    with rc_context(_STYLE):
        fig = _new_figure(6.4, 3.4)
        ax = fig.add_subplot()
        for k, (label, asym, rat) in enumerate(bounds):
            colour = PALETTE[1 + k]
            ax.semilogx(omega, rat, color=colour, linestyle=_LINESTYLES[k % 2], linewidth=1.8,
                        label=f"{label}: rational bound used")
            ax.semilogx(omega, asym, color="#222222", linestyle=(0, (1, 1.5)), linewidth=1.0,
                        label="straight-line asymptotes (study)" if k == 0 else None)
        ax.axhline(0.0, color="#555555", linewidth=0.6)
        ax.set_xlim(omega[0], omega[-1])
        ax.set_xlabel(r"frequency $\omega$ [rad/s]")
        ax.set_ylabel("bound [dB] (20 log10 of rad/rad)")
        ax.set_title("Bounds of the mu design (per channel; weights = 1 / bound)")
        ax.legend(loc="best", frameon=True, framealpha=0.9)
        return _to_svg(fig)


@figure
def mu_bounds(curves: Sequence[Mapping], *, title: str, mark_peak: bool = True) -> str:
    """mu upper and lower bounds over frequency, with the mu = 1 line.

    Parameters
    ----------
    curves : sequence of mapping
        Each with ``omega`` [rad/s], ``upper`` and ``lower`` (the mu upper and
        lower bounds, [-]) and ``label`` (prefix of the legend entries, may be
        empty): the entries read "<label> upper bound" and "<label> lower bound".
    title : str
    mark_peak : bool
        Annotate the peak of each upper bound.

    Returns
    -------
    str
        SVG document.
    """
    with rc_context(_STYLE):
        fig = _new_figure(6.4, 3.6)
        ax = fig.add_subplot()
        for k, c in enumerate(curves):
            w = np.asarray(c["omega"], float)
            up, lo = np.asarray(c["upper"], float), np.asarray(c["lower"], float)
            colour = PALETTE[(1 + k) % len(PALETTE)] if len(curves) > 1 else PALETTE[2]
            prefix = (c.get("label") or "").strip()
            prefix = prefix + ": " if prefix else ""
            ax.loglog(w, up, color=colour, linewidth=3.0, alpha=0.45, solid_capstyle="butt",
                      label=f"{prefix}upper bound")
            ax.loglog(w, np.maximum(lo, 1e-300), color=colour if len(curves) > 1 else "#000000",
                      linestyle=(0, (4, 2)), linewidth=1.2, label=f"{prefix}lower bound")
            if mark_peak and up.size:
                i = int(np.argmax(up))
                ax.plot([w[i]], [up[i]], marker="o", markersize=5, markerfacecolor="none",
                        markeredgecolor=colour, linestyle="none")
                ax.annotate(f"peak of the upper bound {up[i]:.3g} at {w[i]:.3g} rad/s", xy=(w[i], up[i]),
                            xytext=(8, -14 - 12 * k), textcoords="offset points", fontsize=7.5, color="#222222")
        ax.axhline(1.0, color="#222222", linewidth=1.0, linestyle=(0, (1, 1.5)),
                   label="mu = 1 (robust performance limit)")
        top = max([float(np.max(c["upper"])) for c in curves] + [1.0])
        bottom = min([float(np.min(np.maximum(c["lower"], 1e-3))) for c in curves] + [1.0])
        ax.set_ylim(bottom / 1.6, top * 1.6)
        plain = FuncFormatter(lambda v, _: f"{v:g}")
        ax.yaxis.set_major_formatter(plain)
        ax.yaxis.set_minor_formatter(FuncFormatter(lambda v, _: f"{v:g}" if top / bottom < 30 else ""))
        lo_w = min(float(np.min(c["omega"])) for c in curves)
        hi_w = max(float(np.max(c["omega"])) for c in curves)
        ax.set_xlim(lo_w, hi_w)
        ax.set_xlabel(r"frequency $\omega$ [rad/s]")
        ax.set_ylabel("mu [-] (log scale)")
        ax.set_title(title)
        ax.legend(loc="best", frameon=True, framealpha=0.9)
        return _to_svg(fig)


@figure
def robust_stability_mu(curves: Sequence[Mapping], *, title: str,
                        limit_label: str = "mu = 1 (stability limit at the ranges)") -> str:
    """Mixed-mu upper and lower bounds of the robust stability problem over real parameter ranges.

    Parameters
    ----------
    curves : sequence of mapping
        One per controller: ``label``, ``omega`` [rad/s] (> 0), ``upper`` and ``lower``
        (the mu upper and lower bounds, [-]) and ``at_zero`` (``(upper, lower)`` at
        w = 0, drawn as markers at the left edge: real mu is evaluated there on the
        real matrix M(0), not approached along the grid).
    title : str
    limit_label : str
        Legend of the line mu = 1 (the robust-performance figure draws the same curves of its problem).

    Returns
    -------
    str
        SVG document. The line mu = 1 is the stability limit at the ranges themselves:
        the guaranteed margin is 1 / (peak of the upper bound).
    """
    with rc_context(_STYLE):
        fig = _new_figure(6.4, 3.6)
        ax = fig.add_subplot()
        lo_w = min(float(np.min(c["omega"])) for c in curves)
        hi_w = max(float(np.max(c["omega"])) for c in curves)
        edge = lo_w / 2.0
        values = [1.0]
        for k, c in enumerate(curves):
            w = np.asarray(c["omega"], float)
            up, lo = np.asarray(c["upper"], float), np.asarray(c["lower"], float)
            colour = PALETTE[(1 + k) % len(PALETTE)]
            marker = _MARKERS[(1 + k) % len(_MARKERS)][0]
            ax.loglog(w, up, color=colour, linewidth=3.0, alpha=0.45, solid_capstyle="butt",
                      label=f"{c['label']}: upper bound")
            ax.loglog(w, np.maximum(lo, 1e-300), color=colour, linestyle=(0, (4, 2)), linewidth=1.2,
                      label=f"{c['label']}: lower bound")
            z_up, z_lo = (float(v) for v in c["at_zero"])
            ax.plot([edge], [max(z_up, 1e-300)], marker=marker, markersize=7, markerfacecolor="none",
                    markeredgecolor=colour, linestyle="none")
            ax.plot([edge], [max(z_lo, 1e-300)], marker=".", markersize=4, color=colour, linestyle="none")
            values += [v for v in (*up, *lo, z_up, z_lo) if np.isfinite(v) and v > 0]
        ax.axhline(1.0, color="#222222", linewidth=1.0, linestyle=(0, (1, 1.5)),
                   label=limit_label)
        ax.axvline(lo_w / 1.25, color="#888888", linewidth=0.6)
        ax.annotate("w = 0", xy=(edge, 1.0), xytext=(0, 4), textcoords="offset points", fontsize=7.5,
                    ha="center", color="#222222")
        top, bottom = max(values), max(min(values), max(values) * 1e-6)
        ax.set_ylim(bottom / 1.6, top * 1.6)
        ax.set_xlim(edge / 1.6, hi_w)
        ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        ax.set_xlabel(r"frequency $\omega$ [rad/s] (markers at the left edge: $\omega$ = 0)")
        ax.set_ylabel("mu [-] (log scale)")
        ax.set_title(title)
        ax.legend(loc="best", frameon=True, framealpha=0.9)
        return _to_svg(fig)


@figure
def dscale_fits(panels: Sequence[tuple[str, Sequence[float], Sequence, Sequence]]) -> str:
    """D-scale samples (from the mu upper bound) and their rational fits, one panel per iteration.

    Parameters
    ----------
    panels : sequence of (title, omega, samples, fitted)
        ``omega`` [rad/s] (n_freq,); ``samples`` and ``fitted`` (n_freq, n_scales)
        magnitudes [-] (the last block's scale is normalised to 1 and not shown).

    Returns
    -------
    str
        SVG document.
    """
    n = len(panels)
    if n == 0:
        raise ValueError("dscale_fits needs at least one panel")
    cols = min(n, 2)
    rows = int(np.ceil(n / cols))
    with rc_context(_STYLE):
        fig = _new_figure(6.4, 2.3 * rows + 0.5)
        axes = fig.subplots(rows, cols, squeeze=False, sharex=True, sharey=True)
        for k in range(rows * cols):
            ax = axes[k // cols][k % cols]
            if k >= n:
                ax.set_visible(False)
                continue
            title, w, d, f = panels[k]
            d = np.asarray(d, float).reshape(len(w), -1)
            f = np.asarray(f, float).reshape(len(w), -1)
            for j in range(d.shape[1]):
                colour = PALETTE[(2 + j) % len(PALETTE)]
                ax.loglog(w, d[:, j], linestyle="none", marker="o", markersize=2.8, markerfacecolor="none",
                          markeredgecolor=colour, markeredgewidth=0.8,
                          label="D-scale samples" if j == 0 else None)
                ax.loglog(w, f[:, j], color="#000000", linewidth=1.2,
                          label="rational fit |d(jω)|" if j == 0 else None)
            ax.set_title(title, fontsize=8.5)
            if k % cols == 0:
                ax.set_ylabel("|d| [-]")
            if k // cols == rows - 1 or k + cols >= n:
                ax.set_xlabel("ω [rad/s]")
                ax.tick_params(labelbottom=True)
        axes[0][0].legend(loc="best", frameon=True, framealpha=0.9, fontsize=7.0)
        return _to_svg(fig)


@figure
def loop_gains(omega, series: Sequence[tuple[str, Mapping]], bound_S, bound_KS) -> str:
    """Largest and smallest singular values of S_o, T_o and K S_o against the bounds (dB).

    Parameters
    ----------
    omega : array (n_freq,)
        Frequencies [rad/s].
    series : sequence of (label, mapping)
        Per controller, ``S``, ``T``, ``KS``: arrays (n_freq, 2) with the
        largest and the smallest singular value [rad/rad] (absolute, not dB).
    bound_S, bound_KS : array (n_freq,)
        The study's bounds on S_o and on K S_o (= M_o) [rad/rad].

    Returns
    -------
    str
        SVG document.
    """
    omega = np.asarray(omega, float)
    panels = (("S", "output sensitivity $S_o$", bound_S, "bound on $S_o$"),
              ("T", "complementary sensitivity $T_o$", None, None),
              ("KS", "control sensitivity $K S_o$ (= $M_o$)", bound_KS, "bound on $M_o$"))
    with rc_context(_STYLE):
        fig = _new_figure(6.4, 7.6)
        axes = fig.subplots(3, 1, sharex=True)
        for ax, (key, name, bound, blabel) in zip(axes, panels):
            for k, (label, sv) in enumerate(series):
                colour = PALETTE[(1 + k) % len(PALETTE)]
                s = np.asarray(sv[key], float)
                ax.semilogx(omega, _db(s[:, 0]), color=colour, linestyle=_LINESTYLES[k % 2], linewidth=1.6,
                            label=f"{label}: largest singular value")
                ax.semilogx(omega, _db(s[:, 1]), color=colour, linestyle=_LINESTYLES[2 + k % 2],
                            linewidth=0.9, label=f"{label}: smallest singular value")
            if bound is not None:
                ax.semilogx(omega, _db(bound), color="#000000", linewidth=2.4, alpha=0.55,
                            label=f"{blabel} (study)")
            ax.axhline(0.0, color="#555555", linewidth=0.6)
            ax.set_title(name)
            ax.set_ylabel("gain [dB]\n(20 log10 rad/rad)")
            ax.legend(loc="best", frameon=True, framealpha=0.9, fontsize=7.0)
        axes[-1].set_xlim(omega[0], omega[-1])
        axes[-1].set_xlabel(r"frequency $\omega$ [rad/s]")
        return _to_svg(fig)


# --- input side: plant-input disturbances (auvctl.analysis.input_side) -----------------------

__all__ += ["input_sensitivities", "disturbance_responses"]


@figure
def input_sensitivities(omega, series: Sequence[tuple[str, Mapping]]) -> str:
    """Largest and smallest singular values of S_i = (I + K G)^-1 and of S_o G, per controller (dB).

    Parameters
    ----------
    omega : array (n_freq,)
        Frequencies [rad/s].
    series : sequence of (label, mapping)
        Per controller, ``Si`` (n_freq, n_inputs) and ``SoG`` (n_freq, k): all singular
        values, descending (absolute, not dB); the largest and the smallest are drawn.

    Returns
    -------
    str
        SVG document.
    """
    omega = np.asarray(omega, float)
    panels = (("Si", "input sensitivity $S_i = (I + K G)^{-1}$", "gain [dB]\n(20 log10 rad/rad)"),
              ("SoG", "fin disturbance to attitude $S_o G$", "gain [dB]\n(20 log10 rad/rad)"))
    with rc_context(_STYLE):
        fig = _new_figure(6.4, 5.4)
        axes = fig.subplots(2, 1, sharex=True)
        for ax, (key, name, ylabel) in zip(axes, panels):
            for k, (label, sv) in enumerate(series):
                colour = PALETTE[(1 + k) % len(PALETTE)]
                s = np.asarray(sv[key], float)
                ax.semilogx(omega, _db(s[:, 0]), color=colour, linestyle=_LINESTYLES[k % 2], linewidth=1.6,
                            label=f"{label}: largest singular value")
                ax.semilogx(omega, _db(s[:, -1]), color=colour, linestyle=_LINESTYLES[2 + k % 2],
                            linewidth=0.9, label=f"{label}: smallest singular value")
            ax.axhline(0.0, color="#555555", linewidth=0.6)
            ax.set_title(name)
            ax.set_ylabel(ylabel)
            ax.legend(loc="best", frameon=True, framealpha=0.9, fontsize=7.0)
        axes[-1].set_xlim(omega[0], omega[-1])
        axes[-1].set_xlabel(r"frequency $\omega$ [rad/s]")
        return _to_svg(fig)


@figure
def disturbance_responses(channels: Sequence[str], series: Sequence[tuple[str, Sequence, Sequence]], *,
                          title: str, band: float | None = None, ylabel_unit: str = "rad") -> str:
    """Attitude error after a constant disturbance, one panel per channel, on a logarithmic time axis.

    Parameters
    ----------
    channels : sequence of str
        Channel names (phi, theta, psi), one panel each.
    series : sequence of (label, t, y)
        Per controller: time [s] (n,), starting at 0 (the t = 0 sample is not drawn on the log
        axis), and attitude error (n, n_channels) [rad].
    title : str
    band : float, optional
        A settling band +/- band [rad] drawn as dotted lines.

    Returns
    -------
    str
        SVG document.
    """
    with rc_context(_STYLE):
        fig = _new_figure(6.4, 1.9 * len(channels) + 0.6)
        axes = fig.subplots(len(channels), 1, sharex=True, squeeze=False)[:, 0]
        t_lo, t_hi = np.inf, 0.0
        for i, (ax, ch) in enumerate(zip(axes, channels)):
            for k, (label, t, y) in enumerate(series):
                t = np.asarray(t, float)
                y = np.asarray(y, float)[:, i]
                keep = t > 0
                t_lo, t_hi = min(t_lo, float(t[keep][0])), max(t_hi, float(t[keep][-1]))
                marker, filled = _MARKERS[(1 + k) % len(_MARKERS)]
                ax.semilogx(t[keep], y[keep], color=PALETTE[(1 + k) % len(PALETTE)],
                            linestyle=_LINESTYLES[(2 * k) % len(_LINESTYLES)] if k else "-", linewidth=1.5,
                            marker=marker, markevery=0.1, markersize=4,
                            markerfacecolor=PALETTE[(1 + k) % len(PALETTE)] if filled else "none", label=label)
            if band is not None:
                for sgn in (1.0, -1.0):
                    ax.axhline(sgn * band, color="#555555", linestyle=":", linewidth=0.9,
                               label=f"$\\pm${band:g} {ylabel_unit}" if sgn > 0 else None)
            ax.axhline(0.0, color="#555555", linewidth=0.5)
            ax.set_ylabel(f"{ch} error [{ylabel_unit}]")
            if i == 0:
                ax.set_title(title)
                ax.legend(loc="best", frameon=True, framealpha=0.9, fontsize=7.0)
        axes[-1].set_xlabel("time [s] (logarithmic)")
        if t_hi > t_lo:
            axes[-1].set_xlim(t_lo, t_hi)
        return _to_svg(fig)


@figure
def attitude_responses(channels: Sequence[str], t_ref, ref, series: Sequence[tuple[str, Sequence, Sequence]], *,
                       title: str) -> str:
    """Attitude against its reference, one panel per channel, every controller on the same axes.

    Parameters
    ----------
    channels : sequence of str
        Channel names (phi, theta, psi), one panel each.
    t_ref, ref : arrays (n,), (n, n_channels)
        Time [s] and reference [rad].
    series : sequence of (label, t, attitude)
        Per controller: time [s] (n_k,) and attitude [rad] (n_k, n_channels).
    title : str

    Returns
    -------
    str
        SVG document.
    """
    ref = np.asarray(ref, float)
    with rc_context(_STYLE):
        fig = _new_figure(6.4, 1.9 * len(channels) + 0.6)
        axes = fig.subplots(len(channels), 1, sharex=True, squeeze=False)[:, 0]
        for i, (ax, ch) in enumerate(zip(axes, channels)):
            ax.plot(t_ref, ref[:, i], color="#000000", linestyle=(0, (4, 2)), linewidth=1.1, label="reference")
            for k, (label, t, att) in enumerate(series):
                t, a = envelope(t, np.asarray(att, float)[:, i])
                ax.plot(t, a, color=PALETTE[(1 + k) % len(PALETTE)],
                        linestyle=_LINESTYLES[(2 * k) % len(_LINESTYLES)] if k else "-", linewidth=1.5,
                        label=label)
            ax.set_ylabel(f"{ch} [rad]")
            if i == 0:
                ax.set_title(title)
                ax.legend(loc="upper left", frameon=True, framealpha=0.9, ncol=len(series) + 1)
        axes[-1].set_xlabel("time [s]")
        axes[-1].set_xlim(float(np.min(t_ref)), float(np.max(t_ref)))
        return _to_svg(fig)


@figure
def fin_angles(series: Sequence[tuple[str, Sequence, Sequence]], fin_names: Sequence[str], limit_deg, *,
               title: str) -> str:
    """Fin angles over time, one panel per controller (shared axes), with the angle limit.

    Parameters
    ----------
    series : sequence of (label, t, fins_deg)
        Per controller: time [s] (n,) and fin angles [deg] (n, n_fins).
    fin_names : sequence of str
    limit_deg : float
        Angle limit of the fins [deg] (drawn at +/- limit).
    title : str

    Returns
    -------
    str
        SVG document.
    """
    n = len(series)
    with rc_context(_STYLE):
        fig = _new_figure(6.4, 1.9 * n + 1.1)
        axes = fig.subplots(n, 1, sharex=True, sharey=True, squeeze=False)[:, 0]
        for ax, (label, t, fins) in zip(axes, series):
            fins = np.asarray(fins, float)
            for j, name in enumerate(fin_names):
                tj, fj = envelope(t, fins[:, j])
                ax.plot(tj, fj, color=PALETTE[j % len(PALETTE)],
                        linestyle=_LINESTYLES[(j // 4 + j // len(PALETTE)) % len(_LINESTYLES)], linewidth=1.0,
                        label=name)
            for sign in (1.0, -1.0):
                ax.axhline(sign * limit_deg, color="#777777", linewidth=1.0, linestyle=(0, (5, 3)),
                           label=f"angle limit ±{limit_deg:g} deg" if sign > 0 else None)
            ax.set_ylabel("fin angle [deg]")
            ax.set_title(f"{title}: {label}")
        axes[-1].set_xlabel("time [s]")
        axes[-1].set_xlim(min(float(np.min(t)) for _, t, _ in series), max(float(np.max(t)) for _, t, _ in series))
        handles, labels = axes[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside lower center", ncol=5, frameon=False, fontsize=7.0)
        return _to_svg(fig)


@figure
def range_probes(series: Sequence[Mapping], *, title: str) -> str:
    """Working-range search: each probed amplitude, pass or fail, per controller.

    Parameters
    ----------
    series : sequence of mapping
        Per controller: ``label``, ``probes`` (sequence of (amplitude [rad],
        passed)), ``largest_passing`` and ``smallest_failing`` [rad] (None
        where the search found none).
    title : str

    Returns
    -------
    str
        SVG document.
    """
    with rc_context(_STYLE):
        fig = _new_figure(6.4, 0.75 * len(series) + 1.7)
        ax = fig.add_subplot()
        first_pass = first_fail = first_range = True
        for k, s in enumerate(series):
            y = len(series) - 1 - k
            lp = s.get("largest_passing")
            if lp is not None:
                ax.plot([0.0, lp], [y, y], color=PALETTE[3], linewidth=6.0, alpha=0.35, solid_capstyle="butt",
                        label="working range found (up to the largest passing amplitude)" if first_range else None)
                first_range = False
            for a, ok in s["probes"]:
                if ok:
                    ax.plot([a], [y], marker="o", markersize=6, color=PALETTE[3], linestyle="none",
                            label="probe passed" if first_pass else None)
                    first_pass = False
                else:
                    ax.plot([a], [y], marker="x", markersize=7, markeredgewidth=1.6, color=PALETTE[1],
                            linestyle="none", label="probe failed" if first_fail else None)
                    first_fail = False
        ax.set_yticks(range(len(series)), [s["label"] for s in reversed(series)])
        ax.set_ylim(-0.7, len(series) - 0.3 + 0.6)
        ax.set_xlim(left=0.0)
        ax.grid(axis="y", visible=False)
        ax.set_xlabel("ramp amplitude [rad]")
        top = ax.secondary_xaxis("top", functions=(np.degrees, np.radians))
        top.set_xlabel("ramp amplitude [deg]")
        ax.set_title(title)
        ax.legend(loc="upper left", frameon=True, framealpha=0.9, fontsize=7.0, ncol=3)
        return _to_svg(fig)


# --- Monte Carlo campaign (auvctl campaign) -------------------------------------------------------

__all__ += ["sample_histograms", "parameter_scatter", "worst_case_responses"]

#: resolution [dpi] of the rasterised markers of :func:`parameter_scatter` (sharp at 1.5 times screen size)
_RASTER_DPI = 150.0


def _spread_log(values) -> bool:
    """True when positive finite values span more than two decades (a log axis reads better)."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    return v.size > 1 and float(np.min(v)) > 0 and float(np.max(v)) / float(np.min(v)) > 100.0


@figure
def sample_histograms(panels: Sequence[tuple[str, Sequence[tuple[str, Sequence[float]]]]], *, xlabel: str,
                      title: str, bins: int = 30) -> str:
    """Histograms of a per-sample metric, one panel per group, the series of a panel overlaid.

    Parameters
    ----------
    panels : sequence of (panel title, sequence of (label, values))
        Per panel (a scenario), each series (a controller) with its sample
        values. The series of a panel share their bins (logarithmic when the
        positive values span more than two decades); non-finite values are
        counted in the legend, not drawn.
    xlabel : str
        Axis label with its unit.
    title : str
    bins : int

    Returns
    -------
    str
        SVG document.
    """
    n = len(panels)
    with rc_context(_STYLE):
        fig = _new_figure(6.4, 2.0 * n + 0.7)
        axes = fig.subplots(n, 1, squeeze=False)[:, 0]
        for ax, (ptitle, series) in zip(axes, panels):
            every = np.concatenate([np.asarray(v, float).ravel() for _, v in series]) if series else np.zeros(0)
            finite = every[np.isfinite(every)]
            log = _spread_log(finite)
            if finite.size == 0:
                edges = np.linspace(0.0, 1.0, bins + 1)
            elif log:
                edges = np.geomspace(float(np.min(finite)), float(np.max(finite)), bins + 1)
            else:
                lo, hi = float(np.min(finite)), float(np.max(finite))
                if hi <= lo:
                    lo, hi = lo - 0.5 * max(abs(lo), 1e-12), hi + 0.5 * max(abs(hi), 1e-12)
                edges = np.linspace(lo, hi, bins + 1)
            for k, (label, values) in enumerate(series):
                v = np.asarray(values, float).ravel()
                ok = np.isfinite(v)
                extra = f", {int(np.sum(~ok))} not finite, not drawn" if np.any(~ok) else ""
                colour = PALETTE[(1 + k) % len(PALETTE)]
                ax.hist(v[ok], bins=edges, histtype="step", color=colour, linewidth=1.6,
                        linestyle=_LINESTYLES[(2 * k) % len(_LINESTYLES)],
                        label=f"{label} ({int(np.sum(ok))} samples{extra})")
            if log:
                ax.set_xscale("log")
            ax.set_ylabel("samples [-]")
            ax.set_title(ptitle)
            ax.legend(loc="upper right", frameon=True, framealpha=0.9, fontsize=7.0)
            ax.set_xlabel(xlabel + (" (log scale)" if log else ""))
        fig.suptitle(title, fontsize=9.5)
        return _to_svg(fig)


@figure
def parameter_scatter(panels: Sequence[Mapping], *, ylabel: str, title: str) -> str:
    """A per-sample metric against one sampled parameter, one panel per group, the series overlaid.

    Parameters
    ----------
    panels : sequence of mapping
        Per panel: ``title``, ``xlabel`` (the parameter, with its unit) and
        ``series``: a sequence of mappings with ``label``, ``x`` and ``y`` (per
        sample) and ``passed`` (bool per sample; failed samples are drawn as
        crosses, passed ones as open markers).
    ylabel : str
        Axis label of the metric, with its unit (log scale when the values
        span more than two decades).
    title : str

    Returns
    -------
    str
        SVG document.
    """
    n = len(panels)
    markers = ("o", "s", "^", "D")
    with rc_context(_STYLE):
        fig = _new_figure(6.4, 2.3 * n + 0.7)
        axes = fig.subplots(n, 1, squeeze=False)[:, 0]
        for ax, panel in zip(axes, panels):
            ys = []
            for k, s in enumerate(panel["series"]):
                x, y = np.asarray(s["x"], float), np.asarray(s["y"], float)
                ok = np.asarray(s["passed"], bool)
                colour = PALETTE[(1 + k) % len(PALETTE)]
                ys.append(y)
                # the markers are rasterised (an image inside the SVG, at _RASTER_DPI): thousands of
                # samples would otherwise make thousands of SVG elements; axes and text stay vector
                ax.plot(x[ok], y[ok], linestyle="none", marker=markers[k % len(markers)], markersize=3.6,
                        markerfacecolor="none", markeredgecolor=colour, markeredgewidth=0.8, rasterized=True,
                        label=f"{s['label']}: passed ({int(ok.sum())})")
                if np.any(~ok):
                    ax.plot(x[~ok], y[~ok], linestyle="none", marker="x", markersize=4.5, color=colour,
                            markeredgewidth=1.1, rasterized=True, label=f"{s['label']}: failed ({int((~ok).sum())})")
            if ys and _spread_log(np.concatenate(ys)):
                ax.set_yscale("log")
            ax.set_xlabel(panel["xlabel"])
            ax.set_ylabel(ylabel)
            ax.set_title(panel["title"])
            ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=True, framealpha=0.9, fontsize=7.0)
        fig.suptitle(title, fontsize=9.5)
        buf = io.StringIO()
        fig.savefig(buf, format="svg", metadata={"Date": None}, dpi=_RASTER_DPI)
        return buf.getvalue()


@figure
def worst_case_responses(channels: Sequence[str], columns: Sequence[Mapping], *, title: str,
                         bins: int = 100) -> str:
    """Attitude of single runs against their references: one row per channel, one column per run.

    Parameters
    ----------
    channels : sequence of str
        Channel names (phi, theta, psi), one row each.
    columns : sequence of mapping
        Per run: ``title``, ``t`` (n,) [s], ``attitude`` (n, n_channels) and
        ``reference`` (n, n_channels) [rad]. Both are thinned with
        :func:`envelope` (extremes kept).
    title : str
    bins : int
        Envelope bins per series (the panels are half as wide as a full figure).

    Returns
    -------
    str
        SVG document.
    """
    nr, nc = len(channels), len(columns)
    with rc_context(_STYLE):
        fig = _new_figure(6.4, 1.6 * nr + 0.9)
        axes = fig.subplots(nr, nc, sharex=True, squeeze=False)
        for j, col in enumerate(columns):
            t = np.asarray(col["t"], float)
            tr, ref = envelope(t, np.asarray(col["reference"], float), bins)
            ta, att = envelope(t, np.asarray(col["attitude"], float), bins)
            colour = PALETTE[(1 + j) % len(PALETTE)]
            for i, ch in enumerate(channels):
                ax = axes[i][j]
                ax.plot(tr, ref[:, i], color="#000000", linestyle=(0, (4, 2)), linewidth=1.1, label="reference")
                ax.plot(ta, att[:, i], color=colour, linewidth=1.4, label="attitude")
                if j == 0:
                    ax.set_ylabel(f"{ch} [rad]")
                if i == 0:
                    ax.set_title(col["title"], fontsize=8.5)
                    ax.legend(loc="upper left", frameon=True, framealpha=0.9, fontsize=7.0)
                if i == nr - 1:
                    ax.set_xlabel("time [s]")
                    ax.set_xlim(float(t[0]), float(t[-1]))
        fig.suptitle(title, fontsize=9.5)
        return _to_svg(fig)


# --- Actuator usage of the nonlinear runs -----------------------------------------------------------

__all__ += ["fin_rates", "linear_predictions"]


@figure
def fin_rates(series: Sequence[tuple[str, Sequence, Sequence]], fin_names: Sequence[str], limit_deg_s, *,
              title: str) -> str:
    """Fin rates over time, one panel per controller (shared axes), with the rate limit.

    Parameters
    ----------
    series : sequence of (label, t, rates_deg_s)
        Per controller: time [s] (n,) at which each rate is drawn (e.g. the middle
        of its sample interval) and the fin rates [deg/s] (n, n_fins).
    fin_names : sequence of str
    limit_deg_s : float or sequence of float
        Rate limit(s) of the fins [deg/s]; each distinct value is drawn at +/- limit.
    title : str

    Returns
    -------
    str
        SVG document.
    """
    limits = sorted({float(v) for v in np.atleast_1d(np.asarray(limit_deg_s, float))})
    n = len(series)
    with rc_context(_STYLE):
        fig = _new_figure(6.4, 1.9 * n + 1.1)
        axes = fig.subplots(n, 1, sharex=True, sharey=True, squeeze=False)[:, 0]
        for ax, (label, t, rates) in zip(axes, series):
            rates = np.asarray(rates, float)
            for j, name in enumerate(fin_names):
                tj, rj = envelope(t, rates[:, j])
                ax.plot(tj, rj, color=PALETTE[j % len(PALETTE)],
                        linestyle=_LINESTYLES[(j // 4 + j // len(PALETTE)) % len(_LINESTYLES)], linewidth=1.0,
                        label=name)
            for lim in limits:
                for sign in (1.0, -1.0):
                    ax.axhline(sign * lim, color="#777777", linewidth=1.0, linestyle=(0, (5, 3)),
                               label=f"rate limit ±{lim:g} deg/s" if sign > 0 else None)
            ax.set_ylabel("fin rate [deg/s]")
            ax.set_title(f"{title}: {label}")
        axes[-1].set_xlabel("time [s]")
        axes[-1].set_xlim(min(float(np.min(t)) for _, t, _ in series), max(float(np.max(t)) for _, t, _ in series))
        handles, labels = axes[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside lower center", ncol=5, frameon=False, fontsize=7.0)
        return _to_svg(fig)


@figure
def linear_predictions(channels: Sequence[str], t_ref, ref, series: Sequence[Mapping], *, title: str) -> str:
    """Attitude of each controller on the nonlinear vehicle beside its linear prediction.

    One panel per channel; per controller one colour, the nonlinear run solid and
    the linear prediction dotted; the reference dashed black; legend below.

    Parameters
    ----------
    channels : sequence of str
    t_ref, ref : arrays (n,), (n, n_channels)  time [s] and reference [rad]
    series : sequence of mapping
        Per controller: ``label``, ``t`` and ``attitude`` (nonlinear run) and
        ``t_linear`` and ``attitude_linear`` (linear prediction) [s, rad].
    title : str

    Returns
    -------
    str
        SVG document.
    """
    ref = np.asarray(ref, float)
    with rc_context(_STYLE):
        fig = _new_figure(6.4, 1.9 * len(channels) + 1.0)
        axes = fig.subplots(len(channels), 1, sharex=True, squeeze=False)[:, 0]
        for i, (ax, ch) in enumerate(zip(axes, channels)):
            ax.plot(t_ref, ref[:, i], color="#000000", linestyle=(0, (4, 2)), linewidth=1.1, label="reference")
            for k, s in enumerate(series):
                colour = PALETTE[(1 + k) % len(PALETTE)]
                t, a = envelope(s["t"], np.asarray(s["attitude"], float)[:, i])
                ax.plot(t, a, color=colour, linestyle="-", linewidth=1.5, label=f"{s['label']}, nonlinear")
                t, a = envelope(s["t_linear"], np.asarray(s["attitude_linear"], float)[:, i])
                ax.plot(t, a, color=colour, linestyle=":", linewidth=1.8, label=f"{s['label']}, linear prediction")
            ax.set_ylabel(f"{ch} [rad]")
            if i == 0:
                ax.set_title(title)
        axes[-1].set_xlabel("time [s]")
        axes[-1].set_xlim(float(np.min(t_ref)), float(np.max(t_ref)))
        handles, labels = axes[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside lower center", ncol=3, frameon=False, fontsize=7.5)
        return _to_svg(fig)
