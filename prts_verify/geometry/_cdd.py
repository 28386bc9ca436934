"""Thin exact layer over pycddlib 3 (``cdd.gmp``): the only module that imports cdd.

cdd's H-representation convention is ``b - A x >= 0``, stored as rows ``[b, -A]``; its
V-representation rows are ``[1, v]`` for points (``[0, r]`` for rays). Every call here
uses the GMP (rational) backend, so no float conversion can lose a vertex (cddlib #67) or
turn a bounded polygon unbounded (cddlib #34).
"""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction

import cdd
import cdd.gmp as gmp

from prts_verify.errors import DegeneratePolytopeError, EmptyPolytopeError, SolverError, UnboundedError

Row = tuple[Fraction, ...]


def interior_radius(A: Sequence[Row], b: Sequence[Fraction]) -> Fraction:
    """Largest ``t <= 1`` with a point ``x`` such that ``A_i x + t s_i <= b_i`` (``s_i = max|A_i|``).

    Positive exactly when ``{A x <= b}`` has a non-empty interior, zero when it is non-empty
    but lower-dimensional, negative when it is empty. Solved exactly (rational simplex).
    We test this *before* canonicalizing: cdd's canonicalization of an empty or flat
    system returns representations that are easy to misread (pycddlib #86).
    """
    return _interior_lp(A, b)[0]


def interior_point(A: Sequence[Row], b: Sequence[Fraction]) -> tuple[Fraction, Row]:
    """``(t, x)`` of :func:`interior_radius`: ``x`` has slack at least ``t s_i`` in every row,
    so it is strictly interior when ``t > 0`` (``t = -1`` and ``x = ()`` when empty)."""
    return _interior_lp(A, b)


def _interior_lp(A: Sequence[Row], b: Sequence[Fraction]) -> tuple[Fraction, Row]:
    n = len(A[0])
    rows = []
    for a, bi in zip(A, b):
        s = max(abs(x) for x in a)
        rows.append([bi, *(-x for x in a), -s])
    rows.append([Fraction(1), *([Fraction(0)] * n), Fraction(-1)])  # t <= 1 keeps the LP bounded in t
    rows.append([Fraction(0), *([Fraction(0)] * n), Fraction(1)])  # objective: maximize t
    lp = gmp.linprog_from_array(rows, obj_type=cdd.LPObjType.MAX)
    gmp.linprog_solve(lp)
    if lp.status == cdd.LPStatusType.OPTIMAL:
        sol = [Fraction(x) for x in lp.primal_solution]
        return Fraction(lp.obj_value), tuple(sol[:n])
    if lp.status in (cdd.LPStatusType.INCONSISTENT, cdd.LPStatusType.STRUC_INCONSISTENT):
        return Fraction(-1), ()
    if lp.status in (cdd.LPStatusType.DUAL_INCONSISTENT, cdd.LPStatusType.UNBOUNDED):
        # t <= 1 bounds the objective, so this cannot be a genuine unbounded LP.
        raise SolverError(f"exact interior LP returned status {lp.status!r}, which cannot happen")
    raise SolverError(f"exact interior LP ended undecided (status {lp.status!r})")


def minimal_hrep(A: Sequence[Row], b: Sequence[Fraction]) -> tuple[list[Row], list[Fraction], list[int]]:
    """Irredundant rows of a full-dimensional ``A x <= b``; also the kept input indices."""
    mat = gmp.matrix_from_array(
        [[bi, *(-x for x in a)] for a, bi in zip(A, b)], rep_type=cdd.RepType.INEQUALITY
    )
    linset, _redset, newpos = gmp.matrix_canonicalize(mat)
    if linset or mat.lin_set:
        raise DegeneratePolytopeError("the inequalities imply an equality: the polytope is not full-dimensional")
    kept = [i for i, p in sorted(enumerate(newpos), key=lambda t: (t[1] is None, t[1])) if p is not None]
    rows = [tuple(Fraction(x) for x in r) for r in mat.array]
    return [tuple(-x for x in r[1:]) for r in rows], [r[0] for r in rows], kept


def vertices_of_hrep(A: Sequence[Row], b: Sequence[Fraction]) -> list[Row]:
    """Exact vertices of a bounded, full-dimensional ``A x <= b``; rays raise UnboundedError."""
    mat = gmp.matrix_from_array(
        [[bi, *(-x for x in a)] for a, bi in zip(A, b)], rep_type=cdd.RepType.INEQUALITY
    )
    poly = gmp.polyhedron_from_matrix(mat)
    gens = gmp.copy_generators(poly)
    points: list[Row] = []
    for k, g in enumerate(gens.array):
        if k in gens.lin_set or g[0] == 0:
            raise UnboundedError("the inequalities describe an unbounded set (it has a ray or a line)")
        points.append(tuple(Fraction(x) / Fraction(g[0]) for x in g[1:]))
    if not points:
        raise EmptyPolytopeError("the inequalities describe an empty set")
    return points


def hrep_of_points(points: Sequence[Row]) -> tuple[list[Row], list[Fraction]]:
    """Exact facet inequalities ``A x <= b`` of the convex hull of ``points``."""
    A, b, _incidence = facets_of_points(points)
    return A, b


def facets_of_points(points: Sequence[Row]) -> tuple[list[Row], list[Fraction], list[frozenset[int]]]:
    """Facets ``A x <= b`` of the hull of full-dimensional ``points``, and for each facet the
    indices of the input points on it.

    The rows are cdd's exact V -> H output, which is already the minimal H-representation:
    for points spanning R^n the homogenized cone ``{(t, t v)}`` is pointed and
    full-dimensional, and the double description method returns exactly the extreme rays
    of its polar, i.e. one row per facet, no duplicates. The only extra row is the trivial
    ``1 >= 0`` (zero normal), dropped here. The incidence is cdd's, computed exactly.
    """
    mat = gmp.matrix_from_array([[Fraction(1), *p] for p in points], rep_type=cdd.RepType.GENERATOR)
    poly = gmp.polyhedron_from_matrix(mat)
    ineq = gmp.copy_inequalities(poly)
    if ineq.lin_set:
        raise DegeneratePolytopeError(
            "the points span a lower-dimensional set: their convex hull has no interior"
        )
    incidence = gmp.copy_incidence(poly)  # V-representation input: for each face, its input points
    A: list[Row] = []
    b: list[Fraction] = []
    on: list[frozenset[int]] = []
    for r, inc in zip(ineq.array, incidence):
        r = [Fraction(x) for x in r]
        if all(x == 0 for x in r[1:]):
            continue  # cdd adds the trivial row 1 >= 0 for a homogenised cone; not a facet
        A.append(tuple(-x for x in r[1:]))
        b.append(r[0])
        on.append(frozenset(inc))
    return A, b, on
