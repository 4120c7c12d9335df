"""Generalized plants for mixed-sensitivity H-infinity and mu synthesis (pure maths).

Implements the interconnection of ``docs/method.md`` section 4 (plant ``P`` with
inputs ``(w, u)`` and outputs ``(z, y)``) for the study's problem, built with
:func:`control.interconnect` from named signals (no hand-written index arrays).
Conventions follow Skogestad & Postlethwaite, *Multivariable Feedback Control*, 2nd
ed., sections 3.8 and 8.10: the controller sees the error ``e = w - G u`` and
``u = K e`` (positive feedback in the lower LFT ``F_l(P, K)``), so
``S_o = (I + G K)^-1`` and ``e = S_o w``, ``u = K S_o w``.

Study problem (:func:`mixed_sensitivity_plant`), ``ny`` outputs (3: phi, theta,
psi) and ``nu`` fins (8)::

    w_unc (ny) --+                          additive output uncertainty:
    w     (ny) --|-> e = w - G u - w_unc      G_p = G + Delta_A W_unc
    u     (nu) --+
    z_unc  = W_unc u       (nu)   -> nominal  W_unc K S_o w
    z_perf = W_perf e      (ny)   -> nominal  W_perf S_o w
    y      = e             (ny)

The closed loop ``N = F_l(P, K)`` maps ``[w_unc; w]`` to ``[z_unc; z_perf]``:
``N = [[-W_unc M_o, W_unc M_o], [-W_perf S_o, W_perf S_o]]`` with
``M_o = K S_o``. Its block structure for mu (MATLAB convention, row ``[k1 k2]`` = a
full complex block ``Delta_i`` of size ``k1 x k2``, ``N`` of size
``sum(k2) x sum(k1)``) is ``[[ny, nu], [ny, ny]]``:

* the uncertainty block ``Delta_A`` (``ny x nu``, e.g. 3 x 8 for the NPS AUV II, full complex), closing
  ``z_unc -> w_unc``; it "sees" the ``nu x ny`` (8 x 3) transfer ``W_unc M_o``
  (robust stability against additive plant uncertainty ``||Delta_A|| <= 1``);
* the performance block ``Delta_P`` (``ny x ny`` = 3 x 3, full complex), closing
  ``z_perf -> w``; it sees ``W_perf S_o``. The performance block comes last, so its
  D scaling is the one normalised to 1.

``mu(N) < 1`` on all frequencies is robust performance (method section 4). With
``uncertainty_channel=False`` the plant is the plain S/KS problem, inputs ``(w, u)``,
outputs ``(z_perf, z_unc, y)``, ``F_l(P, K) = [W_perf S_o; W_unc K S_o]``.

Input disturbance (``W_dist``, optional): a disturbance ``d`` added at the plant input,
``u_p = u + W_dist d`` (a fin bias), gives ``F_l(P, K)`` the further columns
``[-W_unc K S_o G W_dist; -W_perf S_o G W_dist]`` (``K S_o G = T_i``). Penalising
``S_o G`` keeps the synthesis from cancelling slow stable plant poles with controller
zeros (they stay in ``S_o G`` although they leave ``S_o`` and ``K S_o``: Skogestad &
Postlethwaite section 4.7, internal stability) and, with the low-frequency level of
``W_perf``, asks for integral action
against a constant bias. ``d`` is a performance input: the performance block becomes
``(ny + nd) x ny``, i.e. ``blocks = [[ny, nu], [ny + nd, ny]]``.

:func:`input_uncertainty_plant` builds the robust-performance plant with input
multiplicative uncertainty ``G (I + W_in Delta_I)`` of Skogestad & Postlethwaite
section 8.12 (the distillation DK-iteration example), used as a benchmark.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg

from auvctl.errors import DesignError

__all__ = [
    "GeneralizedPlant",
    "mixed_sensitivity_plant",
    "input_uncertainty_plant",
    "shift_imaginary_axis_poles",
]


@dataclass(frozen=True)
class GeneralizedPlant:
    """A partitioned generalized plant ``P: (w, u) -> (z, y)``.

    Attributes
    ----------
    system : control.StateSpace
        ``P`` with named signals, inputs ordered ``(w, u)``, outputs ``(z, y)``.
    input_groups, output_groups : tuple of (str, tuple of str)
        Ordered signal groups, e.g. ``(("w_unc", (...)), ("w", (...)), ("u", (...)))``.
    nw, nu, nz, ny : int
        Partition sizes: exogenous inputs (all of ``w``), controls, exogenous
        outputs (all of ``z``), measurements.
    blocks : numpy.ndarray
        ``(n_blocks, 2)`` int, MATLAB-style block structure of ``F_l(P, K)``
        (row ``[k1, k2]``: full complex block of size ``k1 x k2``); the
        performance block is last.
    block_names : tuple of str
        A name per block row.
    controller_inputs, controller_outputs : tuple of str
        Signal names for a controller ``K: y -> u``.
    """

    system: control.StateSpace
    input_groups: tuple
    output_groups: tuple
    nw: int
    nu: int
    nz: int
    ny: int
    blocks: np.ndarray
    block_names: tuple
    controller_inputs: tuple
    controller_outputs: tuple

    def group(self, name: str) -> tuple:
        """Signal labels of an input or output group."""
        for g, labels in self.input_groups + self.output_groups:
            if g == name:
                return labels
        raise DesignError(f"group must be one of "
                          f"{[g for g, _ in self.input_groups + self.output_groups]}, "
                          f"got {name!r}")

    def closed_loop(self, K) -> control.StateSpace:
        """``F_l(P, K)`` (``u = K y``), inputs ``w``, outputs ``z``, named."""
        K = control.ss(K)
        if K.ninputs != self.ny or K.noutputs != self.nu:
            raise DesignError(f"controller must be {self.nu}x{self.ny} (u x y), "
                              f"got {K.noutputs}x{K.ninputs}")
        cl = self.system.lft(K, nu=self.nu, ny=self.ny)
        w = [lab for g, labs in self.input_groups if g != "u" for lab in labs]
        z = [lab for g, labs in self.output_groups if g != "y" for lab in labs]
        return control.ss(cl.A, cl.B, cl.C, cl.D, inputs=w, outputs=z)


def _check_plant(G):
    if not isinstance(G, (control.StateSpace, control.TransferFunction)):
        raise DesignError(f"G must be a control.StateSpace, got {type(G).__name__}")
    G = control.ss(G)
    if not G.isctime(strict=False) or (G.dt not in (0, None)):
        raise DesignError(f"G must be continuous-time, got dt={G.dt}")
    for M, nm in ((G.A, "A"), (G.B, "B"), (G.C, "C"), (G.D, "D")):
        if not np.all(np.isfinite(M)):
            raise DesignError(f"G.{nm} must be finite")
    return G


def _check_weight(W, n, name, square=True):
    if not isinstance(W, (control.StateSpace, control.TransferFunction)):
        raise DesignError(f"{name} must be a control.StateSpace, got {type(W).__name__}")
    W = control.ss(W)
    if W.noutputs != n or (square and W.ninputs != n) or W.ninputs < 1:
        want = f"{n}x{n}" if square else f"{n}xk (k >= 1 inputs)"
        raise DesignError(f"{name} must be {want}, got {W.noutputs}x{W.ninputs}")
    if W.nstates and np.max(np.linalg.eigvals(W.A).real) >= 0:
        raise DesignError(f"{name} must be stable, poles "
                          f"{np.round(np.linalg.eigvals(W.A), 6).tolist()}")
    return W


def _renamed(sys, inp, out, name):
    n_in, n_out = sys.ninputs, sys.noutputs
    return control.ss(sys.A, sys.B, sys.C, sys.D, name=name,
                      inputs=[f"{inp}[{i}]" for i in range(n_in)],
                      outputs=[f"{out}[{i}]" for i in range(n_out)])


def _vec(prefix, n):
    return [f"{prefix}[{i}]" for i in range(n)]


def mixed_sensitivity_plant(G, W_perf, W_unc, *, uncertainty_channel=True,
                            W_dist=None) -> GeneralizedPlant:
    """Generalized plant of the study: S_o / K S_o with additive uncertainty.

    Parameters
    ----------
    G : control.StateSpace
        Plant, ``ny`` outputs (attitude) by ``nu`` inputs (fins), named signals.
    W_perf : control.StateSpace
        ``ny x ny`` performance weight (``1 / bound_S``), stable.
    W_unc : control.StateSpace
        ``nu x nu`` uncertainty weight (``1 / bound_M``), stable; it needs a
        nonzero feedthrough for H-infinity synthesis (``D12`` full column rank).
    uncertainty_channel : bool, optional
        Add the additive-uncertainty input ``w_unc`` (robust performance, mu);
        ``False`` gives the plain S/KS plant (inputs ``(w, u)``, outputs
        ``(z_perf, z_unc, y)``).
    W_dist : control.StateSpace, optional
        ``nu x nd`` weight of a disturbance ``d`` (``nd`` inputs) added at the plant
        input, ``u_p = u + W_dist d`` (see "Input disturbance" in the module
        docstring). ``None`` (default) leaves the plant as above.

    Returns
    -------
    GeneralizedPlant
    """
    G = _check_plant(G)
    ny, nu = G.noutputs, G.ninputs
    Wp = _check_weight(W_perf, ny, "W_perf")
    Wu = _check_weight(W_unc, nu, "W_unc")
    Wd = None if W_dist is None else _check_weight(W_dist, nu, "W_dist", square=False)
    nd = 0 if Wd is None else Wd.ninputs
    y_names = [f"e_{lab}" for lab in G.output_labels]
    u_names = list(G.input_labels)
    subs = [
        _renamed(G, "up" if nd else "u", "yp", "G"),
        _renamed(Wp, "e", "zp", "W_perf"),
        _renamed(Wu, "u", "zu", "W_unc"),
    ]
    d_in, d_group = [], ()
    if nd:
        subs += [_renamed(Wd, "d", "ud", "W_dist"),
                 control.summing_junction(inputs=["u", "ud"], output="up", dimension=nu,
                                          name="sum_u")]
        d_in = _vec("d", nd)
        d_group = (("d", tuple(f"d[{i}]" for i in range(nd))),)
    u_group = (("u", tuple(u_names)),)
    w_group = (("w", tuple(f"w_{lab}" for lab in G.output_labels)),)
    if uncertainty_channel:
        subs.append(control.summing_junction(inputs=["w", "-yp", "-wu"], output="e",
                                             dimension=ny, name="sum_e"))
        inplist = _vec("wu", ny) + _vec("w", ny) + d_in + _vec("u", nu)
        outlist = _vec("zu", nu) + _vec("zp", ny) + _vec("e", ny)
        groups_in = ((("w_unc", tuple(f"w_unc[{i}]" for i in range(ny))),) + w_group
                     + d_group + u_group)
        groups_out = (("z_unc", tuple(f"z_unc_{lab}" for lab in u_names)),
                      ("z_perf", tuple(f"z_perf_{lab}" for lab in G.output_labels)),
                      ("y", tuple(y_names)))
        blocks = np.array([[ny, nu], [ny + nd, ny]], dtype=int)
        block_names = ("additive_uncertainty", "performance")
        nw, nz = 2 * ny + nd, nu + ny
    else:
        subs.append(control.summing_junction(inputs=["w", "-yp"], output="e",
                                             dimension=ny, name="sum_e"))
        inplist = _vec("w", ny) + d_in + _vec("u", nu)
        outlist = _vec("zp", ny) + _vec("zu", nu) + _vec("e", ny)
        groups_in = w_group + d_group + u_group
        groups_out = (("z_perf", tuple(f"z_perf_{lab}" for lab in G.output_labels)),
                      ("z_unc", tuple(f"z_unc_{lab}" for lab in u_names)),
                      ("y", tuple(y_names)))
        blocks = np.array([[ny + nd, nu + ny]], dtype=int)
        block_names = ("mixed_sensitivity",)
        nw, nz = ny + nd, nu + ny
    return _assemble(subs, inplist, outlist, groups_in, groups_out, nw, nu, nz, ny,
                     blocks, block_names, y_names, u_names)


def input_uncertainty_plant(G, W_in, W_perf, *, diagonal=True) -> GeneralizedPlant:
    """Robust-performance plant with input multiplicative uncertainty.

    ``G_p = G (I + W_in Delta_I)``, performance ``W_perf S_o`` (Skogestad &
    Postlethwaite, 2nd ed., section 8.12, the distillation DK-iteration example)::

        u_p = u + w_unc,  z_unc = W_in u,  e = w - G u_p,
        z_perf = W_perf e,  y = e

    Parameters
    ----------
    G : control.StateSpace
        ``ny x nu`` plant.
    W_in : control.StateSpace
        ``nu x nu`` input uncertainty weight.
    W_perf : control.StateSpace
        ``ny x ny`` performance weight.
    diagonal : bool, optional
        Independent scalar uncertainty per input (``Delta_I`` diagonal: ``nu``
        1x1 blocks), as in the book; otherwise one full ``nu x nu`` block.
    """
    G = _check_plant(G)
    ny, nu = G.noutputs, G.ninputs
    Wi = _check_weight(W_in, nu, "W_in")
    Wp = _check_weight(W_perf, ny, "W_perf")
    y_names = [f"e_{lab}" for lab in G.output_labels]
    u_names = list(G.input_labels)
    subs = [
        _renamed(G, "up", "yp", "G"),
        _renamed(Wi, "u", "zu", "W_in"),
        _renamed(Wp, "e", "zp", "W_perf"),
        control.summing_junction(inputs=["u", "wu"], output="up", dimension=nu,
                                 name="sum_u"),
        control.summing_junction(inputs=["w", "-yp"], output="e", dimension=ny,
                                 name="sum_e"),
    ]
    inplist = _vec("wu", nu) + _vec("w", ny) + _vec("u", nu)
    outlist = _vec("zu", nu) + _vec("zp", ny) + _vec("e", ny)
    groups_in = (("w_unc", tuple(f"w_unc_{lab}" for lab in u_names)),
                 ("w", tuple(f"w_{lab}" for lab in G.output_labels)),
                 ("u", tuple(u_names)))
    groups_out = (("z_unc", tuple(f"z_unc_{lab}" for lab in u_names)),
                  ("z_perf", tuple(f"z_perf_{lab}" for lab in G.output_labels)),
                  ("y", tuple(y_names)))
    if diagonal:
        blocks = np.array([[1, 1]] * nu + [[ny, ny]], dtype=int)
        block_names = tuple(f"input_uncertainty[{i}]" for i in range(nu)) + ("performance",)
    else:
        blocks = np.array([[nu, nu], [ny, ny]], dtype=int)
        block_names = ("input_uncertainty", "performance")
    return _assemble(subs, inplist, outlist, groups_in, groups_out, nu + ny, nu,
                     nu + ny, ny, blocks, block_names, y_names, u_names)


def _assemble(subs, inplist, outlist, groups_in, groups_out, nw, nu, nz, ny, blocks,
              block_names, y_names, u_names):
    inputs = [lab for _, labs in groups_in for lab in labs]
    outputs = [lab for _, labs in groups_out for lab in labs]
    try:
        P = control.interconnect(subs, inplist=inplist, outlist=outlist,
                                 inputs=inputs, outputs=outputs, name="P",
                                 check_unused=True)
    except (ValueError, TypeError) as exc:
        raise DesignError(f"generalized plant interconnection failed: {exc}") from exc
    P = control.ss(P.A, P.B, P.C, P.D, inputs=inputs, outputs=outputs, name="P")
    if P.ninputs != nw + nu or P.noutputs != nz + ny:
        raise DesignError(f"generalized plant must be {nz + ny}x{nw + nu}, got "
                          f"{P.noutputs}x{P.ninputs}")
    return GeneralizedPlant(P, groups_in, groups_out, nw, nu, nz, ny, blocks,
                            block_names, tuple(y_names), tuple(u_names))


def shift_imaginary_axis_poles(G, shift=1e-4, *, tol=1e-9):
    """Move the poles of ``G`` on the imaginary axis into the left half plane.

    S/KS synthesis with the disturbance at the output cannot handle a plant pole
    on the ``j w`` axis (the yaw integrator of the vehicle): the pencil
    ``[A - j w I, B1; C2, D21]`` loses rank there (SB10AD assumption A4). The
    usual remedy is a small shift of that pole. Only the eigenvalues with
    ``|Re| <= tol * max(1, |lambda|)`` move, each by exactly ``-shift`` (ordered
    real Schur form), the others are unchanged.

    Parameters
    ----------
    G : control.StateSpace
    shift : float
        Amount (rad/s, > 0) subtracted from the real part of each such pole.
    tol : float
        Relative tolerance that decides "on the axis".

    Returns
    -------
    control.StateSpace
        Same signals and realisation basis as ``G``.
    """
    G = _check_plant(G)
    if not np.isfinite(shift) or shift <= 0:
        raise DesignError(f"shift must be > 0, got {shift}")
    if G.nstates == 0:
        return G

    def on_axis(re, im):
        return abs(re) <= tol * max(1.0, float(np.hypot(re, im)))

    T, Q, k = scipy.linalg.schur(G.A, output="real", sort=on_axis)
    if k == 0:
        return G
    T = T.copy()
    T[:k, :k] -= shift * np.eye(k)
    A = Q @ T @ Q.T
    return control.ss(A, G.B, G.C, G.D, inputs=G.input_labels, outputs=G.output_labels,
                      states=G.state_labels, name=G.name)
