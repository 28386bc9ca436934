"""The vertex conditions (1a)-(2b) and Propositions 1-2 as data.

An :class:`EdgeProblem` holds everything needed to state -- and re-check from scratch --
the conditions for the exit of one cell through one of its facets under one affine model:
the cell (exact vertices ``v_j``, exact outward normals ``n_i``, incidence ``W_j``), the exit
facet ``e``, the model ``(A, B, c)``, the control set ``P_u`` and the perturbation numbers of
Propositions 1-2 (``eps_B``, ``delta_j``) and of the ``nonlinear`` soundness level (``rho``).

For vertex ``j`` every row reads, with :math:`w(u)` a non-negative weight of ``u``,

.. math::  \\ell_i(u) = n_i^\\top (A v_j + c) + n_i^\\top B u
           + s_i\\, \\|n_i\\| \\bigl(\\varepsilon_B \\textstyle\\sum_k w_k(u) + \\delta_j + \\rho\\bigr)

* **narrowed** (CERTAIN side, Prop. 1, eq. (narrow ineq)): :math:`w = |u|`; the strict row
  (:math:`i = e`) has :math:`s_e = -1` and must be :math:`> 0`, the non-strict rows
  (:math:`i \\in W_j \\setminus \\{e\\}`) have :math:`s_i = +1` and must be :math:`\\le 0`.
* **expanded** (ABSENT side, Prop. 2, eq. (expand ineq)), on the closed sign orthant
  :math:`\\sigma`: :math:`w = \\sigma \\circ u`, :math:`s_e = +1`, :math:`s_i = -1`,
  :math:`\\rho = 0`.

With :math:`\\varepsilon_B = \\delta = \\rho = 0` both reduce to the conditions themselves (the
own-model decision). Norms :math:`\\|n_i\\|` enter as rigorous rational upper bounds, exact for
axis-aligned normals.

Why one module of about 620 lines: the control set, the cell geometry and the edge problem are
the data every check and proposal reads, with the exact row values the certificates are re-
checked by; one definition of the rows, in one place.
"""

from __future__ import annotations

import enum
import itertools
import weakref
from dataclasses import dataclass
from fractions import Fraction
from functools import cached_property

import numpy as np

from prts_verify.dynamics.affine import AffineModel
from prts_verify.errors import (
    DegeneratePolytopeError,
    DimensionError,
    EmptyPolytopeError,
    NonFiniteError,
    OptionError,
    PartitionError,
    UnboundedError,
)
from prts_verify.geometry import Polytope
from prts_verify.numeric import format_exact, readonly
from prts_verify.reach.rigorous import float_up, is_float_exact, norm_upper, sqrt_upper

__all__ = [
    "CellGeometry",
    "ControlSet",
    "EdgeProblem",
    "Side",
    "Soundness",
    "edge_problem",
    "nonlinear_rho",
]

Row = tuple[Fraction, ...]


class Soundness(enum.Enum):
    """What a CERTAIN verdict is relative to (docs/specification.md#soundness-levels)."""

    PWA = "pwa"
    NONLINEAR = "nonlinear"

    @classmethod
    def parse(cls, value: object) -> Soundness:
        """A :class:`Soundness` from its name (``OptionError`` for an unknown one).

        Parameters
        ----------
        value : Soundness or str
            A member, or its name ``"pwa"`` / ``"nonlinear"`` (docs/specification.md#soundness-levels).
        """
        if isinstance(value, cls):
            return value
        try:
            return cls(value)
        except ValueError as e:
            raise OptionError(f"soundness must be 'pwa' or 'nonlinear', got {value!r}") from e


class Side(enum.Enum):
    """Which perturbed system a row set states: Prop. 1 (narrowed) or Prop. 2 (expanded)."""

    NARROWED = "narrowed"
    EXPANDED = "expanded"


