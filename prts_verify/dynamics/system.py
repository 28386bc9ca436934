"""Control-affine systems :math:`\\dot x = f(x) + g(x) u` given by sympy expressions.

Paper: eq. (dynamical system), Assumption 2 (Lipschitz continuity of :math:`\\nabla_x f` and
:math:`g`), eq. (piecewise affine) (the centre linearization of one cell).

A :class:`ControlAffineSystem` is a stateless, immutable value: exact symbolic expressions
(``f_expr``, ``g_expr``, the exact Jacobian ``jacobian_expr`` and, lazily, the second
derivatives used by :mod:`prts_verify.dynamics.lipschitz`) plus vectorized numpy evaluators
compiled once with :func:`sympy.lambdify`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import cached_property
from typing import Any

import numpy as np
import sympy as sp

from prts_verify.dynamics.affine import AffineModel
from prts_verify.errors import DimensionError, NonFiniteError

__all__ = ["ControlAffineSystem"]

_FROZEN = (
    "state",
    "control",
    "f_expr",
    "g_expr",
    "jacobian_expr",
    "name",
    "_f_num",
    "_g_num",
    "_jac_num",
)


def _as_symbols(values: object, what: str) -> tuple[sp.Symbol, ...]:
    if isinstance(values, (str, bytes)) or not isinstance(values, Sequence):
        raise DimensionError(f"ControlAffineSystem: {what} must be a sequence of sympy Symbols, got {values!r}")
    out = tuple(values)
    if not out:
        raise DimensionError(f"ControlAffineSystem: {what} must contain at least one symbol")
    for s in out:
        if not isinstance(s, sp.Symbol):
            raise DimensionError(
                f"ControlAffineSystem: {what} must contain sympy Symbols, got {type(s).__name__} ({s!r})"
            )
    if len(set(out)) != len(out):
        raise DimensionError(f"ControlAffineSystem: {what} has repeated symbols {out}")
    return out


def _as_expr(value: object, where: str) -> sp.Expr:
    try:
        expr = sp.sympify(value, strict=True)
    except (sp.SympifyError, TypeError) as e:
        raise DimensionError(f"ControlAffineSystem: {where} is not a sympy expression: {value!r}") from e
    if not isinstance(expr, sp.Expr):
        raise DimensionError(f"ControlAffineSystem: {where} must be a scalar sympy expression, got {expr!r}")
    return expr


def _compile(exprs: Sequence[sp.Expr], symbols: Sequence[sp.Symbol]) -> Callable[[np.ndarray], np.ndarray]:
    """Compile scalar expressions into ``x (..., n) -> (..., len(exprs))``.

    ``lambdify`` returns plain Python numbers for constant entries, so every entry is
    broadcast to the batch shape before stacking.
    """
    raw = sp.lambdify(tuple(symbols), list(exprs), modules=["scipy", "numpy"], cse=True)
    k = len(exprs)

    def evaluate(x: np.ndarray) -> np.ndarray:
        batch = x.shape[:-1]
        if k == 0:
            return np.zeros((*batch, 0))
        with np.errstate(all="ignore"):
            vals = raw(*np.moveaxis(x, -1, 0))
        return np.stack([np.broadcast_to(np.asarray(v, dtype=np.float64), batch) for v in vals], axis=-1)

    return evaluate


class ControlAffineSystem:
    """Immutable control-affine system :math:`\\dot x = f(x) + g(x) u`.

    .. math::  \\dot x = f(x) + g(x) u,\\qquad f: \\mathbb R^n \\to \\mathbb R^n,\\quad
               g: \\mathbb R^n \\to \\mathbb R^{n\\times m}

    Parameters
    ----------
    state : sequence of sympy.Symbol
        The state symbols :math:`x_1, \\dots, x_n` (distinct).
    control : sequence of sympy.Symbol
        The control symbols :math:`u_1, \\dots, u_m` (distinct, disjoint from ``state``). They
        must not occur in ``f`` or ``g`` (the system is control-affine by construction).
    f : sequence of n sympy expressions
        The drift :math:`f(x)`.
    g : n x m nested sequence of sympy expressions
        The input matrix :math:`g(x)`.
    name : str, optional

    Attributes
    ----------
    n, m : int
    state, control : tuple of sympy.Symbol
    f_expr : sympy.ImmutableMatrix, shape (n, 1)
    g_expr : sympy.ImmutableMatrix, shape (n, m)
    jacobian_expr : sympy.ImmutableMatrix, shape (n, n)
        The exact Jacobian :math:`\\nabla_x f`, entry ``(i, j)`` is :math:`\\partial f_i/\\partial x_j`.

    Raises
    ------
    DimensionError
        Wrong shapes, non-symbols, repeated or overlapping symbols, or expressions that depend
        on symbols other than the declared state (including the controls).

    Notes
    -----
    Paper: eq. (dynamical system). The numeric methods are vectorized: a point is an array
    whose last axis has length n, leading axes are a batch. Every numeric result is checked
    for finiteness (:class:`~prts_verify.errors.NonFiniteError` names the entry and the point).
    """

    def __init__(
        self,
        state: Sequence[sp.Symbol],
        control: Sequence[sp.Symbol],
        f: Sequence[Any],
        g: Sequence[Sequence[Any]],
        *,
        name: str = "",
    ) -> None:
        xs = _as_symbols(state, "state")
        us = _as_symbols(control, "control")
        overlap = set(xs) & set(us)
        if overlap:
            raise DimensionError(f"ControlAffineSystem: symbols {sorted(map(str, overlap))} are both state and control")
        n, m = len(xs), len(us)
        if isinstance(f, (str, bytes)) or not isinstance(f, (Sequence, sp.MatrixBase)):
            raise DimensionError(f"ControlAffineSystem: f must be a sequence of {n} expressions, got {f!r}")
        f_list = list(f)
        if len(f_list) != n:
            raise DimensionError(f"ControlAffineSystem: f must have {n} entries (one per state), got {len(f_list)}")
        f_exprs = [_as_expr(e, f"f[{i}]") for i, e in enumerate(f_list)]
        if isinstance(g, sp.MatrixBase):
            if g.shape != (n, m):
                raise DimensionError(f"ControlAffineSystem: g must be {n} x {m}, got {g.shape[0]} x {g.shape[1]}")
            g_rows = [list(g.row(i)) for i in range(n)]
        else:
            if isinstance(g, (str, bytes)) or not isinstance(g, Sequence) or len(g) != n:
                raise DimensionError(f"ControlAffineSystem: g must have {n} rows, got {g!r}")
            g_rows = []
            for i, row in enumerate(g):
                if isinstance(row, (str, bytes)) or not isinstance(row, Sequence) or len(row) != m:
                    raise DimensionError(
                        f"ControlAffineSystem: g row {i} must have {m} entries (one per control), got {row!r}"
                    )
                g_rows.append(list(row))
        g_exprs = [[_as_expr(e, f"g[{i}][{j}]") for j, e in enumerate(row)] for i, row in enumerate(g_rows)]
        allowed = set(xs)
        for where, expr in [(f"f[{i}]", e) for i, e in enumerate(f_exprs)] + [
            (f"g[{i}][{j}]", e) for i, row in enumerate(g_exprs) for j, e in enumerate(row)
        ]:
            extra = expr.free_symbols - allowed
            if extra:
                names = sorted(map(str, extra))
                hint = " (controls may not appear in f or g)" if extra & set(us) else ""
                raise DimensionError(
                    f"ControlAffineSystem: {where} = {expr} depends on undeclared symbols {names}; "
                    f"declared state: {[str(s) for s in xs]}{hint}"
                )
        f_mat = sp.ImmutableMatrix(n, 1, f_exprs)
        g_mat = sp.ImmutableMatrix(n, m, [e for row in g_exprs for e in row])
        jac = sp.ImmutableMatrix(f_mat.jacobian(sp.Matrix(xs)))
        set_ = object.__setattr__
        set_(self, "state", xs)
        set_(self, "control", us)
        set_(self, "f_expr", f_mat)
        set_(self, "g_expr", g_mat)
        set_(self, "jacobian_expr", jac)
        set_(self, "name", str(name))
        set_(self, "_f_num", _compile(list(f_mat), xs))
        set_(self, "_g_num", _compile(list(g_mat), xs))
        set_(self, "_jac_num", _compile(list(jac), xs))
        # One compiled expression for f(x) + g(x) u (with common subexpressions shared): the
        # right-hand side an integrator calls thousands of times per second.
        vel = [f_mat[i] + sum((g_mat[i, j] * us[j] for j in range(m)), sp.Integer(0)) for i in range(n)]
        set_(self, "_vel_raw", sp.lambdify((*xs, *us), vel, modules=["numpy"], cse=True))

    # -- immutability -------------------------------------------------------------------
    def __setattr__(self, key: str, value: object) -> None:
        raise AttributeError(f"ControlAffineSystem is immutable; cannot set {key!r}")

    def __delattr__(self, key: str) -> None:
        raise AttributeError(f"ControlAffineSystem is immutable; cannot delete {key!r}")

    # -- constructors -------------------------------------------------------------------
    @classmethod
    def from_problem(cls, problem: Any) -> ControlAffineSystem:
        """Build the system of a loaded problem (duck-typed).

        Parameters
        ----------
        problem : object
            Anything with ``state_symbols``, ``control_symbols``, ``f_exprs``, ``g_exprs``
            and ``name`` attributes (the problem-file loader's result).
        """
        missing = [
            a for a in ("state_symbols", "control_symbols", "f_exprs", "g_exprs") if not hasattr(problem, a)
        ]
        if missing:
            raise DimensionError(
                f"ControlAffineSystem.from_problem: the problem object lacks attributes {missing}"
            )
        return cls(
            problem.state_symbols,
            problem.control_symbols,
            problem.f_exprs,
            problem.g_exprs,
            name=getattr(problem, "name", ""),
        )

    # -- shape ----------------------------------------------------------------------------
    @property
    def n(self) -> int:
        """State dimension."""
        return len(self.state)

    @property
    def m(self) -> int:
        """Control dimension."""
        return len(self.control)

    def __repr__(self) -> str:
        label = f"{self.name!r}, " if self.name else ""
        return f"ControlAffineSystem({label}n={self.n}, m={self.m})"

    def _repr_html_(self) -> str:
        xs = ", ".join(map(str, self.state))
        us = ", ".join(map(str, self.control))
        return (f"<b>ControlAffineSystem</b> {self.name or ''} (state {xs}; control {us})<br>"
                f"$$\\dot x = f(x) + g(x) u,\\quad f = {sp.latex(self.f_expr)},\\quad g = {sp.latex(self.g_expr)}$$")

    # -- derived symbolic objects (lazily, used by the Lipschitz tools) ---------------------
    @cached_property
    def hessian_expr(self) -> tuple[sp.ImmutableMatrix, ...]:
        """Exact second derivatives: ``hessian_expr[i][j, k]`` is :math:`\\partial^2 f_i/\\partial x_j \\partial x_k`."""
        return tuple(sp.ImmutableMatrix(sp.hessian(self.f_expr[i], self.state)) for i in range(self.n))

    @cached_property
    def g_derivative_expr(self) -> tuple[sp.ImmutableMatrix, ...]:
        """Exact first derivatives of g: ``g_derivative_expr[k][i, j]`` is :math:`\\partial g_{ij}/\\partial x_k`."""
        return tuple(sp.ImmutableMatrix(self.g_expr.diff(s)) for s in self.state)

    @cached_property
    def _hess_num(self) -> Callable[[np.ndarray], np.ndarray]:
        return _compile([e for H in self.hessian_expr for e in H], self.state)

    @cached_property
    def _dg_num(self) -> Callable[[np.ndarray], np.ndarray]:
        # order (i, j, k) flattened: entries of dg_ij/dx_k
        return _compile(
            [self.g_derivative_expr[k][i, j] for i in range(self.n) for j in range(self.m) for k in range(self.n)],
            self.state,
        )

    # -- numeric evaluation ------------------------------------------------------------------
    def _point(self, x: object, what: str = "x") -> np.ndarray:
        arr = np.asarray(x, dtype=np.float64)
        if arr.ndim == 0 or arr.shape[-1] != self.n:
            raise DimensionError(
                f"{self!r}: {what} must have shape (..., {self.n}), got {np.shape(x)}"
            )
        if not np.all(np.isfinite(arr)):
            raise NonFiniteError(f"{self!r}: {what} has non-finite entries")
        return arr

    def _finite(self, values: np.ndarray, x: np.ndarray, what: str) -> np.ndarray:
        if not np.all(np.isfinite(values)):
            bad = np.argwhere(~np.isfinite(values.reshape(*x.shape[:-1], -1)))[0]
            point = x[tuple(bad[:-1])] if x.ndim > 1 else x
            raise NonFiniteError(
                f"{self!r}: {what} is not finite at x = {np.array2string(np.asarray(point))} "
                f"(flat entry {int(bad[-1])})"
            )
        return values

    def f(self, x: object) -> np.ndarray:
        """Evaluate the drift :math:`f(x)`: ``x`` (..., n) -> (..., n)."""
        xa = self._point(x)
        return self._finite(self._f_num(xa), xa, "f")

    def g(self, x: object) -> np.ndarray:
        """Evaluate the input matrix :math:`g(x)`: ``x`` (..., n) -> (..., n, m)."""
        xa = self._point(x)
        out = self._g_num(xa).reshape(*xa.shape[:-1], self.n, self.m)
        return self._finite(out, xa, "g")

    def grad_f(self, x: object) -> np.ndarray:
        """Evaluate the exact Jacobian :math:`\\nabla_x f(x)`: ``x`` (..., n) -> (..., n, n)."""
        xa = self._point(x)
        out = self._jac_num(xa).reshape(*xa.shape[:-1], self.n, self.n)
        return self._finite(out, xa, "grad f")

    def hessian_f(self, x: object) -> np.ndarray:
        """Evaluate :math:`\\partial^2 f_i/\\partial x_j\\partial x_k`: ``x`` (..., n) -> (..., n, n, n)."""
        xa = self._point(x)
        out = self._hess_num(xa).reshape(*xa.shape[:-1], self.n, self.n, self.n)
        return self._finite(out, xa, "Hessian of f")

    def grad_g(self, x: object) -> np.ndarray:
        """Evaluate :math:`\\partial g_{ij}/\\partial x_k`: ``x`` (..., n) -> (..., n, m, n)."""
        xa = self._point(x)
        out = self._dg_num(xa).reshape(*xa.shape[:-1], self.n, self.m, self.n)
        return self._finite(out, xa, "derivative of g")

    def velocity(self, x: object, u: object) -> np.ndarray:
        """Evaluate :math:`f(x) + g(x) u`; ``x`` (..., n) and ``u`` (..., m) broadcast."""
        xa = self._point(x)
        ua = np.asarray(u, dtype=np.float64)
        if ua.ndim == 0 or ua.shape[-1] != self.m:
            raise DimensionError(f"{self!r}: u must have shape (..., {self.m}), got {np.shape(u)}")
        if not np.all(np.isfinite(ua)):
            raise NonFiniteError(f"{self!r}: u has non-finite entries")
        return self.f(xa) + np.einsum("...ij,...j->...i", self.g(xa), ua)

    def velocity_point(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Evaluate :math:`f(x) + g(x) u` at ONE point, ``x`` (n,) and ``u`` (m,) float arrays,
        without the input checks of :meth:`velocity` (for integrators' right-hand sides; the
        caller checks finiteness of the result)."""
        return np.array(self._vel_raw(*x, *u), dtype=np.float64)

    def linearize(self, x_e: object) -> AffineModel:
        """Return the centre linearization of the paper at ``x_e`` (with :math:`u_e = 0`).

        .. math::  \\bar A = \\nabla_x f(x_e),\\quad \\bar B = g(x_e),\\quad
                   \\bar c = f(x_e) - \\nabla_x f(x_e)\\, x_e

        Parameters
        ----------
        x_e : (n,) array
            The linearization centre (the cell centre, docs/specification.md#cells).

        Returns
        -------
        AffineModel
            ``source="linearization"``, ``x_e`` set, and its rigorous ``enclosure`` (the float
            numbers differ from the exact linearization by rounding, which grows with ``|x_e|``;
            :mod:`prts_verify.dynamics.enclosure`).

        Raises
        ------
        DimensionError
            ``x_e`` is not a single point of dimension n.
        NonFiniteError
            ``x_e`` is not finite, or f, g or grad f is not finite there.

        Notes
        -----
        Paper: eq. (piecewise affine). :math:`\\nabla_x g(x_e)(x - x_e) u_e` vanishes because
        :math:`u_e = 0`, so the model matches :math:`f(x) + g(x) u` up to
        :math:`O(\\|x - x_e\\|^2 + \\|x - x_e\\| \\|u\\|)`.
        """
        xe = self._point(x_e, "x_e")
        if xe.shape != (self.n,):
            raise DimensionError(f"{self!r}: linearize expects one point of shape ({self.n},), got {xe.shape}")
        A = self.grad_f(xe)
        B = self.g(xe)
        c = self.f(xe) - A @ xe
        return AffineModel(A=A, B=B, c=c, x_e=xe, source="linearization", enclosure=self.enclose(xe, A, B, c))

    def enclose(self, x_e: np.ndarray, A: np.ndarray, B: np.ndarray, c: np.ndarray,
                x_err: np.ndarray | None = None) -> Any:
        """Rigorous :class:`~prts_verify.dynamics.enclosure.ModelEnclosure` of the float model
        ``(A, B, c)`` around the exact linearization at ``x_e`` (within ``x_err``), or None when
        an expression has no interval extension (then no rigour is claimed for the model)."""
        from prts_verify.dynamics.enclosure import enclose_linearizations, model_enclosure

        xe = np.asarray(x_e, dtype=np.float64).reshape(1, self.n)
        xr = None if x_err is None else np.asarray(x_err, dtype=np.float64).reshape(1, self.n)
        radii = enclose_linearizations(self, xe, np.asarray(A)[None], np.asarray(B)[None], np.asarray(c)[None], xr)
        if radii is None:
            return None
        EA, EB, Ec = radii
        return model_enclosure(EA[0], EB[0], Ec[0], xe[0], None if xr is None else xr[0])
