"""Appendix A: bounds on the difference of two centre linearizations, paper's and tightened.

Notation (docs/specification.md#erratum-6): ``r`` is the *reference* cell (explored, its model is
known), ``s`` the *source* cell (unexplored) whose exit edges are predicted;
:math:`(A_r, B_r, c_r)` and :math:`(A_s, B_s, c_s)` are the centre linearizations
(eq. (piecewise affine)) at the centres :math:`x_r` and :math:`x_s`, and
:math:`d = \\|x_s - x_r\\|`. In the paper's Appendix A, :math:`x_1 = x_r`, :math:`x_2 = x_s`.
All norms are Euclidean, matrix norms are operator 2-norms (Assumption 2).

Paper's bounds (Appendix A, with erratum 3)
-------------------------------------------
.. math::
    \\|A_s - A_r\\| &\\le \\varepsilon_A = L_{df} d, \\qquad
    \\|B_s - B_r\\| \\le \\varepsilon_B = L_g d, \\\\
    \\|c_s - c_r\\| &\\le \\varepsilon_c = 2\\|A_r\\| d + \\tfrac12 L_{df} d^2 + L_{df} d \\|x_s\\|.

Derivation of :math:`\\varepsilon_c`: :math:`f(x_s) - f(x_r) = \\int_0^1 \\nabla f(x_r + t(x_s - x_r))(x_s - x_r)\\,dt`
(eq2) and :math:`\\|\\nabla f(x_r + t(x_s - x_r))\\| \\le L_{df} t d + \\|A_r\\|` (eq1) give
:math:`\\|f(x_s) - f(x_r)\\| \\le d \\int_0^1 (L_{df} t d + \\|A_r\\|)\\,dt = \\|A_r\\| d + \\tfrac12 L_{df} d^2`.
(**Erratum 3**: the paper's integrand after (eq1) reads :math:`\\|x_2 - x_1\\|` in place of
:math:`\\|A_1\\|`; the line after it, used here, is right.) Then
:math:`c_s - c_r = f(x_s) - f(x_r) + A_r(x_r - x_s) + (A_r - A_s) x_s` and the triangle
inequality give :math:`\\varepsilon_c`. The vertex term of Prop. 1 is
:math:`\\|(A_s v + c_s) - (A_r v + c_r)\\| \\le \\varepsilon_A \\|v\\| + \\varepsilon_c`.

Tightened bound (docs/specification.md#erratum-4)
-------------------------------------------------
With :math:`R = f(x_s) - f(x_r) - A_r (x_s - x_r)`, the identity

.. math::  (A_s v + c_s) - (A_r v + c_r) = R + (A_s - A_r)(v - x_s)

(expand :math:`c = f(x_e) - A x_e`) and the Taylor bound
:math:`\\|R\\| = \\|\\int_0^1 (\\nabla f(x_r + t(x_s - x_r)) - A_r)(x_s - x_r)\\,dt\\| \\le \\int_0^1 L_{df} t d^2\\,dt = \\tfrac12 L_{df} d^2`
give the origin-independent

.. math::  \\delta(v) = \\tfrac12 L_{df} d^2 + L_{df} d \\|v - x_s\\|
           \\;\\le\\; \\varepsilon_A \\|v\\| + \\varepsilon_c

(the inequality by :math:`\\|v - x_s\\| \\le \\|v\\| + \\|x_s\\|`), so the tight bound is never
weaker than the paper's. ``proofs_check`` verifies both identities symbolically and every
inequality on random systems with known constants.

Rounding
--------
These numbers are used as rigorous margins: every float returned here is rounded *up*
(:func:`prts_verify.numeric.round_up`: relative :data:`~prts_verify.numeric.BOUND_ROUND_REL`,
absolute :data:`~prts_verify.numeric.BOUND_ROUND_ABS`, one ulp), which covers the rounding of
the few non-negative operations each formula takes; :math:`\\|A_r\\|` is the SVD norm raised
by :data:`~prts_verify.numeric.NORM_ROUND_REL` (never above the rounded-up Frobenius norm).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from prts_verify.errors import DimensionError, NonFiniteError, OptionError
from prts_verify.numeric import NORM_ROUND_REL, nonnegative_constant, readonly, round_up

__all__ = ["BoundKind", "DifferenceBound", "difference_bound", "difference_bounds_batch", "nonlinear_margin",
           "matrix_norm_upper"]


class BoundKind(enum.StrEnum):
    """Which difference bound: the paper's Appendix A (``"paper"``) or the tight one
    (``"tight"``, docs/specification.md#erratum-4)."""

    PAPER = "paper"
    TIGHT = "tight"


def _nonneg(value: object, name: str) -> float:
    return nonnegative_constant(value, name)


def _vector(value: object, name: str, n: int | None = None) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim != 1 or (n is not None and arr.shape != (n,)):
        want = f"({n},)" if n is not None else "(n,)"
        raise DimensionError(f"{name} must have shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise NonFiniteError(f"{name} has non-finite entries")
    return arr


def matrix_norm_upper(M: np.ndarray) -> float:
    """Return a rigorous upper bound on the operator 2-norm of a float matrix.

    The SVD's largest singular value raised by :data:`~prts_verify.numeric.NORM_ROUND_REL`,
    capped by the rounded-up Frobenius norm (which always bounds the 2-norm).

    Parameters
    ----------
    M : (r, c) float array
        The matrix.
    """
    M = np.asarray(M, dtype=np.float64)
    if M.size == 0:
        return 0.0
    sv = float(np.linalg.norm(M, ord=2))
    fro = round_up(float(np.sqrt(np.sum(M * M))), terms=2 * M.size + 2)
    return float(min(round_up(sv * (1.0 + NORM_ROUND_REL)), fro))


@dataclass(frozen=True, eq=False)
class DifferenceBound:
    """Bounds on the difference between the source's and the reference's centre linearizations.

    .. math::  \\|A_s - A_r\\| \\le \\varepsilon_A,\\quad \\|B_s - B_r\\| \\le \\varepsilon_B,\\quad
               \\|c_s - c_r\\| \\le \\varepsilon_c,\\quad
               \\|(A_s v + c_s) - (A_r v + c_r)\\| \\le \\delta(v)

    Attributes
    ----------
    kind : BoundKind
        ``"paper"``: :math:`\\delta(v) = \\varepsilon_A \\|v\\| + \\varepsilon_c`;
        ``"tight"``: :math:`\\delta(v) = \\tfrac12 L_{df} d^2 + L_{df} d \\|v - x_s\\|`.
        (``BoundKind`` is a ``str`` enum, so ``kind == "paper"`` works.)
    eps_A, eps_B, eps_c : float
        The paper's Appendix A values (``eps_c`` stays the paper's for ``"tight"`` too, for
        reporting), rounded up.
    d : float
        :math:`\\|x_s - x_r\\|`.
    x_s, x_r : (n,) arrays
        The centres (read-only).
    L_df, L_g : float
        The constants the bound was built from.
    A_r_norm : float
        The upper bound on :math:`\\|A_r\\|` used in :math:`\\varepsilon_c`.

    Notes
    -----
    Paper: Appendix A, Prop. 1-2 (the right-hand sides
    :math:`\\|n_i\\|(\\varepsilon_A\\|v_j\\| + \\varepsilon_c)` become :math:`\\|n_i\\| \\delta(v_j)`).
    """

    kind: BoundKind
    eps_A: float
    eps_B: float
    eps_c: float
    d: float
    x_s: np.ndarray
    x_r: np.ndarray
    L_df: float
    L_g: float
    A_r_norm: float

    @property
    def n(self) -> int:
        """State dimension."""
        return int(self.x_s.shape[0])

    def delta(self, v: object, *, v_err: float = 0.0) -> np.ndarray:
        """Bound :math:`\\|(A_s v + c_s) - (A_r v + c_r)\\|` at points ``v`` of shape (..., n).

        ``v_err`` bounds the distance from each given (float) point to the exact point it
        stands for (a vertex with a non-float coordinate): both bounds are Lipschitz in ``v``
        with constant ``eps_A`` (paper) or ``L_df d`` (tight), so that much times ``v_err`` is
        added before rounding up.

        Returns
        -------
        ndarray, shape (...)
            Rounded-up bounds (a 0-d array for a single point).

        Raises
        ------
        DimensionError, NonFiniteError
        """
        va = np.asarray(v, dtype=np.float64)
        if va.ndim == 0 or va.shape[-1] != self.n:
            raise DimensionError(f"DifferenceBound.delta: v must have shape (..., {self.n}), got {va.shape}")
        if not np.all(np.isfinite(va)):
            raise NonFiniteError("DifferenceBound.delta: v has non-finite entries")
        if not (math.isfinite(v_err) and v_err >= 0):
            raise NonFiniteError(f"DifferenceBound.delta: v_err must be finite and >= 0, got {v_err!r}")
        if self.kind is BoundKind.PAPER:
            raw = self.eps_A * (np.linalg.norm(va, axis=-1) + v_err) + self.eps_c
        else:
            raw = 0.5 * self.L_df * self.d**2 + self.L_df * self.d * (np.linalg.norm(va - self.x_s, axis=-1) + v_err)
        # the norm takes about 2n operations (n subtractions too, for the tight form): the
        # round-up grows with n beyond the fixed 16 u
        return np.asarray(round_up(raw, terms=3 * self.n + 8))

    def __repr__(self) -> str:
        return (
            f"DifferenceBound(kind={self.kind.value!r}, d={self.d:.6g}, eps_A={self.eps_A:.6g}, "
            f"eps_B={self.eps_B:.6g}, eps_c={self.eps_c:.6g})"
        )


def difference_bound(
    x_r: object,
    x_s: object,
    A_r: object,
    L_df: float,
    L_g: float,
    *,
    bounds: str | BoundKind = "paper",
    center_err: float = 0.0,
    A_r_err: float = 0.0,
) -> DifferenceBound:
    """Compute the Appendix A bounds between the reference's and the source's centre models.

    .. math::  \\varepsilon_A = L_{df} d,\\quad \\varepsilon_B = L_g d,\\quad
               \\varepsilon_c = 2\\|A_r\\| d + \\tfrac12 L_{df} d^2 + L_{df} d \\|x_s\\|,\\quad
               d = \\|x_s - x_r\\|

    Parameters
    ----------
    x_r, x_s : (n,) arrays
        Centres of the reference (explored) and source (unexplored) cells.
    A_r : (n, n) array
        :math:`\\nabla f(x_r)`, the reference's centre Jacobian.
    L_df, L_g : float
        Lipschitz constants of :math:`\\nabla f` and :math:`g` (Assumption 2), >= 0.
    bounds : {"paper", "tight"}
        How :meth:`DifferenceBound.delta` bounds the vertex term (module docstring).
    center_err : float
        Upper bound on how far the given float centres may lie from the exact centres the
        linearizations are taken at (sum of both distances); added to ``d``.
    A_r_err : float
        Upper bound on :math:`\\|A_r^* - A_r\\|_2`, the distance from the given float ``A_r`` to
        the exact Jacobian (e.g. the Frobenius norm of its enclosure radius); added to
        :math:`\\|A_r\\|` in :math:`\\varepsilon_c`.

    Returns
    -------
    DifferenceBound

    Raises
    ------
    DimensionError
        Shapes that do not fit, an unknown ``bounds``.
    NonFiniteError
        NaN/infinite entries, negative constants.

    Notes
    -----
    Paper: Appendix A (erratum 3 on the integrand); docs/specification.md#erratum-4 for ``"tight"``. The bound
    on :math:`\\|c_s - c_r\\|` uses :math:`\\|A_r\\|` of the *given* ``A_r``; when ``A_r`` is the
    float Jacobian its rounding error is NOT covered by the rounding-up margin (it scales with
    :math:`|x|`, not with the bound): pass it as ``A_r_err``.
    """
    try:
        kind = BoundKind(bounds)
    except ValueError as e:
        raise OptionError(f"difference_bound: bounds must be 'paper' or 'tight', got {bounds!r}") from e
    xr = _vector(x_r, "difference_bound: x_r")
    n = xr.shape[0]
    xs = _vector(x_s, "difference_bound: x_s", n)
    A = np.asarray(A_r, dtype=np.float64)
    if A.shape != (n, n):
        raise DimensionError(f"difference_bound: A_r must have shape ({n}, {n}), got {A.shape}")
    if not np.all(np.isfinite(A)):
        raise NonFiniteError("difference_bound: A_r has non-finite entries")
    Ldf = _nonneg(L_df, "difference_bound: L_df")
    Lg = _nonneg(L_g, "difference_bound: L_g")
    cerr = _nonneg(center_err, "difference_bound: center_err")
    aerr = _nonneg(A_r_err, "difference_bound: A_r_err")
    d = float(round_up(float(np.linalg.norm(xs - xr)), terms=3 * n + 2))
    if cerr:
        d = float(round_up(d + cerr))
    A_norm = matrix_norm_upper(A)
    if aerr:
        A_norm = float(round_up(A_norm + aerr))
    xs_norm = float(round_up(float(np.linalg.norm(xs)), terms=2 * n + 2))
    eps_A = round_up(Ldf * d)
    eps_B = round_up(Lg * d)
    eps_c = round_up(2.0 * A_norm * d + 0.5 * Ldf * d * d + Ldf * d * xs_norm)
    return DifferenceBound(
        kind=kind,
        eps_A=float(eps_A),
        eps_B=float(eps_B),
        eps_c=float(eps_c),
        d=d,
        x_s=readonly(xs.copy()),
        x_r=readonly(xr.copy()),
        L_df=Ldf,
        L_g=Lg,
        A_r_norm=A_norm,
    )


def difference_bounds_batch(
    x_r: np.ndarray,
    x_s: np.ndarray,
    A_r_norm: np.ndarray,
    L_df: float,
    L_g: float,
    V: np.ndarray,
    *,
    bounds: str | BoundKind = "tight",
    center_err: np.ndarray | None = None,
    v_err: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`difference_bound` and :meth:`DifferenceBound.delta` for many pairs at once.

    Parameters
    ----------
    x_r, x_s : (P, n) arrays
        Reference and source centres of each pair.
    A_r_norm : (P,) array
        Upper bounds on :math:`\\|A_r\\|_2` (the reference's Jacobian, its enclosure included).
    L_df, L_g : float
    V : (P, M, n) array
        Points (the source's vertices) at which :math:`\\delta` is evaluated.
    bounds : {"paper", "tight"}
    center_err, v_err : (P,) arrays, optional
        As ``center_err`` of :func:`difference_bound` and ``v_err`` of
        :meth:`DifferenceBound.delta`, per pair.

    Returns
    -------
    (eps_B, delta) : (P,) and (P, M) arrays
        The same formulas, rounded up the same way, as the per-pair functions.
    """
    kind = BoundKind(bounds)
    Ldf = _nonneg(L_df, "difference_bounds_batch: L_df")
    Lg = _nonneg(L_g, "difference_bounds_batch: L_g")
    xr = np.asarray(x_r, dtype=np.float64)
    xs = np.asarray(x_s, dtype=np.float64)
    n = xr.shape[-1]
    d = np.asarray(round_up(np.sqrt(np.einsum("pk,pk->p", xs - xr, xs - xr)), terms=3 * n + 2))
    if center_err is not None and np.any(center_err):
        d = np.where(center_err > 0, round_up(d + center_err), d)
    eps_B = np.asarray(round_up(Lg * d))
    ve = np.zeros(xr.shape[0]) if v_err is None else np.asarray(v_err, dtype=np.float64)
    if kind is BoundKind.PAPER:
        eps_A = np.asarray(round_up(Ldf * d))
        xs_norm = np.asarray(round_up(np.sqrt(np.einsum("pk,pk->p", xs, xs)), terms=2 * n + 2))
        eps_c = np.asarray(round_up(2.0 * A_r_norm * d + 0.5 * Ldf * d * d + Ldf * d * xs_norm))
        raw = eps_A[:, None] * (np.linalg.norm(V, axis=-1) + ve[:, None]) + eps_c[:, None]
    else:
        raw = 0.5 * Ldf * (d**2)[:, None] + (Ldf * d)[:, None] * (np.linalg.norm(V - xs[:, None], axis=-1) + ve[:, None])
    return eps_B, np.asarray(round_up(raw, terms=3 * n + 8))


def nonlinear_margin(R: float, L_df: float, L_g: float, u_norm_max: float) -> float:
    """Bound the gap between the true velocity and the centre linearization inside a cell.

    .. math::  \\|f(x) + g(x) u - (\\bar A x + \\bar B u + \\bar c)\\| \\le
               \\rho = \\tfrac12 L_{df} R^2 + L_g R\\, \\|u\\|_{\\max}

    for :math:`\\|x - x_e\\| \\le R` and :math:`\\|u\\| \\le \\|u\\|_{\\max}`.

    Parameters
    ----------
    R : float
        Largest distance from the cell centre to its vertices (>= 0).
    L_df, L_g : float
        Lipschitz constants (>= 0).
    u_norm_max : float
        :math:`\\max_{u \\in P_u} \\|u\\|` (>= 0).

    Returns
    -------
    float
        :math:`\\rho`, rounded up.

    Notes
    -----
    docs/specification.md#soundness-levels (``nonlinear``). Derivation: the residual is
    :math:`[f(x) - f(x_e) - \\nabla f(x_e)(x - x_e)] + [g(x) - g(x_e)] u`; the first term is the
    Taylor remainder :math:`\\le \\tfrac12 L_{df}\\|x - x_e\\|^2` (as for :math:`R` in erratum 4),
    the second :math:`\\le L_g \\|x - x_e\\| \\|u\\|` (Assumption 2).
    """
    R_ = _nonneg(R, "nonlinear_margin: R")
    Ldf = _nonneg(L_df, "nonlinear_margin: L_df")
    Lg = _nonneg(L_g, "nonlinear_margin: L_g")
    um = _nonneg(u_norm_max, "nonlinear_margin: u_norm_max")
    return float(round_up(0.5 * Ldf * R_ * R_ + Lg * R_ * um))