# ----------------------------------------------------------------------------- control set
@dataclass(frozen=True, eq=False)
class ControlSet:
    """The control polytope :math:`P_u` with exact H-representation and exact vertices.

    Build it with :meth:`box` or :meth:`from_polytope`. ``pieces(sigma)`` gives the closed
    sign-orthant pieces :math:`P_u \\cap \\{\\sigma_k u_k \\ge 0\\}` used by Prop. 1-2.
    """

    polytope: Polytope
    lo: Row | None = None  # set exactly when P_u is an axis-aligned box
    hi: Row | None = None

    def __repr__(self) -> str:
        if self.lo is not None and self.hi is not None:
            box = " x ".join(f"[{format_exact(a)}, {format_exact(b)}]" for a, b in zip(self.lo, self.hi))
            return f"ControlSet(box {box})"
        return f"ControlSet({self.m}-D polytope, {len(self.polytope.vertices)} vertices)"

    def _repr_html_(self) -> str:
        import html

        if self.lo is not None and self.hi is not None:
            rows = "".join(f"<tr><td>u{k + 1}</td><td>{html.escape(format_exact(a))}</td>"
                           f"<td>{html.escape(format_exact(b))}</td></tr>" for k, (a, b) in enumerate(zip(self.lo, self.hi)))
            return f"<b>ControlSet</b> (a box)<table><tr><th></th><th>lower</th><th>upper</th></tr>{rows}</table>"
        rows = "".join("<tr>" + "".join(f"<td>{html.escape(format_exact(c))}</td>" for c in v) + "</tr>"
                       for v in self.polytope.vertices)
        return f"<b>ControlSet</b>: {self.m}-D polytope with {len(self.polytope.vertices)} vertices<table>{rows}</table>"

    @classmethod
    def box(cls, lower: object, upper: object) -> ControlSet:
        """The box ``[lower, upper]`` (exact bounds; floats are converted losslessly).

        Raises
        ------
        EmptyPolytopeError
            Some ``lower_k > upper_k``.
        UnboundedError
            An infinite bound.
        DegeneratePolytopeError
            Some ``lower_k == upper_k`` (no interior).
        """
        lo_f = np.asarray(lower, dtype=object).reshape(-1)
        hi_f = np.asarray(upper, dtype=object).reshape(-1)
        if lo_f.shape != hi_f.shape or lo_f.size == 0:
            raise DimensionError(f"P_u box: lower and upper need the same positive length, got {lo_f.shape}, {hi_f.shape}")
        lo, hi = [], []
        for k, (a, b) in enumerate(zip(lo_f.tolist(), hi_f.tolist())):
            for name, x in (("lower", a), ("upper", b)):
                if isinstance(x, float) and np.isinf(x):
                    raise UnboundedError(f"P_u box: {name}[{k}] is infinite; P_u must be bounded")
                if isinstance(x, float) and np.isnan(x):
                    raise NonFiniteError(f"P_u box: {name}[{k}] is NaN")
            fa, fb = Fraction(a), Fraction(b)
            if fa > fb:
                raise EmptyPolytopeError(f"P_u box: lower[{k}] = {fa} > upper[{k}] = {fb}: P_u is empty")
            lo.append(fa)
            hi.append(fb)
        return cls(Polytope.box(lo, hi), tuple(lo), tuple(hi))

    @classmethod
    def from_polytope(cls, P: Polytope) -> ControlSet:
        """Wrap a full-dimensional polytope (a box is recognized and gets the fast path).

        Parameters
        ----------
        P : Polytope
            The exact control polytope :math:`P_u` in ``R^m``; a non-Polytope is a
            ``DimensionError``.
        """
        if not isinstance(P, Polytope):
            raise DimensionError(f"P_u: expected a Polytope or ControlSet, got {type(P).__name__}")
        if P.is_box:
            lo = tuple(-P.b[2 * k] for k in range(P.n))
            hi = tuple(P.b[2 * k + 1] for k in range(P.n))
            return cls(P, lo, hi)
        return cls(P)

    @classmethod
    def parse(cls, value: object) -> ControlSet:
        """Accept a ControlSet, a Polytope, or a ``(lower, upper)`` pair.

        Parameters
        ----------
        value : ControlSet, Polytope or (lower, upper)
            Returned as it is, wrapped by :meth:`from_polytope`, or built by :meth:`box`
            (exact bounds, each of length ``m``); anything else is a ``DimensionError``.
        """
        if isinstance(value, ControlSet):
            return value
        if isinstance(value, Polytope):
            return cls.from_polytope(value)
        if isinstance(value, tuple) and len(value) == 2:
            return cls.box(*value)
        raise DimensionError(f"P_u: expected a ControlSet, Polytope or (lower, upper), got {type(value).__name__}")

    @property
    def m(self) -> int:
        """Control dimension."""
        return self.polytope.n

    @property
    def is_box(self) -> bool:
        """Whether ``P_u`` is a box (its bounds are then in ``lo``, ``hi``)."""
        return self.lo is not None

    @cached_property
    def H_float(self) -> np.ndarray:
        """The H-rows of ``P_u`` as floats (``H u <= h``)."""
        return self.polytope.A_float

    @cached_property
    def h_float(self) -> np.ndarray:
        """The right-hand sides of the H-rows as floats."""
        return self.polytope.b_float

    @cached_property
    def float_exact(self) -> bool:
        """Whether the H-representation is exactly representable in floats."""
        return is_float_exact(self.polytope.A) and is_float_exact(self.polytope.b)

    @cached_property
    def norm_max_upper(self) -> float:
        """Rigorous upper bound of :math:`\\max_{u \\in P_u} \\|u\\|` (attained at a vertex)."""
        best = max(sum((x * x for x in w), Fraction(0)) for w in self.polytope.vertices)
        return float_up(sqrt_upper(best))

    def tightened_rows(self, tighten: float, sigma: tuple[int, ...] | None = None
                       ) -> tuple[np.ndarray, np.ndarray] | None:
        """Float rows ``D u <= d`` of :math:`P_u` (intersected with the closed orthant ``sigma``)
        with every side of :math:`P_u` moved inward by ``tighten * (1 + |row| + |rhs|)`` -- the
        one place the proposal LPs' margin on :math:`P_u` is written (the orthant sides are not
        moved). Boxes give ``[I; -I]`` rows with the orthant folded into the bounds; ``None`` when
        the tightened piece is empty. The proposals made inside it satisfy :math:`P_u` exactly
        (and are checked exactly anyway)."""
        m = self.m
        if self.is_box:
            lo = np.array([float(x) for x in self.lo])
            hi = np.array([float(x) for x in self.hi])
            lo_t = lo + tighten * (1.0 + np.abs(lo))
            hi_t = hi - tighten * (1.0 + np.abs(hi))
            if sigma is not None:
                sg = np.asarray(sigma)
                lo_t = np.where(sg > 0, np.where(lo >= 0, lo_t, 0.0), lo_t)
                hi_t = np.where(sg < 0, np.where(hi <= 0, hi_t, 0.0), hi_t)
            if np.any(lo_t > hi_t):
                return None
            return np.concatenate([np.eye(m), -np.eye(m)]), np.concatenate([hi_t, -lo_t])
        H, d = self.tightened_hrep(tighten)
        if sigma is None:
            return H, d
        return np.concatenate([H, -np.diag(np.asarray(sigma, dtype=float))]), np.concatenate([d, np.zeros(m)])

    def tightened_hrep(self, tighten: float) -> tuple[np.ndarray, np.ndarray]:
        """The H-rows of :math:`P_u` (boxes too) with each side moved inward as in
        :meth:`tightened_rows`: ``(H, h - tighten (sum_l |H_kl| + |h_k|))``."""
        H, h = self.H_float, self.h_float
        return H, h - tighten * (np.abs(H).sum(axis=1) + np.abs(h))

    @cached_property
    def abs_max_upper(self) -> np.ndarray:
        """Rigorous entrywise upper bound :math:`\\bar u_k \\ge \\max_{u \\in P_u} |u_k|` (read-only),
        the control size in the model-enclosure radius (:mod:`prts_verify.dynamics.enclosure`)."""
        V = self.polytope.vertices
        out = np.array([float_up(max(abs(w[k]) for w in V)) for k in range(self.m)])
        out.setflags(write=False)
        return out

    @cached_property
    def signs(self) -> tuple[tuple[int, ...], ...]:
        """All ``2^m`` sign vectors, in a fixed order."""
        return tuple(itertools.product((1, -1), repeat=self.m))

    def piece_vertices(self, sigma: tuple[int, ...] | None) -> tuple[Row, ...] | None:
        """Exact vertices of the closed orthant piece (``None`` = all of ``P_u``); ``None`` when
        the piece is empty or lower-dimensional (such a piece is covered by its full-dimensional
        neighbours, so dropping it keeps every union exact).

        Parameters
        ----------
        sigma : tuple of m ints +-1, or None
            The orthant :math:`\\{\\sigma_k u_k \\ge 0\\}` (one of :attr:`signs`; the fixed sign
            of Prop. 1-2's ``u^k / |u^k|``, docs/specification.md#erratum-5); None for all of
            ``P_u``.
        """
        return self._pieces.get(sigma, None) if sigma is not None else self.polytope.vertices

    def piece_box(self, sigma: tuple[int, ...]) -> tuple[Row, Row] | None:
        """Box bounds ``(lower, upper)`` of an orthant piece of a box ``P_u`` (``None`` if empty).

        Parameters
        ----------
        sigma : tuple of m ints +-1
            The orthant :math:`\\{\\sigma_k u_k \\ge 0\\}`: ``+1`` raises ``lower_k`` to 0, ``-1``
            lowers ``upper_k`` to 0.

        Raises
        ------
        DimensionError
            ``P_u`` is not a box, or ``sigma`` is not ``m`` signs.
        """
        if self.lo is None or self.hi is None:
            raise DimensionError("ControlSet.piece_box: P_u is not a box (use piece_vertices)")
        if len(sigma) != len(self.lo) or any(s not in (1, -1) for s in sigma):
            raise DimensionError(f"ControlSet.piece_box: sigma must be {len(self.lo)} signs +-1, got {sigma!r}")
        lo, hi = [], []
        for s, a, b in zip(sigma, self.lo, self.hi):
            a2, b2 = (max(a, Fraction(0)), b) if s > 0 else (a, min(b, Fraction(0)))
            if a2 > b2:
                return None
            lo.append(a2)
            hi.append(b2)
        return tuple(lo), tuple(hi)

    @cached_property
    def _pieces(self) -> dict[tuple[int, ...], tuple[Row, ...]]:
        out: dict[tuple[int, ...], tuple[Row, ...]] = {}
        for sigma in self.signs:
            if self.is_box:
                bx = self.piece_box(sigma)
                if bx is None:
                    continue
                if any(a == b for a, b in zip(*bx)):
                    continue
                out[sigma] = tuple(itertools.product(*[(a, b) for a, b in zip(*bx)]))
                continue
            A = [*self.polytope.A, *[tuple(Fraction(-s) if i == k else Fraction(0) for i in range(self.m))
                                    for k, s in enumerate(sigma)]]
            b = [*self.polytope.b, *[Fraction(0)] * self.m]
            try:
                out[sigma] = Polytope.from_hrep(A, b).vertices
            except (EmptyPolytopeError, DegeneratePolytopeError):
                continue
        return out

    def contains_exact(self, u: Row) -> bool:
        """Exact membership of a rational control ``u``."""
        return all(sum((a * x for a, x in zip(row, u)), Fraction(0)) <= bi
                   for row, bi in zip(self.polytope.A, self.polytope.b))


