"""Set-membership error bounds of identified models (Algorithm 2 with a guarantee).

An identified model :math:`(\\hat A, \\hat B, \\hat c)` is a fit to data. What the reach
conditions need is the exact centre linearization :math:`A^* = \\nabla f(x_e)`,
:math:`B^* = g(x_e)`, :math:`c^*_{loc} = f(x_e)` of the cell (docs/reach.md, "Identified
models"). This module bounds the difference from the data alone and returns it as a
:class:`~prts_verify.dynamics.enclosure.ModelEnclosure`, the same object that carries the float
error of a true linearization, so the rows pick it up unchanged: CERTAIN then holds for every
model consistent with the data, the exact linearization included.

**The residual of a sample.** With :math:`r_k = \\|x_k - x_e\\|_2`, a measured velocity
:math:`\\dot x_k = f(x_k) + g(x_k) u_k + \\eta_k` (:math:`\\|\\eta_k\\|_2 \\le \\varepsilon_k`)
satisfies

.. math::
    \\dot x_k = c^*_{loc} + A^* (x_k - x_e) + B^* u_k + w_k,\\qquad
    \\|w_k\\|_2 \\le \\rho_k = \\varepsilon_k + \\tfrac12 L_{df} r_k^2 + L_g r_k \\|u_k\\|_2,

because :math:`f(x_k) - f(x_e) - A^*(x_k - x_e)` is a Taylor remainder of a function whose
Jacobian is :math:`L_{df}`-Lipschitz (operator 2-norm) and :math:`(g(x_k) - g(x_e)) u_k` is
bounded by :math:`L_g r_k \\|u_k\\|` (:math:`g` is :math:`L_g`-Lipschitz in the operator 2-norm).
Each component obeys :math:`|w_{k,i}| \\le \\rho_k`. ``proofs_check`` checks the identity.

**The parameter error.** Stack :math:`z_k = [x_k - x_e;\\ u_k;\\ 1;\\ (x_k - x_e) \\otimes u_k]`
(the bilinear columns when the fit used them, whose true coefficient is taken to be 0: the
:math:`\\rho_k` above already covers the whole :math:`g` term; or :math:`Dg(x_e)` when a bound
:math:`L_{dg}` of the second derivative of ``g`` is stated, and then the ``g`` term of
:math:`\\rho_k` is the second-order :math:`\\tfrac12 L_{dg} r_k^2 \\|u_k\\|`) into :math:`Z` (N, p), and the
true coefficients into :math:`\\Theta^*` (p, n). Then :math:`Y = Z \\Theta^* + W`. For *any*
candidate :math:`\\hat\\Theta` (the model's numbers, however they were fitted: least squares,
ridge, an anchor) the error :math:`\\Delta = \\Theta^* - \\hat\\Theta` satisfies exactly
:math:`Z \\Theta^* = Y - W`,
that is :math:`Z \\Delta = (Y - Z\\hat\\Theta) - W`. With any float matrix :math:`P \\approx Z^+` (the
SVD pseudo-inverse, whose defect grows with the condition number of :math:`Z`, not with its
square as the normal equations' would) and :math:`F = I - P Z`,
:math:`\\Delta = P (Y - Z\\hat\\Theta) - P W + F \\Delta`, so entrywise

.. math::
    |\\Delta| \\le b + |F|\\,|\\Delta|,\\qquad
    b = |P (Y - Z\\hat\\Theta)| + |P|\\, \\rho\\, 1^\\top ,

and when :math:`\\varphi = \\| |F| \\|_\\infty < 1`, column by column
:math:`\\|\\Delta_{:,i}\\|_\\infty \\le \\|b_{:,i}\\|_\\infty / (1 - \\varphi)` and
:math:`|\\Delta_{:,i}| \\le b_{:,i} + |F| 1 \\|b_{:,i}\\|_\\infty / (1 - \\varphi)`. The first term
of ``b`` is how far the model is from the plain least-squares fit of its data (zero up to
rounding for a least-squares model; the bias of a ridge or an anchor otherwise, measured, not
assumed); the second is the familiar :math:`|Z^+| \\rho`. Every float step is bounded
with Higham's :math:`\\gamma_k` and rounded outward, the regressor's own rounding
(:math:`x_k - x_e` in floats) included, and the columns are scaled by powers of two, which is
exact. A rank-deficient regressor, or :math:`\\varphi \\ge 1`, gives no bound (``None``): the
data do not determine the model, and nothing is claimed.

The constant the rows use is :math:`\\hat c`, with :math:`\\hat c_{loc} = \\hat A x_e + \\hat c`;
its rounding is added to :math:`E_c`, so the enclosure's local-form identity
(:mod:`prts_verify.dynamics.enclosure`) holds as written.
"""

