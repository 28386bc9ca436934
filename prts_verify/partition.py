"""Partitions of the state box into polytopic cells (paper Sec. III, ``{P_l}_{l in L}``).

Two kinds share one interface (:class:`Partition`):

- :class:`GridPartition` -- an axis-aligned n-D grid; cell ids are integer tuples
  ``(i_1, ..., i_n)`` counting along ``x_k`` from 0 at ``lower_k`` (docs/specification.md#cells).
- :class:`PolytopePartition` -- a list of polytopes, validated exactly (interiors
  disjoint, union equal to the domain, facet-to-facet); cell ids are ``0..N-1``.

For every cell and facet the partition knows the neighbour across it (or the domain
boundary) and the shared facet; :meth:`Partition.locate` returns the cell of a point by
a documented, deterministic rule.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from fractions import Fraction
from functools import cached_property
from itertools import product

import numpy as np

from prts_verify.cells import CellId
from prts_verify.errors import DimensionError, OutsideDomainError, PartitionError
from prts_verify.geometry import Polytope
from prts_verify.numeric import readonly, to_fraction_vector

__all__ = ["CellId", "GridPartition", "Partition", "PolytopePartition", "direction_name"]

Edge = tuple[CellId, CellId, int]


def _is_index(v: object) -> bool:
    """An integer usable as a cell or facet index (bools are ints to Python, not to us)."""
    return isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))


def direction_name(facet: int, n: int) -> str:
    """Grid facet name ``+k``/``-k`` (``E``/``W``/``N``/``S`` in 2-D).

    The names are those of docs/specification.md#facets-and-directions.

    Parameters
    ----------
    facet : int
        Facet index of a grid cell (``2k``: ``-k``, ``2k + 1``: ``+k``).
    n : int
        State dimension (compass names only when it is 2).
    """
    if not _is_index(facet) or not 0 <= facet < 2 * n:
        raise PartitionError(f"facet index {facet!r} out of range for a grid cell in R^{n} (it has {2 * n} facets)")
    k, side = divmod(int(facet), 2)
    if n == 2:
        return ("W", "E", "S", "N")[facet]
    return f"{'+' if side else '-'}{k + 1}"


class Partition:
    """Interface shared by grid and polytopic partitions."""

    n: int
    domain: Polytope

    @property
    def cells(self) -> tuple[CellId, ...]:
        """The cell ids, in partition order."""
        raise NotImplementedError

    def cell(self, cid: CellId) -> Polytope:
        """The exact polytope of a cell.

        Parameters
        ----------
        cid : CellId
            The cell's id.
        """
        raise NotImplementedError

    def neighbor(self, cid: CellId, facet: int) -> CellId | None:
        """The cell across facet ``facet`` of ``cid``, or ``None`` on the domain boundary."""
        raise NotImplementedError

    def locate(self, x: object) -> CellId:
        """The id of the cell containing the point ``x`` (ties: see the subclass)."""
        raise NotImplementedError

    # -- shared behaviour ---------------------------------------------------------
    def __len__(self) -> int:
        return len(self.cells)

    def __iter__(self) -> Iterator[CellId]:
        return iter(self.cells)

    def center(self, cid: CellId) -> tuple[Fraction, ...]:
        """Linearization centre ``x_e`` of a cell: the vertex centroid (docs/specification.md#cells).

        Parameters
        ----------
        cid : CellId
            The cell's id.
        """
        return self.cell(cid).centroid

    def center_float(self, cid: CellId) -> np.ndarray:
        """The float of the cell's linearization centre.

        Parameters
        ----------
        cid : CellId
            The cell's id.
        """
        return self.cell(cid).centroid_float

    def neighbors(self, cid: CellId) -> dict[int, CellId]:
        """``{facet index: neighbour}`` over the facets of ``cid`` that are not on the boundary."""
        P = self.cell(cid)
        out = {}
        for i in range(P.num_facets):
            t = self.neighbor(cid, i)
            if t is not None:
                out[i] = t
        return out

    def shared_facet(self, s: CellId, t: CellId) -> tuple[int, int]:
        """Facet indices ``(i_s, i_t)`` of the common facet ``F_{s,t}`` in ``s`` and in ``t``."""
        self._check_cell(s)
        self._check_cell(t)
        for i, c in self.neighbors(s).items():
            if c == t:
                for j, d in self.neighbors(t).items():
                    if d == s:
                        return i, j
        raise PartitionError(f"cells {s!r} and {t!r} are not adjacent: they share no facet")

    def candidate_edges(self) -> list[Edge]:
        """Every directed pair of adjacent cells ``(s, t, i_s)``, in cell order then facet order."""
        return [(s, t, i) for s in self.cells for i, t in sorted(self.neighbors(s).items())]

    def _check_cell(self, cid: CellId) -> None:
        try:
            known = cid in self._cell_set
        except TypeError:  # unhashable (a list): certainly not a cell id
            known = False
        if not known:
            raise PartitionError(f"{cid!r} is not a cell of this partition")

    @cached_property
    def _cell_set(self) -> frozenset:
        return frozenset(self.cells)

    def _check_facet(self, cid: CellId, facet: int) -> None:
        K = self.cell(cid).num_facets
        if not _is_index(facet) or not 0 <= facet < K:
            raise PartitionError(f"facet index {facet!r} out of range for cell {cid!r} (it has {K} facets)")

    def _point(self, x: object) -> tuple[Fraction, ...]:
        xs = to_fraction_vector(x, name="x")
        if len(xs) != self.n:
            raise DimensionError(f"x has {len(xs)} coordinates, the partition lives in R^{self.n}")
        if not self.domain.contains(xs):
            raise OutsideDomainError(
                f"the point {tuple(float(v) for v in xs)} lies outside the domain of the partition"
            )
        return xs


class GridPartition(Partition):
    """Axis-aligned grid of ``shape`` cells over the box ``[lower, upper]``.

    Cell ``(i_1, ..., i_n)`` is ``prod_k [lower_k + i_k h_k, lower_k + (i_k + 1) h_k]``
    with ``h_k = (upper_k - lower_k) / shape_k``. Facet ``2k`` of every cell is its
    ``-x_k`` side and facet ``2k + 1`` its ``+x_k`` side (as :meth:`Polytope.box`).

    ``locate`` rule: cells are half-open ``[a, b)`` along each axis except the last cell,
    which is closed -- a point on a shared facet belongs to the cell with the larger
    index along that axis. Computed exactly (``Fraction``), so it is deterministic.

    Bounds are converted with ``Fraction`` (floats losslessly).

    Examples
    --------
    >>> G = GridPartition([-10, -10], [10, 10], [20, 20])
    >>> G.locate([8.5, -8.5]), G.neighbor((18, 1), 1), G.neighbor((19, 1), 1)
    ((18, 1), (19, 1), None)
    """

    def __init__(self, lower: Sequence[object], upper: Sequence[object], shape: Sequence[int]) -> None:
        lo = to_fraction_vector(lower, name="lower")
        hi = to_fraction_vector(upper, name="upper")
        if isinstance(shape, (str, bytes)) or not isinstance(shape, Sequence | np.ndarray):
            raise PartitionError(f"shape: expected a sequence of positive integers, got {shape!r}")
        if not (len(lo) == len(hi) == len(shape)):
            raise DimensionError(
                f"lower, upper and shape must have the same length, got {len(lo)}, {len(hi)}, {len(shape)}"
            )
        if not lo:
            raise DimensionError("a grid needs at least one dimension")
        sh = []
        for k, s in enumerate(shape):
            if isinstance(s, bool) or not isinstance(s, (int, np.integer)) or s <= 0:
                raise PartitionError(f"shape[{k}] must be a positive integer, got {s!r}")
            sh.append(int(s))
        for k, (a, b) in enumerate(zip(lo, hi)):
            if not a < b:
                raise PartitionError(f"lower[{k}] = {a} must be smaller than upper[{k}] = {b}")
        self.n = len(lo)
        self.lower = lo
        self.upper = hi
        self.shape = tuple(sh)
        self.h = tuple((b - a) / s for a, b, s in zip(lo, hi, sh))
        self.domain = Polytope.box(lo, hi)
        self._cache: dict[CellId, Polytope] = {}
        self._center_cache: dict[CellId, np.ndarray] = {}

    @cached_property
    def cells(self) -> tuple[tuple[int, ...], ...]:
        """All cell ids in lexicographic order."""
        return tuple(product(*[range(s) for s in self.shape]))

    @cached_property
    def _cell_set(self) -> frozenset[tuple[int, ...]]:
        return frozenset(self.cells)

    @cached_property
    def _int_types(self) -> tuple[type, ...]:
        return (int,) * self.n

    def _check_cell(self, cid: CellId) -> None:
        # The common case first (a mission checks ~100,000 ids): a tuple of Python ints that
        # names a cell. The type test comes before the set lookup, as 1.0 and True hash like 1.
        if cid.__class__ is tuple and tuple(map(type, cid)) == self._int_types and cid in self._cell_set:
            return
        if not (
            isinstance(cid, tuple)
            and len(cid) == self.n
            and all(_is_index(i) and 0 <= i < s for i, s in zip(cid, self.shape))
        ):
            raise PartitionError(f"{cid!r} is not a cell of the {'x'.join(map(str, self.shape))} grid")

    def cell(self, cid: CellId) -> Polytope:
        """The cell's polytope (built in closed form and cached).

        Parameters
        ----------
        cid : CellId
            The cell's index tuple.
        """
        # Check first: an unhashable id (a list) must be a PartitionError, not a TypeError.
        self._check_cell(cid)
        P = self._cache.get(cid)
        if P is None:
            lo = tuple(a + i * h for a, i, h in zip(self.lower, cid, self.h))
            hi = tuple(a + (i + 1) * h for a, i, h in zip(self.lower, cid, self.h))
            P = Polytope.box(lo, hi)
            self._cache[tuple(int(i) for i in cid)] = P
        return P

    def center(self, cid: CellId) -> tuple[Fraction, ...]:
        """The exact centre of a grid cell (docs/specification.md#cells).

        Parameters
        ----------
        cid : CellId
            The cell's index tuple.
        """
        self._check_cell(cid)
        return tuple(a + (i + Fraction(1, 2)) * h for a, i, h in zip(self.lower, cid, self.h))

    def center_float(self, cid: CellId) -> np.ndarray:
        """The float of the exact centre (cached, read-only).

        Parameters
        ----------
        cid : CellId
            The cell's index tuple.
        """
        c = self._center_cache.get(cid)
        if c is None:
            c = readonly(np.array([float(v) for v in self.center(cid)]))
            self._center_cache[tuple(int(i) for i in cid)] = c
        return c

    def neighbor(self, cid: CellId, facet: int) -> CellId | None:
        """The cell across facet ``facet`` of ``cid`` (None on the boundary of the box)."""
        self._check_cell(cid)
        if not _is_index(facet) or not 0 <= facet < 2 * self.n:
            raise PartitionError(f"facet index {facet!r} out of range for a grid cell (it has {2 * self.n} facets)")
        k, side = divmod(int(facet), 2)
        j = int(cid[k]) + (1 if side else -1)
        if not 0 <= j < self.shape[k]:
            return None
        return (*(int(c) for c in cid[:k]), j, *(int(c) for c in cid[k + 1 :]))

    def neighbors(self, cid: CellId) -> dict[int, CellId]:
        """``{facet index: neighbour}`` over the facets of a cell that are not on the boundary.

        Parameters
        ----------
        cid : CellId
            The cell's index tuple.
        """
        out = {}
        for i in range(2 * self.n):
            t = self.neighbor(cid, i)
            if t is not None:
                out[i] = t
        return out

    def shared_facet(self, s: CellId, t: CellId) -> tuple[int, int]:
        """The facet indices ``(i in s, j in t)`` of the facet two adjacent cells share."""
        self._check_cell(s)
        self._check_cell(t)
        diff = [b - a for a, b in zip(s, t)]
        nz = [k for k, d in enumerate(diff) if d != 0]
        if len(nz) != 1 or abs(diff[nz[0]]) != 1:
            raise PartitionError(f"cells {s!r} and {t!r} are not adjacent: they share no facet")
        k = nz[0]
        return (2 * k + 1, 2 * k) if diff[k] == 1 else (2 * k, 2 * k + 1)

    def locate(self, x: object) -> tuple[int, ...]:
        """The cell containing ``x`` (exact; shared facets go to the larger index)."""
        xs = self._point(x)
        idx = []
        for v, a, h, s in zip(xs, self.lower, self.h, self.shape):
            idx.append(min(math.floor((v - a) / h), s - 1))
        return tuple(idx)

    def locate_float(self, X: np.ndarray) -> np.ndarray:
        """Vectorized float ``locate`` for many points (N, n) -> (N, n) int indices (plots,
        trajectories). Points outside the box are clipped to the nearest cell.

        Parameters
        ----------
        X : (N, n) array
            The points.
        """
        X = np.asarray(X, dtype=float)
        lo = np.array([float(a) for a in self.lower])
        h = np.array([float(a) for a in self.h])
        idx = np.floor((X - lo) / h).astype(int)
        return np.clip(idx, 0, np.array(self.shape) - 1)

    def cell_bounds_float(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper corners of all cells, arrays (N, n) in :attr:`cells` order."""
        idx = np.array(self.cells, dtype=float).reshape(-1, self.n)
        lo = np.array([float(a) for a in self.lower])
        h = np.array([float(a) for a in self.h])
        return readonly(lo + idx * h), readonly(lo + (idx + 1) * h)

    def __repr__(self) -> str:
        box = " x ".join(f"[{a}, {b}]" for a, b in zip(self.lower, self.upper))
        return f"GridPartition({'x'.join(map(str, self.shape))} cells over {box})"

    def _repr_html_(self) -> str:
        return (
            f"<b>GridPartition</b>: {'&times;'.join(map(str, self.shape))} = {len(self.cells)} cells over "
            + " &times; ".join(f"[{a}, {b}]" for a, b in zip(self.lower, self.upper))
            + f", cell widths {', '.join(str(h) for h in self.h)}, {len(self.candidate_edges())} candidate edges"
        )


class PolytopePartition(Partition):
    """A partition given as a list of polytopes, validated exactly.

    Validation (all exact): the cells have the same dimension; their interiors are
    pairwise disjoint; each lies in the domain (``domain`` or, by default, the convex
    hull of all cells, which must then be convex-covered); their volumes sum to the
    domain's (so, closed and interior-disjoint, their union *is* the domain); and the
    partition is facet-to-facet: every facet not on the domain boundary is a facet of
    exactly one other cell (a T-junction is rejected).

    ``locate`` rule: the lowest-numbered cell that contains the point.
    """

    def __init__(self, polytopes: Sequence[Polytope], domain: Polytope | None = None) -> None:
        if isinstance(polytopes, Polytope) or not isinstance(polytopes, Sequence) or not polytopes:
            raise PartitionError("expected a non-empty list of Polytope cells")
        for k, P in enumerate(polytopes):
            if not isinstance(P, Polytope):
                raise PartitionError(f"cell {k}: expected a Polytope, got {type(P).__name__}")
        n = polytopes[0].n
        for k, P in enumerate(polytopes):
            if P.n != n:
                raise DimensionError(f"cell {k} lives in R^{P.n}, cell 0 in R^{n}")
        if domain is None:
            domain = Polytope.from_vrep([v for P in polytopes for v in P.vertices])
        elif domain.n != n:
            raise DimensionError(f"the domain lives in R^{domain.n}, the cells in R^{n}")
        self.n = n
        self.domain = domain
        self._polys = tuple(polytopes)
        self._validate()

    def _validate(self) -> None:
        P = self._polys
        for k, C in enumerate(P):
            bad = [v for v in C.vertices if not self.domain.contains(v)]
            if bad:
                raise PartitionError(f"cell {k} sticks out of the domain (vertex {tuple(map(str, bad[0]))})")
        lo = np.array([C.box_float[0] for C in P])
        hi = np.array([C.box_float[1] for C in P])
        for i in range(len(P)):
            # Bounding boxes prune most pairs; the exact LP decides the rest. The float
            # boxes are compared with <=: rounding is monotone, so exact lo < hi gives
            # float lo <= hi, while a strict < would drop overlaps thinner than an ulp.
            cand = np.nonzero(np.all((lo[i + 1 :] <= hi[i]) & (lo[i] <= hi[i + 1 :]), axis=1))[0] + i + 1
            for j in cand:
                if P[i].interiors_intersect(P[int(j)]):
                    raise PartitionError(f"cells {i} and {int(j)} overlap (their interiors intersect)")
        total = sum((C.volume for C in P), Fraction(0))
        if total != self.domain.volume:
            raise PartitionError(
                f"the cells do not cover the domain: their volumes sum to {total}, the domain's is "
                f"{self.domain.volume} (a gap)"
            )
        faces: dict[frozenset, list[tuple[int, int]]] = {}
        for k, C in enumerate(P):
            for i, Vi in enumerate(C.V):
                key = frozenset(C.vertices[j] for j in Vi)
                faces.setdefault(key, []).append((k, i))
        boundary = set(zip(self.domain.A, self.domain.b))
        self._nbr: dict[tuple[int, int], int | None] = {}
        for owners in faces.values():
            if len(owners) == 2:
                (a, i), (b, j) = owners
                self._nbr[(a, i)] = b
                self._nbr[(b, j)] = a
            elif len(owners) == 1:
                k, i = owners[0]
                C = P[k]
                if (C.A[i], C.b[i]) not in boundary:
                    raise PartitionError(
                        f"facet {i} of cell {k} is not shared whole with another cell and is not on the "
                        "domain boundary: the partition is not facet-to-facet (a T-junction)"
                    )
                self._nbr[(k, i)] = None
            else:
                raise PartitionError(f"a facet is shared by {len(owners)} cells {sorted(o[0] for o in owners)}")

    @cached_property
    def cells(self) -> tuple[int, ...]:
        """The cell ids ``0..N-1``."""
        return tuple(range(len(self._polys)))

    def _check_cell(self, cid: CellId) -> None:
        # Ids are exactly the ints 0..N-1: 1.0 and True hash like 1 but are not ids.
        if not (_is_index(cid) and 0 <= cid < len(self._polys)):
            raise PartitionError(f"{cid!r} is not a cell of this partition (ids are 0..{len(self._polys) - 1})")

    def cell(self, cid: CellId) -> Polytope:
        """The polytope of cell ``cid``."""
        self._check_cell(cid)
        return self._polys[int(cid)]

    def neighbor(self, cid: CellId, facet: int) -> CellId | None:
        """The cell across facet ``facet`` of ``cid`` (None when none shares it)."""
        self._check_cell(cid)
        self._check_facet(cid, facet)
        return self._nbr[(int(cid), int(facet))]

    def locate(self, x: object) -> int:
        """The lowest-numbered cell containing ``x`` (exact)."""
        xs = self._point(x)
        for k, C in enumerate(self._polys):
            if C.contains(xs):
                return k
        raise PartitionError("no cell contains the point although the domain does (validation bug)")

    def __repr__(self) -> str:
        return f"PolytopePartition({len(self._polys)} cells in R^{self.n})"