# ----------------------------------------------------------------------------- cells
@dataclass(frozen=True, eq=False)
class CellGeometry:
    """Exact vertices, normals and incidence of one cell, with float views and rigorous
    upper bounds of the normal norms (the data the vertex conditions need)."""

    polytope: Polytope

    @classmethod
    def of(cls, polytope: Polytope) -> CellGeometry:
        """The geometry of ``polytope``, cached per polytope object (so its rigorous norm bounds
        and exactness checks are computed once, not once per call)."""
        g = _GEOMS.get(polytope)
        if g is None:
            g = _GEOMS[polytope] = cls(polytope)
        return g

    @cached_property
    def n(self) -> int:
        """State dimension."""
        return self.polytope.n

    @cached_property
    def M(self) -> int:
        """Number of vertices."""
        return len(self.polytope.vertices)

    @cached_property
    def K(self) -> int:
        """Number of facets."""
        return len(self.polytope.A)

    @property
    def vertices(self) -> tuple[Row, ...]:
        """The exact vertices ``v_j``."""
        return self.polytope.vertices

    @property
    def normals(self) -> tuple[Row, ...]:
        """The exact outward normals ``n_i`` (H-rows)."""
        return self.polytope.A

    @property
    def W(self) -> tuple[tuple[int, ...], ...]:
        """``W[j]``: the facets at vertex ``j``."""
        return self.polytope.W

    @property
    def V(self) -> tuple[tuple[int, ...], ...]:
        """``V[i]``: the vertices of facet ``i``."""
        return self.polytope.V

    @cached_property
    def vertices_float(self) -> np.ndarray:
        """The vertices as floats (their rounding error: :attr:`vertex_error`)."""
        return self.polytope.vertices_float

    @cached_property
    def normals_float(self) -> np.ndarray:
        """The normals as floats."""
        return self.polytope.A_float

    @cached_property
    def norm_ub(self) -> np.ndarray:
        """Rigorous float upper bounds of :math:`\\|n_i\\|` (K,)."""
        return readonly(np.array([norm_upper(a) for a in self.polytope.A]))

    @cached_property
    def float_exact(self) -> bool:
        """Whether the float views equal the exact data (then the fast float path is rigorous)."""
        return is_float_exact(self.polytope.vertices) and is_float_exact(self.polytope.A)

    @cached_property
    def normals_exact(self) -> bool:
        """Whether the float normals equal the exact ones (needed by the rigorous float path;
        the vertices may be inexact, their rounding error is bounded by :attr:`vertex_error`)."""
        return is_float_exact(self.polytope.A)

    @cached_property
    def vertex_error(self) -> np.ndarray:
        """Rigorous float upper bounds of :math:`|v_{j,l} - \\mathrm{fl}(v_{j,l})|` (M, n); zero
        where the float view is exact (e.g. grid lines at multiples of 1/5 are not floats)."""
        V, Vf = self.polytope.vertices, self.vertices_float.tolist()
        return readonly(np.array([[float_up(abs(x - Fraction(f))) for x, f in zip(v, vf)]
                                  for v, vf in zip(V, Vf)], dtype=np.float64).reshape(self.M, self.n))

    @cached_property
    def structure(self) -> int:
        """A small int: cells with equal keys share ``W`` and the normals (e.g. grid cells)."""
        key = (self.M, self.K, self.W, self.polytope.A)
        return _STRUCTURES.setdefault(key, len(_STRUCTURES))