from __future__ import annotations

import math

import numpy as np

from prts_verify.dynamics.enclosure import ModelEnclosure, model_enclosure
from prts_verify.errors import DimensionError, NonFiniteError
from prts_verify.numeric import SYSID_RANK_TOL, UNIT_ROUNDOFF, gamma_bound, round_up

__all__ = ["DataBound", "identification_enclosure", "sample_residual_bounds", "velocity_error_lower_bound"]


def sample_residual_bounds(X: np.ndarray, U: np.ndarray, center: np.ndarray, L_df: float, L_g: float,
                           velocity_error: np.ndarray | float, L_dg: float | None = None) -> np.ndarray:
    """:math:`\\rho_k = \\varepsilon_k + L_{df} r_k^2 / 2 + L_g r_k \\|u_k\\|` for every sample, rounded up.

    With ``L_dg`` (a bound of the second derivative of ``g``, module docstring) the ``g`` term is
    :math:`L_{dg} r_k^2 \\|u_k\\| / 2` instead: the bilinear columns then carry
    :math:`Dg(x_e)` and only the second-order remainder is left.

    Parameters
    ----------
    X, U : (N, n), (N, m) arrays
        Sample states and applied inputs.
    center : (n,) array
        The identification centre :math:`x_e`.
    L_df, L_g : float
        Lipschitz constants of :math:`\\partial f` and :math:`g` (operator 2-norms).
    velocity_error : float or (N,) array
        :math:`\\varepsilon_k \\ge \\|\\eta_k\\|_2`, the measurement error of each velocity.
    """
    dX = X - center
    # ||x_k - x_e|| of the exact difference: |fl(a - b) - (a - b)| <= u |fl(a - b)| per entry
    r = round_up(np.sqrt(round_up(np.sum(round_up(np.abs(dX) * (1.0 + 2 * UNIT_ROUNDOFF)) ** 2, axis=1))))
    un = round_up(np.sqrt(round_up(np.sum(U * U, axis=1))))
    eps = np.broadcast_to(np.asarray(velocity_error, dtype=np.float64), r.shape)
    r2 = round_up(r * r)
    g_term = round_up(L_g * round_up(r * un)) if L_dg is None else round_up(0.5 * L_dg * round_up(r2 * un))
    return np.asarray(round_up(eps + round_up(0.5 * L_df * r2) + g_term, terms=8))


