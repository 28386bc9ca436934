"""Exact convex polytopes: minimal H-representation, vertices, facets, incidence.

A :class:`Polytope` is immutable and exact: every coordinate is a ``Fraction``. Float
views (for solvers and plots) are derived once and cached read-only.

Paper: Sec. II-B (Definitions 1-2) and Sec. IV-A (vertices ``v_j``, facets ``F_i`` with
outward normals ``n_i``, index sets ``V_i`` and ``W_j``).

Why one module of about 650 lines: the constructors, the exact attributes, the incidence and the
cached float views are one immutable value type; the pycddlib calls themselves live in
:mod:`prts_verify.geometry._cdd` and the exact helpers in :mod:`prts_verify.geometry.exact`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from functools import cached_property
from itertools import product

import numpy as np

from prts_verify.errors import (
    DegeneratePolytopeError,
    DimensionError,
    EmptyPolytopeError,
    FloatResolutionError,
    SolverError,
    UnboundedError,
)
from prts_verify.geometry import _cdd
from prts_verify.geometry.exact import affine_dim, det, dot, spans
from prts_verify.numeric import (
    GEOM_TOL,
    float_down,
    format_fraction,
    fractions_to_float,
    readonly,
    sqrt_upper_bound,
    to_fraction,
)

__all__ = ["Facet", "Polytope"]

Row = tuple[Fraction, ...]


_FLOAT_HINT = "use Polytope.from_float_hrep / from_float_vrep for the lossless conversion of float data"


def _scalar(value: object, name: str, *, allow_float: bool) -> Fraction:
    # The number rule lives in numeric.to_fraction: exact rationals (sympy, gmpy2, Decimal)
    # exactly, floats only through the float entries, nothing through float().
    return to_fraction(value, name=name, allow_inexact=allow_float, hint=_FLOAT_HINT)


def _exact_matrix(rows: object, name: str, *, allow_float: bool) -> list[Row]:
    if isinstance(rows, np.ndarray):
        if rows.ndim != 2:
            raise DimensionError(f"{name}: expected a 2-D array, got shape {rows.shape}")
        rows = rows.tolist()
    if isinstance(rows, (str, bytes)) or not isinstance(rows, Sequence):
        raise DimensionError(f"{name}: expected a sequence of rows, got {type(rows).__name__}")
    out: list[Row] = []
    for i, r in enumerate(rows):
        if isinstance(r, np.ndarray):
            r = r.tolist()
        if isinstance(r, (str, bytes)) or not isinstance(r, Sequence):
            raise DimensionError(f"{name}[{i}]: expected a row of numbers, got {type(r).__name__}")
        out.append(tuple(_scalar(v, f"{name}[{i}][{k}]", allow_float=allow_float) for k, v in enumerate(r)))
    if not out:
        raise DimensionError(f"{name}: expected at least one row, got none")
    widths = {len(r) for r in out}
    if len(widths) != 1:
        raise DimensionError(f"{name}: rows have different lengths {sorted(widths)}")
    if 0 in widths:
        raise DimensionError(f"{name}: rows are empty (dimension 0)")
    return out


def _exact_vector(values: object, name: str, *, allow_float: bool) -> list[Fraction]:
    if isinstance(values, np.ndarray):
        if values.ndim != 1:
            raise DimensionError(f"{name}: expected a 1-D array, got shape {values.shape}")
        values = values.tolist()
    if isinstance(values, (str, bytes)) or not isinstance(values, Sequence):
        raise DimensionError(f"{name}: expected a sequence of numbers, got {type(values).__name__}")
    return [_scalar(v, f"{name}[{k}]", allow_float=allow_float) for k, v in enumerate(values)]


def _normalize_row(a: Row, b: Fraction) -> tuple[Row, Fraction]:
    """Scale ``a x <= b`` so that ``max |a_k| = 1`` (a canonical, still exact, form)."""
    s = max(abs(x) for x in a)
    return tuple(x / s for x in a), b / s


@dataclass(frozen=True)
class Facet:
    """A facet ``F_i = {x in P : n_i^T x = b_i}`` with exact outward normal ``n_i``.

    ``vertex_ids`` is the paper's index set ``V_i`` (sorted).
    """

    index: int
    normal: Row
    offset: Fraction
    vertex_ids: tuple[int, ...]

    @property
    def normal_float(self) -> np.ndarray:
        """The exact outward normal as floats (read-only)."""
        return fractions_to_float(self.normal)

    @property
    def unit_normal_float(self) -> np.ndarray:
        """The outward normal scaled to unit Euclidean length (float, a derived view)."""
        v = self.normal_float
        return readonly(v / np.linalg.norm(v))


@dataclass(frozen=True, eq=False)
class Polytope:
    """A full-dimensional, bounded, exact convex polytope ``{x : A x <= b}``.

    Build it with :meth:`from_hrep`, :meth:`from_vrep`, :meth:`box` (exact input) or
    :meth:`from_float_hrep`, :meth:`from_float_vrep` (explicit, lossless conversion of
    float data). The H-representation is minimal; row ``i`` is facet ``i`` and is scaled
    so that its normal has max-abs entry 1. Vertices are sorted lexicographically.

    Examples
    --------
    >>> P = Polytope.box([0, 0], [1, 2])
    >>> P.vertices[0], P.volume
    ((Fraction(0, 1), Fraction(0, 1)), Fraction(2, 1))
    >>> P.V[1]          # vertices on facet 1 (the +x_1 side)
    (2, 3)
    >>> P.contains([Fraction(1, 2), 2]), P.contains([2, 0])
    (True, False)
    """

    A: tuple[Row, ...]
    b: tuple[Fraction, ...]
    vertices: tuple[Row, ...]
    _label: str = field(default="", repr=False)

    # ----------------------------------------------------------------- construction
    @classmethod
    def _from_checked_hrep(cls, A: list[Row], b: list[Fraction], *, label: str = "") -> Polytope:
        n = len(A[0])
        zero_rows = [i for i, a in enumerate(A) if all(x == 0 for x in a)]
        for i in zero_rows:
            if b[i] < 0:
                raise EmptyPolytopeError(f"row {i} reads 0 <= {b[i]}, which no point satisfies")
        keep = [i for i in range(len(A)) if i not in zero_rows]
        A = [A[i] for i in keep]
        b = [b[i] for i in keep]
        if not A:
            raise UnboundedError("no non-trivial inequality: the set is all of R^n")
        t = _cdd.interior_radius(A, b)
        if t < 0:
            raise EmptyPolytopeError("the inequalities A x <= b have no common solution (empty polytope)")
        if len(A) < n + 1:
            # Fewer than n + 1 half-spaces cannot bound a non-empty set in R^n; say so before cdd
            # does. Tested after emptiness: x_1 <= -1, x_1 >= 1 is empty, not unbounded.
            raise UnboundedError(
                f"{len(A)} inequalities in dimension {n} cannot bound a polytope (need at least {n + 1})"
            )
        if t == 0:
            raise DegeneratePolytopeError(
                "the inequalities A x <= b describe a lower-dimensional set (empty interior)"
            )
        Am, bm, _kept = _cdd.minimal_hrep(A, b)
        verts = _cdd.vertices_of_hrep(Am, bm)
        rows = [_normalize_row(a, bi) for a, bi in zip(Am, bm)]
        return cls(
            A=tuple(r[0] for r in rows),
            b=tuple(r[1] for r in rows),
            vertices=tuple(sorted(set(verts))),
            _label=label,
        )

    @classmethod
    def from_hrep(cls, A: object, b: object) -> Polytope:
        """Polytope ``{x : A x <= b}`` from exact data: int, Fraction, any ``numbers.Rational``
        (``sympy.Rational``, ``gmpy2.mpq``), ``decimal.Decimal``, exact strings.

        Raises
        ------
        InexactInputError
            A floating-point entry: ``float``, numpy floats, ``sympy.Float``, ``gmpy2.mpfr``
            (use :meth:`from_float_hrep`).
        DimensionError, NonFiniteError
            Ragged or mismatched shapes.
        EmptyPolytopeError, UnboundedError, DegeneratePolytopeError
            Not a full-dimensional polytope.
        """
        return cls._hrep(A, b, allow_float=False)

    @classmethod
    def from_float_hrep(cls, A: object, b: object) -> Polytope:
        """Like :meth:`from_hrep`, converting floating-point entries to their exact binary value.

        Parameters
        ----------
        A : (K, n) array_like
            Row normals of ``A x <= b``.
        b : (K,) array_like
            Right-hand sides.
        """
        return cls._hrep(A, b, allow_float=True)

    @classmethod
    def _hrep(cls, A: object, b: object, *, allow_float: bool) -> Polytope:
        Ax = _exact_matrix(A, "A", allow_float=allow_float)
        bx = _exact_vector(b, "b", allow_float=allow_float)
        if len(bx) != len(Ax):
            raise DimensionError(f"A has {len(Ax)} rows but b has {len(bx)} entries")
        return cls._from_checked_hrep(Ax, bx)

    @classmethod
    def from_vrep(cls, V: object) -> Polytope:
        """Convex hull of exact points ``V`` (rows); redundant points are dropped.

        Raises
        ------
        InexactInputError, DimensionError, NonFiniteError
        DegeneratePolytopeError
            The points span a lower-dimensional set.
        """
        return cls._vrep(V, allow_float=False)

    @classmethod
    def from_float_vrep(cls, V: object) -> Polytope:
        """Like :meth:`from_vrep`, converting floating-point entries to their exact binary value.

        Parameters
        ----------
        V : (M, n) array_like
            Points whose hull is the polytope.
        """
        return cls._vrep(V, allow_float=True)

    @classmethod
    def _vrep(cls, V: object, *, allow_float: bool) -> Polytope:
        pts = _exact_matrix(V, "V", allow_float=allow_float)
        n = len(pts[0])
        if affine_dim(pts) < n:
            raise DegeneratePolytopeError(
                f"the {len(pts)} points span a set of dimension {affine_dim(pts)} < {n}: no interior"
            )
        return cls._from_points(pts)

    @classmethod
    def _from_points(cls, pts: list[Row]) -> Polytope:
        """Hull of full-dimensional exact points from cdd's V -> H output alone.

        cdd's V -> H of full-dimensional points is already minimal (see
        :func:`_cdd.facets_of_points`), and is non-empty and bounded by construction, so none
        of the H constructor's work -- interior LP, redundancy removal, H -> V -- is repeated
        (it made a 600-point 4-D hull take more than 20 minutes). The vertices are
        the input points at which the facets through them have normals of rank ``n`` (a
        point on a facet but not a vertex lies in the relative interior of a face, where
        they have lower rank); cdd's exact incidence gives ``V_i`` and ``W_j`` directly.
        """
        n = len(pts[0])
        A, b, on = _cdd.facets_of_points(pts)
        if len(A) < n + 1:
            raise SolverError(f"cdd returned {len(A)} facets for a full-dimensional hull in R^{n}")
        faces_at: list[list[int]] = [[] for _ in pts]
        for i, inc in enumerate(on):
            if len(inc) < n:  # a facet of a polytope in R^n holds at least n vertices
                raise SolverError(f"cdd returned a facet through {len(inc)} < {n} input points")
            for j in inc:
                faces_at[j].append(i)
        is_vertex = [len(f) >= n and spans([A[i] for i in f], n) for f in faces_at]
        verts = sorted({pts[j] for j in range(len(pts)) if is_vertex[j]})
        index = {v: k for k, v in enumerate(verts)}
        V = tuple(tuple(sorted({index[pts[j]] for j in inc if is_vertex[j]})) for inc in on)
        W: list[list[int]] = [[] for _ in verts]
        for i, Vi in enumerate(V):
            for j in Vi:
                W[j].append(i)
        rows = [_normalize_row(a, bi) for a, bi in zip(A, b)]
        P = cls(A=tuple(r[0] for r in rows), b=tuple(r[1] for r in rows), vertices=tuple(verts))
        # Seed the cached incidence (a non-data descriptor, so the instance dict wins): cdd
        # computed it exactly, and rebuilding it costs K * M exact dot products.
        object.__setattr__(P, "_incidence", (V, tuple(tuple(w) for w in W)))
        return P

    @classmethod
    def box(cls, lower: object, upper: object) -> Polytope:
        """The box ``[lower_1, upper_1] x ... x [lower_n, upper_n]`` (exact bounds).

        Facet ``2k`` is the ``-x_k`` side (named ``-k``, docs/specification.md#facets-and-directions),
        facet ``2k + 1`` the ``+x_k`` side. Built in closed form, without calling cdd, so large
        grids are cheap.

        Parameters
        ----------
        lower, upper : (n,) exact numbers
            The corners, ``lower < upper`` entrywise.
        """
        lo = _exact_vector(lower, "lower", allow_float=False)
        hi = _exact_vector(upper, "upper", allow_float=False)
        if len(lo) != len(hi):
            raise DimensionError(f"lower has {len(lo)} entries but upper has {len(hi)}")
        if not lo:
            raise DimensionError("a box needs at least one dimension")
        for k, (a, c) in enumerate(zip(lo, hi)):
            if not a < c:
                raise DegeneratePolytopeError(f"box side {k}: need lower < upper, got {a} >= {c}")
        return cls._box_exact(tuple(lo), tuple(hi))

    @classmethod
    def _box_exact(cls, lo: Row, hi: Row) -> Polytope:
        n = len(lo)
        A: list[Row] = []
        b: list[Fraction] = []
        one, zero = Fraction(1), Fraction(0)
        for k in range(n):
            A.append(tuple(-one if i == k else zero for i in range(n)))
            b.append(-lo[k])
            A.append(tuple(one if i == k else zero for i in range(n)))
            b.append(hi[k])
        verts = tuple(sorted(product(*[(lo[k], hi[k]) for k in range(n)])))
        return cls(A=tuple(A), b=tuple(b), vertices=verts)

    # ----------------------------------------------------------------- exact structure
    @property
    def n(self) -> int:
        """Ambient dimension."""
        return len(self.A[0])

    @property
    def num_facets(self) -> int:
        """Number of facets (rows of the minimal H-representation)."""
        return len(self.A)

    @property
    def num_vertices(self) -> int:
        """Number of vertices."""
        return len(self.vertices)

    @cached_property
    def _incidence(self) -> tuple[tuple[tuple[int, ...], ...], tuple[tuple[int, ...], ...]]:
        V = [[] for _ in self.A]
        W = [[] for _ in self.vertices]
        for j, v in enumerate(self.vertices):
            for i, (a, bi) in enumerate(zip(self.A, self.b)):
                if dot(a, v) == bi:
                    V[i].append(j)
                    W[j].append(i)
        return tuple(tuple(x) for x in V), tuple(tuple(x) for x in W)

    @property
    def V(self) -> tuple[tuple[int, ...], ...]:
        """``V[i]``: sorted indices of the vertices on facet ``i`` (paper ``V_i``)."""
        return self._incidence[0]

    @property
    def W(self) -> tuple[tuple[int, ...], ...]:
        """``W[j]``: sorted indices of the facets containing vertex ``j`` (paper ``W_j``)."""
        return self._incidence[1]

    @cached_property
    def facets(self) -> tuple[Facet, ...]:
        """The facets, with exact outward normals ``n_i = A[i]`` and ``V_i``."""
        return tuple(Facet(i, a, bi, self.V[i]) for i, (a, bi) in enumerate(zip(self.A, self.b)))

    @cached_property
    def centroid(self) -> Row:
        """Vertex centroid (mean of the vertices), exact."""
        M = len(self.vertices)
        return tuple(sum((v[k] for v in self.vertices), Fraction(0)) / M for k in range(self.n))

    def contains(self, x: object, *, strict: bool = False) -> bool:
        """Exact membership ``A x <= b`` (``< b`` with ``strict``).

        Exact coordinates (``sympy.Rational``, ``Decimal``, ...) are tested exactly, float
        coordinates at their exact binary value (``Fraction(float)``), never rounded.
        """
        xs = _exact_vector(x, "x", allow_float=True)
        if len(xs) != self.n:
            raise DimensionError(f"contains: x has {len(xs)} coordinates, the polytope lives in R^{self.n}")
        if strict:
            return all(dot(a, xs) < bi for a, bi in zip(self.A, self.b))
        return all(dot(a, xs) <= bi for a, bi in zip(self.A, self.b))

    def slack(self, x: object) -> tuple[Fraction, ...]:
        """Exact slacks ``b_i - n_i^T x`` (positive inside)."""
        xs = _exact_vector(x, "x", allow_float=True)
        if len(xs) != self.n:
            raise DimensionError(f"slack: x has {len(xs)} coordinates, the polytope lives in R^{self.n}")
        return tuple(bi - dot(a, xs) for a, bi in zip(self.A, self.b))

    def is_equivalent(self, other: Polytope) -> bool:
        """Whether both describe the same set (exact). Minimal H-reps of full-dimensional
        polytopes are unique up to row order and positive scaling, which the canonical
        row scaling removes.

        Parameters
        ----------
        other : Polytope
            The polytope to compare with.
        """
        if not isinstance(other, Polytope):
            raise DimensionError(f"is_equivalent: expected a Polytope, got {type(other).__name__}")
        if other.n != self.n:
            return False
        return set(zip(self.A, self.b)) == set(zip(other.A, other.b))

    def interiors_intersect(self, other: Polytope) -> bool:
        """Whether the interiors of ``self`` and ``other`` share a point (exact LP)."""
        if other.n != self.n:
            raise DimensionError(f"interiors_intersect: dimensions {self.n} and {other.n} differ")
        return _cdd.interior_radius(list(self.A) + list(other.A), list(self.b) + list(other.b)) > 0

    def translate(self, offset: object) -> Polytope:
        """The polytope shifted by an exact vector (structure and facet order kept).

        Parameters
        ----------
        offset : (n,) exact numbers
            The shift.
        """
        d = _exact_vector(offset, "offset", allow_float=False)
        if len(d) != self.n:
            raise DimensionError(f"translate: offset has {len(d)} entries, expected {self.n}")
        b = tuple(bi + dot(a, d) for a, bi in zip(self.A, self.b))
        verts = tuple(tuple(x + y for x, y in zip(v, d)) for v in self.vertices)
        return Polytope(A=self.A, b=b, vertices=verts)

    # ----------------------------------------------------------------- triangulation, volume
    def _faces_below(self, face: frozenset[int], dim: int) -> list[frozenset[int]]:
        """Facets (dimension ``dim - 1``) of the face with vertex set ``face``."""
        out: set[frozenset[int]] = set()
        for Vi in self.V:
            g = face.intersection(Vi)
            if len(g) >= dim and g != face and affine_dim([self.vertices[j] for j in g]) == dim - 1:
                out.add(frozenset(g))
        return sorted(out, key=lambda s: sorted(s))

    def _pull(self, face: frozenset[int], dim: int) -> list[tuple[int, ...]]:
        if len(face) == dim + 1:
            return [tuple(sorted(face))]
        v0 = min(face)
        simplices: list[tuple[int, ...]] = []
        for g in self._faces_below(face, dim):
            if v0 in g:
                continue
            simplices.extend((v0, *s) for s in self._pull(g, dim - 1))
        return simplices

    @cached_property
    def _triangulation(self) -> tuple[tuple[int, ...], ...]:
        return tuple(self._pull(frozenset(range(len(self.vertices))), self.n))

    def triangulate(self) -> tuple[tuple[int, ...], ...]:
        """A triangulation without new vertices: simplices as ``(n+1)``-tuples of vertex ids.

        The *pulling* triangulation: cone the lowest-index vertex over a triangulation of
        every facet not containing it, recursively. Simplices meet face to face, so a law
        affine on each simplex and fixed at the vertices is continuous on the polytope
        (needed for the piecewise-affine feedback of docs/specification.md#erratum-8).
        """
        return self._triangulation

    def simplex_volume(self, simplex: Sequence[int]) -> Fraction:
        """Exact volume of the simplex spanned by the given vertex ids."""
        pts = [self.vertices[j] for j in simplex]
        p0 = pts[0]
        M = [[x - y for x, y in zip(p, p0)] for p in pts[1:]]
        return abs(det(M)) / math.factorial(self.n)

    @cached_property
    def volume(self) -> Fraction:
        """Exact volume (sum over the triangulation; never Monte Carlo)."""
        if self.is_box:
            out = Fraction(1)
            for k in range(self.n):
                out *= self.b[2 * k + 1] + self.b[2 * k]
            return out
        return sum((self.simplex_volume(s) for s in self.triangulate()), Fraction(0))

    @cached_property
    def is_box(self) -> bool:
        """Whether the polytope is an axis-aligned box (rows +-e_k only)."""
        n = self.n
        if len(self.A) != 2 * n:
            return False
        for k in range(n):
            lo = tuple(Fraction(-1) if i == k else Fraction(0) for i in range(n))
            hi = tuple(Fraction(1) if i == k else Fraction(0) for i in range(n))
            if self.A[2 * k] != lo or self.A[2 * k + 1] != hi:
                return False
        return True

    # ----------------------------------------------------------------- float views
    @cached_property
    def A_float(self) -> np.ndarray:
        """Read-only float view of ``A`` (K, n)."""
        return fractions_to_float(self.A)

    @cached_property
    def b_float(self) -> np.ndarray:
        """Read-only float view of ``b`` (K,)."""
        return fractions_to_float(self.b)

    @cached_property
    def vertices_float(self) -> np.ndarray:
        """Read-only float view of the vertices (M, n)."""
        return fractions_to_float(self.vertices)

    @cached_property
    def box_float(self) -> tuple[np.ndarray, np.ndarray]:
        """The float bounding box ``(lower, upper)`` of the vertices (read-only arrays (n,)).

        The coordinatewise min and max of :attr:`vertices_float`; rounding is monotone, so it is
        the float image of the exact box (a domain's box, a control box's bounds).
        """
        V = self.vertices_float
        return readonly(V.min(axis=0)), readonly(V.max(axis=0))

    @cached_property
    def centroid_float(self) -> np.ndarray:
        """The vertex centroid as floats (read-only)."""
        return fractions_to_float(self.centroid)

    @cached_property
    def unit_normals_float(self) -> np.ndarray:
        """Unit outward normals (K, n), a derived float view."""
        A = np.array(self.A_float)
        return readonly(A / np.linalg.norm(A, axis=1, keepdims=True))

    @cached_property
    def _interior(self) -> tuple[Fraction, Row]:
        t, x = _cdd.interior_point(self.A, self.b)
        if t <= 0:  # full-dimensional by construction
            raise SolverError(f"exact interior LP of a full-dimensional polytope returned t = {t}")
        return t, x

    def interior_point(self) -> Row:
        """An exact point strictly inside: the centre of the largest inscribed
        :math:`\\ell_1` ball (exact LP; rows have max-abs entry 1, so this is
        :math:`\\max t` s.t. :math:`A x + t \\mathbf 1 \\le b`).

        .. math::  b_i - n_i^T x \\ge t^* > 0 \\quad \\text{for every facet } i

        Exact at any thinness, where a float centre may not exist (see
        :meth:`chebyshev_center`).

        Examples
        --------
        >>> Polytope.box([0], [Fraction(1, 10**30)]).interior_point()
        (Fraction(1, 2000000000000000000000000000000),)
        """
        return self._interior[1]

    def _certified_radius(self, c: np.ndarray) -> Fraction | None:
        """``min_i (b_i - n_i^T c) / ||n_i||_2`` for the float point ``c`` at its exact value,
        with the norms rounded up (so the ball of that radius is inside), or None when ``c``
        is not strictly inside."""
        xs = [Fraction(float(v)) for v in c]
        best: Fraction | None = None
        for a, bi in zip(self.A, self.b):
            s = bi - dot(a, xs)
            if s <= 0:
                return None
            r = s / sqrt_upper_bound(dot(a, a))
            best = r if best is None or r < best else best
        return best

    def chebyshev_center(self) -> tuple[np.ndarray, float]:
        """Centre and radius of a largest inscribed Euclidean ball, as floats.

        A float LP proposes the centre (Euclidean norms are irrational in general); the
        answer is then checked exactly: the returned centre, at its exact binary value, lies
        strictly inside, and the returned radius is the distance from it to the nearest facet
        hyperplane, rounded down -- a ball that certifiably fits, and equal to the optimum up
        to the LP's accuracy.

        Returns
        -------
        centre : (n,) read-only float array
        radius : float, ``> 0``

        Raises
        ------
        FloatResolutionError
            No float point is found strictly inside (a polytope thinner than the float
            spacing where it lies, e.g. ``[10^12, 10^12 + 10^-6]``); :meth:`interior_point`
            gives an exact one.

        Notes
        -----
        On very thin polytopes (inradius near or below the float spacing) the float LP
        returns radius ``-0.0`` or a centre outside by ~1e-15. Then the exact
        :meth:`interior_point` is rounded to the nearest float point -- and, failing that,
        to the corners of the float grid cell around it -- and the first candidate strictly
        inside is returned with the radius it certifiably has.
        """
        from scipy.optimize import linprog

        A = np.asarray(self.A_float)
        norms = np.linalg.norm(A, axis=1)
        c = np.zeros(self.n + 1)
        c[-1] = -1.0
        res = linprog(c, A_ub=np.hstack([A, norms[:, None]]), b_ub=np.asarray(self.b_float), bounds=[(None, None)] * (self.n + 1), method="highs")
        if res.status == 0 and np.all(np.isfinite(res.x)):
            centre = np.array(res.x[:-1], dtype=np.float64)
            r = self._certified_radius(centre)
            if r is not None and float_down(r) > 0:
                return readonly(centre), float_down(r)
        for centre in self._float_candidates():
            r = self._certified_radius(centre)
            if r is not None and float_down(r) > 0:
                return readonly(centre), float_down(r)
        raise FloatResolutionError(
            f"no float point lies strictly inside this polytope near its exact interior point "
            f"(inscribed l1 radius {float(self._interior[0]):.3g}): it is thinner than the float "
            "spacing there; use interior_point() for an exact interior point"
        )

    def _float_candidates(self):
        """Float points near the exact interior point: its rounding, then the corners of the
        float grid cell around it (2^n of them, for n <= 10)."""
        x = self.interior_point()
        near = np.array([float(v) for v in x], dtype=np.float64)
        yield near
        if self.n > 10:
            return
        sides = []
        for v, f in zip(x, near):
            lo = f if Fraction(f) <= v else math.nextafter(f, -math.inf)
            hi = f if Fraction(f) >= v else math.nextafter(f, math.inf)
            sides.append(sorted({lo, hi}))
        for corner in product(*sides):
            yield np.array(corner, dtype=np.float64)

    def contains_float(self, x: np.ndarray, *, tol: float = GEOM_TOL) -> np.ndarray:
        """Vectorized float membership ``A x <= b + tol`` for points ``x`` (..., n); for plots
        and simulation bookkeeping, never for certificates."""
        x = np.asarray(x, dtype=float)
        return np.all(x @ self.A_float.T <= self.b_float + tol, axis=-1)

    # ----------------------------------------------------------------- display
    def __repr__(self) -> str:
        return f"Polytope(n={self.n}, facets={self.num_facets}, vertices={self.num_vertices})"

    def _repr_html_(self) -> str:
        # Long exact values are shown rounded, with their digit counts: str() of a Fraction
        # with more than 4300 digits raises ValueError (Python's int-to-str limit).
        fr = format_fraction

        rows = "".join(
            f"<tr><td>{i}</td><td>({', '.join(fr(x) for x in a)})</td><td>{fr(bi)}</td>"
            f"<td>{list(self.V[i])}</td></tr>"
            for i, (a, bi) in enumerate(zip(self.A, self.b))
        )
        verts = ", ".join("(" + ", ".join(fr(x) for x in v) + ")" for v in self.vertices)
        return (
            f"<b>Polytope</b> in R<sup>{self.n}</sup>: {self.num_facets} facets, "
            f"{self.num_vertices} vertices, volume {fr(self.volume)}<br>"
            f"<table><tr><th>i</th><th>n<sub>i</sub></th><th>b<sub>i</sub></th><th>V<sub>i</sub></th></tr>"
            f"{rows}</table>vertices: {verts}"
        )