# Interning table of cell structures (M, K, W, normals) -> small int, so that grouping
# thousands of problems hashes an int rather than nested tuples of Fractions.
_STRUCTURES: dict[tuple, int] = {}

# Geometry per (immutable) polytope object; weak, so partitions and cells can be collected.
_GEOMS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def nonlinear_rho(cell: CellGeometry, x_e: np.ndarray, P_u: ControlSet, L_df: float, L_g: float,
                  *, x_err: float = 0.0) -> float:
    """Rigorous :math:`\\rho = L_{df} R^2/2 + L_g R \\max_{P_u}\\|u\\|` for one cell
    (docs/specification.md#soundness-levels).

    ``R`` is the largest distance from the centre ``x_e`` to the cell's vertices, bounded above
    exactly in rationals before :func:`prts_verify.bounds.nonlinear_margin` rounds the formula up.
    ``x_err`` bounds the distance from the float ``x_e`` to the exact centre the linearization
    stands for (the cell centre when it is not a float); it is added to ``R``.

    Parameters
    ----------
    cell : CellGeometry
        The cell (its exact vertices).
    x_e : (n,) float array
        The linearization centre.
    P_u : ControlSet
        The control set (its rigorous :attr:`ControlSet.norm_max_upper`).
    L_df, L_g : float
        Lipschitz constants of ``grad f`` and ``g`` (Assumption 2, (Lip ass)).
    x_err : float
        See above (0 when ``x_e`` is the exact centre).
    """
    from prts_verify.bounds import nonlinear_margin

    key = tuple(np.asarray(x_e, dtype=float).reshape(-1).tolist())
    # The exact radius bound depends on the cell and the centre only; a mission asks for it
    # once per nominal model of a cell (thousands of times, the same centre): compute it once.
    memo = cell.__dict__.setdefault("_radius_up", {})
    R = memo.get(key)
    if R is None:
        xe = [Fraction(x) for x in key]
        R2 = max(sum(((a - b) ** 2 for a, b in zip(v, xe)), Fraction(0)) for v in cell.vertices)
        R = memo[key] = float_up(sqrt_upper(R2))
    if x_err:
        R = float_up(Fraction(R) + Fraction(float(x_err)))
    return nonlinear_margin(R, L_df, L_g, P_u.norm_max_upper)