class DataBound:
    """What :func:`identification_enclosure` found, for the log: the bound or why there is none.

    Attributes
    ----------
    enclosure : ModelEnclosure or None
    reason : str
        Empty when ``enclosure`` is set; otherwise why the data bound nothing.
    contraction : float
        :math:`\\varphi`, the float inverse's defect (``inf`` when rank-deficient).
    fit_gap : float
        Largest entry of :math:`|P (Y - Z\\hat\\Theta)|` before scaling back: how far the
        model's numbers are from the plain least-squares fit of the data (a ridge's or an
        anchor's bias shows here).
    residual_max : float
        The largest :math:`\\rho_k`.
    fit : (A, B, c)
        The numbers the enclosure is about: the given model, or the estimator's own.
    """

    __slots__ = ("contraction", "enclosure", "fit", "fit_gap", "reason", "residual_max")

    def __init__(self, enclosure: ModelEnclosure | None, reason: str, contraction: float, fit_gap: float,
                 residual_max: float, fit: tuple[np.ndarray, np.ndarray, np.ndarray]) -> None:
        self.enclosure = enclosure
        self.reason = reason
        self.contraction = contraction
        self.fit_gap = fit_gap
        self.residual_max = residual_max
        self.fit = fit  # (A, B, c): the numbers the enclosure is about

    def summary(self) -> dict:
        """JSON-ready: the largest radii, or the reason there are none."""
        e = self.enclosure
        out: dict = {"contraction": self.contraction, "residual_max": self.residual_max}
        if e is None:
            out["reason"] = self.reason
        else:
            out.update(E_A=float(np.max(e.E_A)), E_B=float(np.max(e.E_B)), E_c=float(np.max(e.E_c)))
        return out

    def __repr__(self) -> str:
        if self.enclosure is None:
            return f"DataBound(none: {self.reason})"
        return f"DataBound({self.enclosure!r}, contraction={self.contraction:.2e})"


def _pow2_scale(Z: np.ndarray) -> np.ndarray:
    top = np.max(np.abs(Z), axis=0)
    return np.exp2(np.ceil(np.log2(np.where(top > 0, top, 1.0))))


