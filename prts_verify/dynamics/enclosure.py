"""Rigorous enclosures of float centre linearizations (the exactness chain starts here).

The centre linearization of a cell (paper eq. (piecewise affine)) is a statement about exact
numbers: :math:`A^* = \\nabla f(x_e)`, :math:`B^* = g(x_e)`, :math:`c^* = f(x_e) - A^* x_e` at
the exact cell centre :math:`x_e`. The engine works with the float model
:math:`(A, B, c)` evaluated by numpy. Certificates checked exactly against the float model say
nothing about the exact one unless the difference is covered -- and the difference is not small
at large coordinates: :math:`c = f(x_e) - A x_e` cancels catastrophically when
:math:`|A x_e| \\gg |c|`.

A :class:`ModelEnclosure` bounds that difference rigorously. With interval evaluations (outward
rounded, :mod:`prts_verify.dynamics.interval`) of :math:`f, g, \\nabla f` on a point box that
contains :math:`x_e`,

.. math::
    |A^* - A| \\le E_A,\\qquad |B^* - B| \\le E_B,\\qquad
    |f(x_e) - A x_e - c| \\le E_c \\quad\\text{(entrywise)}.

The local form of the row at a vertex :math:`v` avoids the cancellation:

.. math::
    (A^* v + B^* u + c^*) - (A v + B u + c)
      = (A^* - A)(v - x_e) + \\bigl(f(x_e) - A x_e - c\\bigr) + (B^* - B) u,

so for every :math:`u` with :math:`|u| \\le \\bar u` entrywise (:math:`\\bar u` the entrywise
maximum of :math:`|u|` over :math:`P_u`)

.. math::
    \\|(A^* v + B^* u + c^*) - (A v + B u + c)\\|_2 \\le
    \\mu(v) = \\bigl\\| E_A |v - x_e| + E_c + E_B \\bar u \\bigr\\|_2 .

:math:`\\mu(v)` enters every vertex row exactly like the Appendix A term :math:`\\delta(v)`
(added to it): narrowed rows are tightened by :math:`\\|n_i\\|\\mu(v_j)` (so CERTAIN holds for
every model in the enclosure, the exact one included) and expanded rows widened by it (so
ABSENT holds for all of them). A vertex row is affine in the model, and
:math:`|n^\\top d| \\le \\|n\\| \\|d\\|`, which is all the argument needs; ``proofs_check``
verifies the identity above symbolically.

Identified models (Algorithm 2) are data, not approximations of a known truth: they carry no
enclosure, and every guarantee derived from them is relative to the identified numbers.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from prts_verify.dynamics.interval import Interval, evaluate_intervals
from prts_verify.errors import UnsupportedExpressionError
from prts_verify.numeric import readonly, round_up

__all__ = ["ModelEnclosure", "enclose_linearizations", "enclosure_radii"]


@dataclass(frozen=True, eq=False)
class ModelEnclosure:
    """Entrywise error radii of one float centre linearization (module docstring).

    Attributes
    ----------
    E_A : (n, n) array
        :math:`\\ge |\\nabla f(x_e) - A|`.
    E_B : (n, m) array
        :math:`\\ge |g(x_e) - B|`.
    E_c : (n,) array
        :math:`\\ge |f(x_e) - A x_e - c|` (the local-form constant).
    x_c : (n,) array
        The float centre the rows measure :math:`v - x_e` from.
    x_err : (n,) array
        :math:`\\ge |x_e - x_c|` (0 when the exact centre is a float).
    """

    E_A: np.ndarray
    E_B: np.ndarray
    E_c: np.ndarray
    x_c: np.ndarray
    x_err: np.ndarray

    @property
    def is_zero(self) -> bool:
        """Whether the float model is the exact linearization (all radii zero)."""
        return not (np.any(self.E_A) or np.any(self.E_B) or np.any(self.E_c))

    def radius(self, V: object, u_bar: object, *, v_err: object = 0.0) -> np.ndarray:
        """Rigorous :math:`\\mu(v)` at the points ``V`` (..., n) for controls ``|u| <= u_bar``.

        ``v_err`` (broadcasting against ``V``) bounds ``|v_exact - V|`` entrywise for vertices
        whose exact coordinates are not floats."""
        return enclosure_radii(self.E_A, self.E_B, self.E_c, self.x_c, self.x_err, np.asarray(V, dtype=np.float64),
                               np.asarray(v_err, dtype=np.float64), np.asarray(u_bar, dtype=np.float64))

    def __repr__(self) -> str:
        return (f"ModelEnclosure(max E_A={float(np.max(self.E_A, initial=0)):.2e}, "
                f"max E_B={float(np.max(self.E_B, initial=0)):.2e}, max E_c={float(np.max(self.E_c, initial=0)):.2e})")


def enclosure_radii(E_A: np.ndarray, E_B: np.ndarray, E_c: np.ndarray, x_c: np.ndarray, x_err: np.ndarray,
                    V: np.ndarray, v_err: np.ndarray, u_bar: np.ndarray) -> np.ndarray:
    """Vectorized :math:`\\mu(v) = \\| E_A (|v - x_c| + x_{err} + v_{err}) + E_c + E_B \\bar u \\|_2`.

    Leading axes of the model arrays (``E_A`` (..., n, n), ``E_B`` (..., n, m), ``E_c``,
    ``x_c``, ``x_err`` (..., n)) broadcast against those of ``V`` (..., n). Every stage is
    rounded up (:func:`prts_verify.numeric.round_up`): each takes at most ``n + 2`` float
    operations on non-negative numbers.

    Parameters
    ----------
    v_err : (..., n) array
        Bound on the error of the float vertices ``V`` (0 for float-exact vertices).
    u_bar : (m,) array
        Upper bounds of ``|u|`` over ``P_u``, entrywise.
    """
    n = V.shape[-1]
    k = 2 * (n + E_B.shape[-1]) + 4  # operations per entry of s and per norm
    with np.errstate(over="ignore"):
        w = round_up(np.abs(V - x_c)) + x_err + v_err  # |v_exact - x_e| <= |V - x_c| + x_err + v_err
        w = round_up(w)
        s = np.einsum("...kl,...l->...k", E_A, w) + E_c + np.einsum("...kl,l->...k", E_B, u_bar)
        s = round_up(s, terms=k)
        # the 2-norm scaled by the largest entry, so that huge radii do not overflow in s * s
        top = np.max(s, axis=-1, keepdims=True)
        safe = np.where(top > 0, top, 1.0)
        q = round_up(s / safe)  # in [0, 1] (up to rounding, taken upward)
        mu = round_up(top[..., 0] * round_up(np.sqrt(round_up(np.sum(round_up(q * q), axis=-1), terms=k))))
    return np.asarray(mu)


def _boxes(X: np.ndarray, X_err: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    lo = np.where(X_err > 0, np.nextafter(X - X_err, -np.inf), X)
    hi = np.where(X_err > 0, np.nextafter(X + X_err, np.inf), X)
    return lo, hi


def _radius(iv: Interval, val: np.ndarray) -> np.ndarray:
    # |exact - val| <= max(val - lo, hi - val) whenever lo <= exact <= hi; both differences are
    # rounded up by one ulp (the subtraction of two floats is correctly rounded)
    with np.errstate(invalid="ignore", over="ignore"):
        r = np.maximum(np.nextafter(val - iv.lo, np.inf), np.nextafter(iv.hi - val, np.inf))
    return np.where(np.isfinite(r), np.maximum(r, 0.0), np.inf)


def enclose_linearizations(system: Any, X: np.ndarray, A: np.ndarray, B: np.ndarray, c: np.ndarray,
                           X_err: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Radii ``(E_A, E_B, E_c)`` of float linearizations ``A, B, c`` at float centres ``X`` (N, n).

    Parameters
    ----------
    system : ControlAffineSystem
        Its exact expressions ``f_expr``, ``g_expr``, ``jacobian_expr`` are evaluated in
        interval arithmetic on the boxes ``[X - X_err, X + X_err]``.
    X : (N, n) array
    A, B, c : (N, n, n), (N, n, m), (N, n) arrays
        The float models whose errors are bounded (``c`` as used by the rows).
    X_err : (N, n) array, optional
        Bounds on ``|x_e - X|`` (the exact centres); zeros when omitted.

    Returns
    -------
    (E_A, E_B, E_c) or None
        ``None`` when an expression has no interval extension here (the caller then cannot
        claim rigour and must say so).
    """
    X = np.asarray(X, dtype=np.float64)
    N, n = X.shape
    m = B.shape[-1]
    Xe = np.zeros_like(X) if X_err is None else np.asarray(X_err, dtype=np.float64)
    lo, hi = _boxes(X, Xe)
    env = {s: Interval(lo[:, k], hi[:, k]) for k, s in enumerate(system.state)}
    exprs: Sequence[Any] = [*system.f_expr, *system.g_expr, *system.jacobian_expr]
    try:
        ivs = evaluate_intervals(exprs, env)
    except UnsupportedExpressionError:
        return None
    F = ivs[:n]
    G = ivs[n:n + n * m]
    J = ivs[n + n * m:]
    E_A = np.empty((N, n, n))
    E_B = np.empty((N, n, m))
    for i in range(n):
        for j in range(n):
            E_A[:, i, j] = _radius(J[i * n + j], A[:, i, j])
        for j in range(m):
            E_B[:, i, j] = _radius(G[i * m + j], B[:, i, j])
    # f(x_e) - A x_e on the centre box, in interval arithmetic (A is a float point matrix)
    E_c = np.empty((N, n))
    for i in range(n):
        acc = F[i]
        for k in range(n):
            acc = acc + (-(Interval(A[:, i, k], A[:, i, k]) * Interval(lo[:, k], hi[:, k])))
        E_c[:, i] = _radius(acc, c[:, i])
    return readonly(E_A), readonly(E_B), readonly(E_c)


def model_enclosure(E_A: np.ndarray, E_B: np.ndarray, E_c: np.ndarray, x_c: np.ndarray,
                    x_err: np.ndarray | None = None) -> ModelEnclosure:
    """Wrap the radii of one model (read-only views, no copies).

    Parameters
    ----------
    E_A, E_B, E_c : arrays
        Entrywise error bounds of ``A`` (n, n), ``B`` (n, m) and ``c`` (n,).
    x_c : (n,) array
        The centre the model's error bounds refer to.
    x_err : (n,) array, optional
        Bound on the error of ``x_c`` itself (default 0).
    """
    xe = np.zeros_like(np.asarray(x_c, dtype=np.float64)) if x_err is None else x_err
    return ModelEnclosure(readonly(np.asarray(E_A)), readonly(np.asarray(E_B)), readonly(np.asarray(E_c)),
                          readonly(np.asarray(x_c, dtype=np.float64)), readonly(np.asarray(xe, dtype=np.float64)))


__all__ += ["model_enclosure"]