# ----------------------------------------------------------------------------- edge problem
@dataclass(frozen=True, eq=False)
class EdgeProblem:
    """The vertex conditions of one exit ``cell --facet e-->`` under one model (see module doc).

    Build validated instances with :func:`edge_problem`; the batch engine constructs them
    directly from already-validated arrays.

    Attributes
    ----------
    cell : CellGeometry
        The source cell (for Prop. 1-2: the *unexplored* cell ``s``,
        docs/specification.md#erratum-6).
    exit_facet : int
        Index ``e`` of the exit facet in ``cell``.
    model : AffineModel
        Own model, or the reference's model ``(A_r, B_r, c_r)`` for Prop. 1-2.
    P_u : ControlSet
    eps_B : float
        Bound on :math:`\\|B_s - B_r\\|` (0 for own-model decisions).
    delta : (M,) float array
        Bounds :math:`\\delta_j \\ge \\|(A_s v_j + c_s) - (A_r v_j + c_r)\\|` (zeros for own models).
    rho : float
        Nonlinear margin (0 at ``soundness="pwa"``); applied on the narrowed side only.
    """

    cell: CellGeometry
    exit_facet: int
    model: AffineModel
    P_u: ControlSet
    eps_B: float
    delta: np.ndarray
    rho: float

    @property
    def perturbed(self) -> bool:
        """Whether the sign orthants matter (``eps_B > 0``)."""
        return self.eps_B > 0

    def nonstrict_facets(self, j: int) -> tuple[int, ...]:
        """:math:`W_j \\setminus \\{e\\}`: the facets at vertex ``j`` other than the exit facet,
        whose rows are non-strict (conditions (1b), (2a)).

        Parameters
        ----------
        j : int
            Vertex index into ``cell.vertices`` (``0 <= j < M``).
        """
        return tuple(i for i in self.cell.W[j] if i != self.exit_facet)

    # exact row data ---------------------------------------------------------------------
    @cached_property
    def _exact_model(self) -> tuple[list[list[Fraction]], list[list[Fraction]], list[Fraction]]:
        A = [[Fraction(x) for x in row] for row in self.model.A.tolist()]
        B = [[Fraction(x) for x in row] for row in self.model.B.tolist()]
        c = [Fraction(x) for x in self.model.c.tolist()]
        return A, B, c

    def row_affine_exact(self, j: int, i: int, side: Side, sigma: tuple[int, ...] | None) -> tuple[list[Fraction], Fraction]:
        """Exact ``(g, r)`` of row ``i`` at vertex ``j`` on orthant ``sigma``: ``l_i(u) = g^T u + r``.

        For ``side=NARROWED`` this is the row restricted to orthant ``sigma`` (where
        :math:`|u| = \\sigma \\circ u`); ``sigma=None`` requires ``eps_B == 0``.
        """
        A, B, c = self._exact_model
        nrm = self.cell.normals[i]
        v = self.cell.vertices[j]
        n, m = self.cell.n, self.model.m
        sgn = self._sign(i, side)
        nb = Fraction(float(self.cell.norm_ub[i]))
        eps = Fraction(self.eps_B)
        extra = Fraction(float(self.delta[j])) + (Fraction(self.rho) if side is Side.NARROWED else 0)
        r = sum((nrm[k] * A[k][l] * v[l] for k in range(n) for l in range(n)), Fraction(0))
        r += sum((nrm[k] * c[k] for k in range(n)), Fraction(0))
        r += sgn * nb * extra
        g = []
        for l in range(m):
            gl = sum((nrm[k] * B[k][l] for k in range(n)), Fraction(0))
            if eps != 0:
                if sigma is None:
                    raise DimensionError("row_affine_exact: eps_B > 0 needs a sign orthant")
                gl += sgn * nb * eps * sigma[l]
            g.append(gl)
        return g, r

    def row_value_exact(self, j: int, i: int, u: Row) -> Fraction:
        """Exact value of the narrowed row ``i`` at vertex ``j`` for the control ``u`` (|u| exact)."""
        sigma = tuple(1 if x >= 0 else -1 for x in u)
        g, r = self.row_affine_exact(j, i, Side.NARROWED, sigma if self.eps_B > 0 else None)
        return sum((a * x for a, x in zip(g, u)), Fraction(0)) + r

    def _sign(self, i: int, side: Side) -> int:
        strict = i == self.exit_facet
        if side is Side.NARROWED:
            return -1 if strict else 1
        return 1 if strict else -1