def identification_enclosure(
    X: object,
    U: object,
    Xdot: object,
    center: object,
    A: object = None,
    B: object = None,
    c: object = None,
    *,
    L_df: float,
    L_g: float,
    velocity_error: object = 0.0,
    bilinear: bool = True,
    L_dg: float | None = None,
    estimator: str = "ls",
) -> DataBound:
    """Rigorous entrywise bounds :math:`|A^* - \\hat A|, |B^* - \\hat B|, |f(x_e) - \\hat A x_e - \\hat c|` (module docstring).

    Parameters
    ----------
    X, U, Xdot : (N, n), (N, m), (N, n) arrays
        The identification's samples: states, applied inputs, measured velocities.
    center : (n,) array
        :math:`x_e`, a float (the enclosure's ``x_err`` is 0).
    A, B, c : arrays, optional
        The model whose error is bounded (any numbers: the bound is a posteriori). Omitted: the
        estimator's own numbers :math:`P Y` are the model (``DataBound.fit``).
    L_df, L_g : float
        Stated Lipschitz constants (>= 0).
    velocity_error : float or (N,) array
        :math:`\\varepsilon_k \\ge \\|\\eta_k\\|_2` per sample (>= 0, finite).
    bilinear : bool
        Use the bilinear columns in the bounding regressor (the fit's choice; either is valid).
    L_dg : float, optional
        :math:`\\ge \\sup \\|D^2 g\\|` in the sense of
        :func:`prts_verify.dynamics.lipschitz.rigorous_second_g_bound`; used only with ``bilinear``
        (the true bilinear coefficient is then :math:`Dg(x_e)`, and the ``g`` residual is of second order).
    estimator : {"ls", "minimax"}
        The left inverse ``P``. ``"ls"``: the SVD pseudo-inverse (least squares). ``"minimax"``:
        each row minimizes its own bound :math:`\\sum_k \\rho_k |p_k|` subject to
        :math:`Z^\\top p = e_j` (one block linear program, HiGHS): the best linear estimate for
        the worst residual the Lipschitz constants allow, which leans on the samples near the
        centre, where :math:`\\rho_k` is small (1.5x-3.5x tighter than least squares on the
        paper's cells). The LP's accuracy does not matter for rigour: its defect enters ``F``.
        Falls back to ``"ls"`` when the LP fails.

    Returns
    -------
    DataBound
        ``enclosure`` ``None`` (with the reason) when the data determine nothing.
    """
    Xa, Ua, Ya = (np.asarray(v, dtype=np.float64) for v in (X, U, Xdot))
    xc = np.asarray(center, dtype=np.float64).reshape(-1)
    if estimator not in ("ls", "minimax"):
        raise DimensionError(f"identification_enclosure: estimator must be 'ls' or 'minimax', got {estimator!r}")
    refit = A is None and B is None and c is None
    if Xa.ndim == 2 and Ua.ndim == 2 and refit:
        A, B, c = np.zeros((Xa.shape[1], Xa.shape[1])), np.zeros((Xa.shape[1], Ua.shape[1])), np.zeros(Xa.shape[1])
    Am, Bm, cm = (np.asarray(v, dtype=np.float64) for v in (A, B, c))
    if Xa.ndim != 2 or Ua.ndim != 2 or Ya.shape != Xa.shape or Ua.shape[0] != Xa.shape[0]:
        raise DimensionError(f"identification_enclosure: X, U, Xdot must be (N, n), (N, m), (N, n); "
                             f"got {Xa.shape}, {Ua.shape}, {Ya.shape}")
    N, n = Xa.shape
    m = Ua.shape[1]
    if xc.shape != (n,) or Am.shape != (n, n) or Bm.shape != (n, m) or cm.shape != (n,):
        raise DimensionError(f"identification_enclosure: centre {xc.shape}, A {Am.shape}, B {Bm.shape}, c {cm.shape} "
                             f"do not match n = {n}, m = {m}")
    eps = np.asarray(velocity_error, dtype=np.float64)
    for name, arr in (("X", Xa), ("U", Ua), ("Xdot", Ya), ("center", xc), ("A", Am), ("B", Bm), ("c", cm),
                      ("velocity_error", eps)):
        if not np.all(np.isfinite(arr)):
            raise NonFiniteError(f"identification_enclosure: {name} has non-finite entries")
    if np.any(eps < 0) or not (math.isfinite(L_df) and L_df >= 0 and math.isfinite(L_g) and L_g >= 0):
        raise DimensionError("identification_enclosure: L_df, L_g and velocity_error must be >= 0")
    if L_dg is not None and not (math.isfinite(L_dg) and L_dg >= 0):
        raise DimensionError(f"identification_enclosure: L_dg must be a finite number >= 0, got {L_dg!r}")
    rho = sample_residual_bounds(Xa, Ua, xc, float(L_df), float(L_g), eps, L_dg if bilinear else None)
    rmax = float(np.max(rho)) if rho.size else 0.0
    dX = Xa - xc
    cols = [dX, Ua, np.ones((N, 1))]
    if bilinear:
        cols.append((dX[:, :, None] * Ua[:, None, :]).reshape(N, -1))
    Z = np.hstack(cols)
    p = Z.shape[1]
    if N < p:
        return DataBound(None, f"{N} samples cannot bound {p} parameters", math.inf, math.inf, rmax, (Am, Bm, cm))
    s = _pow2_scale(Z)
    Zs = Z / s  # exact: powers of two
    # |Z_exact - Z| per entry: one rounding in x - x_e, two in (x - x_e) u (scaled exactly)
    EZ = 4.0 * UNIT_ROUNDOFF * np.abs(Zs)
    # P ~ Zs^+ by the SVD (never the normal equations: their condition number is the square)
    sv = np.linalg.svd(Zs, compute_uv=False)
    if not (np.isfinite(sv[0]) and sv[-1] > SYSID_RANK_TOL * sv[0]):
        return DataBound(None, "the regressor is rank-deficient (the data do not excite every parameter)",
                         math.inf, math.inf, rmax, (Am, Bm, cm))
    P = _minimax_rows(Zs, rho) if estimator == "minimax" else None
    if P is None:
        P = np.linalg.pinv(Zs)
    if refit:
        # the estimator's own numbers: theta = P Y in the scaled columns
        th = (P @ Ya) / s[:, None]
        Am, Bm = th[:n].T.copy(), th[n:n + m].T.copy()
        cm = th[n + m] - Am @ xc
    aZ = np.abs(Zs)
    aP = np.abs(P)
    # the model as coefficients of z: the constant row is c_loc = A x_e + c (rounding added to E_c)
    c_loc = Am @ xc + cm
    theta = np.zeros((p, n))
    theta[:n] = Am.T
    theta[n:n + m] = Bm.T
    theta[n + m] = c_loc
    if bilinear:
        # the discarded bilinear coefficients: any value is valid; the least-squares one keeps b small
        rest = Ya - Z[:, :n + m + 1] @ theta[:n + m + 1]
        theta[n + m + 1:] = np.linalg.lstsq(Z[:, n + m + 1:], rest, rcond=None)[0]
    ths = theta * s[:, None]  # coefficients of the scaled columns (exact)
    aT = np.abs(ths)
    # R = Y - Zs ths, with its float error
    R = Ya - Zs @ ths
    ER = round_up(gamma_bound(p + 1) * (np.abs(Ya) + aZ @ aT), terms=p + 2)
    # Zs Delta = R - W' exactly (W' = W + the regressor's rounding), so Delta = P (R - W') + (I - P Zs) Delta
    b1 = round_up(np.abs(P @ R) + gamma_bound(N) * (aP @ np.abs(R)) + aP @ ER, terms=2 * N + 2)
    # the regressor's rounding: Z_exact Theta* = Zs ths* + (Z_exact - Zs) ths*, |ths*| <= |ths| + |Delta|
    b = round_up(b1 + aP @ (rho[:, None] + EZ @ aT), terms=2 * N + p + 2)
    F = round_up(np.abs(np.eye(p) - P @ Zs) + gamma_bound(N + 1) * (np.eye(p) + aP @ aZ) + aP @ EZ, terms=2 * N + 4)
    phi = float(round_up(np.max(np.sum(F, axis=1)), terms=p + 1))
    if not phi < 1.0:
        return DataBound(None, f"the regressor is too ill-conditioned to bound (inverse defect {phi:.2g} >= 1)",
                         phi, float(np.max(b1)), rmax, (Am, Bm, cm))
    bmax = np.max(b, axis=0)  # (n,) per state component
    tail = round_up(bmax / (1.0 - phi) * (1.0 + 2 * UNIT_ROUNDOFF))
    Ds = round_up(b + np.sum(F, axis=1)[:, None] * tail[None, :], terms=p + 3)  # (p, n) scaled
    D = round_up(Ds / s[:, None])
    E_A = D[:n].T
    E_B = D[n:n + m].T
    # c_loc above was computed in floats: |fl(A x_e + c) - (A x_e + c)| <= gamma_{n+1} (|A||x_e| + |c|)
    c_round = round_up(gamma_bound(n + 1) * (np.abs(Am) @ np.abs(xc) + np.abs(cm)))
    E_c = round_up(D[n + m] + c_round)
    if not (np.all(np.isfinite(E_A)) and np.all(np.isfinite(E_B)) and np.all(np.isfinite(E_c))):
        return DataBound(None, "the bound overflowed", phi, float(np.max(b1)), rmax, (Am, Bm, cm))
    enc = model_enclosure(E_A, E_B, E_c, xc)
    return DataBound(enc, "", phi, float(np.max(b1)), rmax, (Am, Bm, cm))


