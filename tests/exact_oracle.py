"""An exact oracle for the vertex conditions (1a)-(2b) on boxes, independent of the package.

Everything here is rational arithmetic (``fractions.Fraction``) written for the tests: the cell
geometry of a box, the exact linearization of a polynomial system (sympy, exact ``Rational``
evaluation at the exact centre), and the vertex LPs decided by enumerating the vertices of the
(bounded) feasible polygon of the controls. Nothing is imported from ``prts_verify``, so a bug in
the package's rows, rounding or LP code cannot hide itself here.

Edge semantics (docs/specification.md#edges): ``s -> t`` exists when at every vertex ``v`` of ``s`` some
``u in P_u`` has ``n_e^T (A v + B u + c) > margin`` and ``n_i^T (A v + B u + c) <= -margin`` for
the other facets ``i`` at ``v`` (``margin = ||n|| rho`` at the nonlinear level, 0 at ``pwa``).
"""

from __future__ import annotations

import itertools
from fractions import Fraction

import sympy as sp

Q = Fraction
ZERO = Fraction(0)


def box_vertices(lo: list[Q], hi: list[Q]) -> list[tuple[Q, ...]]:
    return [tuple(c) for c in itertools.product(*[(a, b) for a, b in zip(lo, hi)])]


def facets_at(v: tuple[Q, ...], lo: list[Q], hi: list[Q]) -> list[tuple[int, int]]:
    """Facets of the box through ``v`` as (axis, sign): sign -1 is the facet x_k = lo_k."""
    out = []
    for k, x in enumerate(v):
        if x == lo[k]:
            out.append((k, -1))
        if x == hi[k]:
            out.append((k, +1))
    return out


def exact_linearization(f: list[sp.Expr], g: list[list[sp.Expr]], xs: list[sp.Symbol],
                        x_e: list[Q]) -> tuple[list[list[Q]], list[list[Q]], list[Q]]:
    """Exact ``(A, B, c)`` of a polynomial system with rational coefficients at a rational point."""
    sub = {s: sp.Rational(x.numerator, x.denominator) for s, x in zip(xs, x_e)}

    def q(e: sp.Expr) -> Q:
        val = sp.sympify(e).subs(sub)
        if not val.is_Rational:
            raise ValueError(f"oracle: {e} is not rational at {x_e}: {val}")
        return Q(int(val.p), int(val.q))

    n = len(xs)
    A = [[q(sp.diff(f[i], xs[j])) for j in range(n)] for i in range(n)]
    B = [[q(e) for e in row] for row in g]
    fe = [q(e) for e in f]
    c = [fe[i] - sum(A[i][j] * x_e[j] for j in range(n)) for i in range(n)]
    return A, B, c


def _lp_max(a: list[Q], r: Q, G: list[list[Q]], h: list[Q]) -> Q | None:
    """Exact ``max a^T u + r`` over the bounded polytope ``G u <= h`` (None if empty), m <= 3."""
    m = len(a)
    best = None
    for S in itertools.combinations(range(len(G)), m):
        M = [list(G[i]) for i in S]
        rhs = [h[i] for i in S]
        u = _solve(M, rhs)
        if u is None:
            continue
        if all(sum(G[i][k] * u[k] for k in range(m)) <= h[i] for i in range(len(G))):
            val = sum(a[k] * u[k] for k in range(m)) + r
            best = val if best is None or val > best else best
    return best


def _solve(M: list[list[Q]], b: list[Q]) -> list[Q] | None:
    n = len(M)
    A = [[*row, b[i]] for i, row in enumerate(M)]
    for col in range(n):
        piv = next((r for r in range(col, n) if A[r][col] != 0), None)
        if piv is None:
            return None
        A[col], A[piv] = A[piv], A[col]
        for r in range(n):
            if r != col and A[r][col] != 0:
                fac = A[r][col] / A[col][col]
                A[r] = [x - fac * y for x, y in zip(A[r], A[col])]
    return [A[i][n] / A[i][i] for i in range(n)]


def edge_exists(A: list[list[Q]], B: list[list[Q]], c: list[Q], lo: list[Q], hi: list[Q], exit_axis: int,
                exit_sign: int, u_lo: list[Q], u_hi: list[Q], margin: Q = ZERO) -> bool:
    """Exact vertex-control certificate existence for the exit of box ``[lo, hi]`` through the
    facet ``(exit_axis, exit_sign)`` under ``xdot = A x + B u + c``, ``u in [u_lo, u_hi]``."""
    n, m = len(lo), len(u_lo)
    Gu = [[Q(1) if k == j else Q(0) for k in range(m)] for j in range(m)] + \
         [[Q(-1) if k == j else Q(0) for k in range(m)] for j in range(m)]
    hu = list(u_hi) + [-x for x in u_lo]
    for v in box_vertices(lo, hi):
        drift = [sum(A[i][j] * v[j] for j in range(n)) + c[i] for i in range(n)]
        # the strict exit row holds at EVERY vertex (condition (1a), docs/specification.md#erratum-2)
        a = [exit_sign * B[exit_axis][k] for k in range(m)]
        r = exit_sign * drift[exit_axis] - margin
        G, h = list(Gu), list(hu)
        for axis, sign in facets_at(v, lo, hi):
            if (axis, sign) == (exit_axis, exit_sign):
                continue
            G.append([sign * B[axis][k] for k in range(m)])
            h.append(-sign * drift[axis] - margin)
        best = _lp_max(a, r, G, h)
        if best is None or not best > 0:
            return False
    return True


def grid_edge_exists(system: object, grid: object, s: tuple[int, ...], t: tuple[int, ...],
                     u_lo: list[Q], u_hi: list[Q], margin: Q = ZERO) -> bool:
    """Oracle verdict of the edge ``s -> t`` of a 2-D grid (``lower``, ``h`` exact) for a
    system with sympy ``f_expr``, ``g_expr``, ``state`` (polynomial, rational coefficients)."""
    lo = [Q(a) for a in grid.lower]
    h = [Q(x) for x in grid.h]
    n = len(lo)
    clo = [lo[k] + s[k] * h[k] for k in range(n)]
    chi = [clo[k] + h[k] for k in range(n)]
    xe = [(a + b) / 2 for a, b in zip(clo, chi)]
    A, B, c = exact_linearization(list(system.f_expr), [list(system.g_expr.row(i)) for i in range(n)],
                                  list(system.state), xe)
    axis = next(k for k in range(n) if s[k] != t[k])
    sign = 1 if t[axis] > s[axis] else -1
    return edge_exists(A, B, c, clo, chi, axis, sign, u_lo, u_hi, margin)