def edge_problem(
    cell: Polytope | CellGeometry,
    exit_facet: int,
    model: AffineModel,
    P_u: object,
    *,
    eps_B: float = 0.0,
    delta: object = None,
    rho: float = 0.0,
) -> EdgeProblem:
    """Build a validated :class:`EdgeProblem` (the per-edge entry for notebooks and tests).

    When ``model`` carries an ``enclosure`` (a float true linearization,
    :mod:`prts_verify.dynamics.enclosure`), its radius :math:`\\mu(v_j)` at the cell's
    vertices is added to ``delta``: the conditions then hold (or fail) for the exact
    linearization, not only for its rounded numbers. Identified models carry none.

    Raises
    ------
    PartitionError
        ``exit_facet`` out of range.
    DimensionError
        A model or ``P_u`` of the wrong dimension, a ``delta`` of the wrong length.
    NonFiniteError
        Negative or non-finite ``eps_B``, ``delta`` or ``rho``.
    """
    geom = cell if isinstance(cell, CellGeometry) else CellGeometry(cell)
    if not isinstance(geom.polytope, Polytope):
        raise DimensionError(f"cell: expected a Polytope, got {type(geom.polytope).__name__}")
    if isinstance(exit_facet, bool) or not isinstance(exit_facet, (int, np.integer)) or not 0 <= exit_facet < geom.K:
        raise PartitionError(f"exit facet {exit_facet!r} out of range: the cell has {geom.K} facets")
    if not isinstance(model, AffineModel):
        raise DimensionError(f"model: expected an AffineModel, got {type(model).__name__}")
    if model.n != geom.n:
        raise DimensionError(f"model has state dimension {model.n}, the cell lives in R^{geom.n}")
    U = ControlSet.parse(P_u)
    if U.m != model.m:
        raise DimensionError(f"P_u lives in R^{U.m}, the model has {model.m} inputs")
    d = np.zeros(geom.M) if delta is None else np.asarray(delta, dtype=np.float64).reshape(-1)
    if d.shape != (geom.M,):
        raise DimensionError(f"delta: expected one bound per vertex ({geom.M}), got shape {d.shape}")
    for name, val in (("eps_B", np.asarray(eps_B, dtype=float)), ("delta", d), ("rho", np.asarray(rho, dtype=float))):
        if not np.all(np.isfinite(val)) or np.any(val < 0):
            raise NonFiniteError(f"{name} must be finite and non-negative, got {val}")
    enc = getattr(model, "enclosure", None)
    if enc is not None:
        d = d + enc.radius(geom.vertices_float, U.abs_max_upper, v_err=geom.vertex_error)
    return EdgeProblem(geom, int(exit_facet), model, U, float(eps_B), readonly(d.copy()), float(rho))