def _minimax_rows(Zs: np.ndarray, rho: np.ndarray) -> np.ndarray | None:
    """Rows ``p_j`` minimizing :math:`\\sum_k \\rho_k |p_{jk}|` with :math:`Z_s^\\top p_j = e_j`, or None.

    One LP for all rows (they share nothing: a block-diagonal equality system), ``p = a - b``
    with ``a, b >= 0``. Where :math:`\\rho_k = 0` (an exact affine world) every left inverse
    costs nothing; a small uniform cost keeps the solution bounded."""
    from scipy import sparse
    from scipy.optimize import linprog

    N, p = Zs.shape
    w = rho + 1e-9 * (float(np.max(rho)) + 1e-12)
    block = sparse.hstack([sparse.csr_matrix(Zs.T), -sparse.csr_matrix(Zs.T)])
    A_eq = sparse.block_diag([block] * p, format="csr")
    res = linprog(np.tile(np.r_[w, w], p), A_eq=A_eq, b_eq=np.eye(p).reshape(-1), bounds=(0, None), method="highs")
    if res.status != 0 or res.x is None or not np.all(np.isfinite(res.x)):
        return None
    x = res.x.reshape(p, 2 * N)
    return x[:, :N] - x[:, N:]


def velocity_error_lower_bound(X: np.ndarray, U: np.ndarray, Xdot: np.ndarray, center: np.ndarray, *,
                               L_df: float, L_g: float) -> float:
    r"""The smallest measurement error ``eps`` the samples are consistent with (a measured lower bound).

    If every velocity were within ``eps`` of :math:`f + g u` and ``L_df``, ``L_g`` held, some
    :math:`(A^*, B^*, c^*)` would leave every residual component within
    :math:`\varepsilon + \tfrac12 L_{df} r_k^2 + L_g r_k \|u_k\|` (the residual of a sample,
    module docstring; a 2-norm bound bounds every component). So

    .. math:: \varepsilon \ge \max_i \min_{\theta} \max_k \bigl(|\dot x_{k,i} - z_k^\top \theta|
              - \tfrac12 L_{df} r_k^2 - L_g r_k \|u_k\|\bigr),

    one small LP per state component (a Chebyshev fit with the Lipschitz allowance as offsets).
    A stated velocity error below this number is refuted by the data: no affine model within the
    stated constants explains them. Float LP answers, so a diagnostic (like a sampled Lipschitz
    constant), never a certificate; a failed LP gives 0 (nothing refuted).

    Parameters
    ----------
    X, U, Xdot : (N, n), (N, m), (N, n) arrays
        Sample states, applied inputs and measured velocities.
    center : (n,) array
        The centre :math:`x_e` of the regressor ``z_k = [x_k - x_e; u_k; 1]``.
    L_df, L_g : float
        The Lipschitz constants the data are judged with.
    """
    from scipy.optimize import linprog

    X, U, Y = (np.asarray(a, dtype=np.float64) for a in (X, U, Xdot))
    c0 = np.asarray(center, dtype=np.float64)
    if X.ndim != 2 or U.ndim != 2 or Y.shape != X.shape or U.shape[0] != X.shape[0] or c0.shape != (X.shape[1],):
        raise DimensionError(f"velocity_error_lower_bound: need X (N, n), U (N, m), Xdot (N, n), center (n,); got "
                             f"{X.shape}, {U.shape}, {Y.shape}, {c0.shape}")
    if not (np.all(np.isfinite(X)) and np.all(np.isfinite(U)) and np.all(np.isfinite(Y))):
        raise NonFiniteError("velocity_error_lower_bound: non-finite samples")
    N = X.shape[0]
    if N == 0:
        return 0.0
    dX = X - c0
    r = np.linalg.norm(dX, axis=1)
    allow = 0.5 * float(L_df) * r * r + float(L_g) * r * np.linalg.norm(U, axis=1)
    Z = np.hstack([dX, U, np.ones((N, 1))])
    scale = np.maximum(np.abs(Z).max(axis=0), 1e-300)  # column scaling: the LP's conditioning only
    Zs = Z / scale
    p = Zs.shape[1]
    best = 0.0
    for i in range(Y.shape[1]):
        # variables (theta, t): minimize t s.t. +-(y_k - z_k theta) - t <= allow_k
        A_ub = np.vstack([np.hstack([-Zs, -np.ones((N, 1))]), np.hstack([Zs, -np.ones((N, 1))])])
        b_ub = np.concatenate([allow - Y[:, i], allow + Y[:, i]])
        c = np.zeros(p + 1)
        c[-1] = 1.0
        res = linprog(c, A_ub=A_ub, b_ub=b_ub, bounds=[(None, None)] * (p + 1), method="highs")
        if res.status == 0 and res.x is not None and math.isfinite(float(res.x[-1])):
            best = max(best, float(res.x[-1]))
    return best
