"""Batch rows straight from a partition, without per-edge Python objects.

All cells of a grid (and, in general, all cells with equal vertex incidence ``W`` and equal
normals) share one *structure*: the rows of the vertex conditions differ only in the vertex
coordinates and the model. :class:`CellTable` keeps, per partition, the float vertices of every
cell (checked to equal the exact ones), grouped by structure; :func:`rows_from_table` stacks the
vertex systems of many ``(cell, exit facet, model, eps_B, delta, rho)`` jobs into the
:class:`~prts_verify.reach.rows.VertexRows` blocks of the engine with numpy only. Memory is
linear in the number of jobs; callers chunk large batches (:data:`CHUNK_JOBS`).

For a :class:`~prts_verify.partition.GridPartition` the table is built in closed form from the
exact grid coordinates (one exact check per grid line, not per cell); the lazily built
:class:`~prts_verify.reach.conditions.EdgeProblem` of an edge uses the partition's own exact
cell, whose vertices are the same numbers in the same order (tests check it).
"""

from __future__ import annotations

import gc
import weakref
from collections import defaultdict
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from prts_verify.reach.conditions import CellGeometry
from prts_verify.reach.rigorous import float_up
from prts_verify.reach.rows import VertexRows, add_group, blocks_of

__all__ = ["CHUNK_JOBS", "CellTable", "bulk_objects", "candidate_jobs", "cell_table", "rows_from_table", "run_jobs", "table_radii"]


@contextmanager
def bulk_objects() -> Iterator[None]:
    """Pause the cyclic garbage collector while thousands of small values are built.

    The objects made in bulk (verdicts, deferred certificates) hold no reference cycles; but
    their allocations trigger full collections that walk every object of the interpreter
    (sympy, Fractions), which costs more than building them. Collection resumes on exit."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()

#: Jobs (edge problems) per engine call in the batched entry points: bounds the memory of
#: the row blocks and LP enumerations (a few hundred bytes per vertex system and subset).
CHUNK_JOBS = 20_000


@dataclass(frozen=True, eq=False)
class CellTable:
    """Per-cell float geometry of a partition (see module docstring).

    ``cells`` in partition order, ``index`` cell id -> row; ``struct`` (N,) structure number
    of each cell; ``geoms[k]`` a representative :class:`CellGeometry` of structure ``k`` (its
    normals, norm bounds and incidence are those of every cell of the structure);
    ``vertices[k]`` (N_k, M_k, n) float vertices of the structure's cells and ``local`` (N,)
    each cell's row there; ``verr[k]`` (N_k, M_k, n) rigorous bounds of the rounding error
    ``|v - fl(v)|`` of those vertices (zero on float grid lines); ``exact`` (N,) whether the
    rigorous float path applies (exact float normals; inexact vertices are covered by ``verr``);
    ``centers`` (N, n) the floats of the exact cell centres and ``center_err`` (N, n) rigorous
    bounds of their rounding error (zero where the centre is a float).
    """

    cells: tuple
    index: dict
    struct: np.ndarray
    local: np.ndarray
    geoms: tuple
    vertices: tuple
    exact: np.ndarray
    M: np.ndarray
    centers: np.ndarray
    verr: tuple
    center_err: np.ndarray


_TABLES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def cell_table(partition: Any) -> CellTable:
    """The (cached) :class:`CellTable` of a partition."""
    t = _TABLES.get(partition)
    if t is None:
        from prts_verify.partition import GridPartition

        t = _grid_table(partition) if isinstance(partition, GridPartition) else _generic_table(partition)
        _TABLES[partition] = t
    return t


def _grid_table(G: Any) -> CellTable:
    cells = G.cells
    N, n = len(cells), G.n
    rep = CellGeometry.of(G.cell(cells[0]))
    h = [Fraction(x) for x in G.h]
    lo0 = [Fraction(x) for x in G.lower]
    # vertex pattern of the representative: offsets in {0, 1} per axis, in its vertex order
    off = np.array([[int((v[k] - lo0[k]) / h[k]) for k in range(n)] for v in rep.vertices], dtype=np.intp)
    coords, errs, mids = [], [], []
    merrs = []
    for k in range(n):
        exact_mid = [lo0[k] + (i + Fraction(1, 2)) * h[k] for i in range(G.shape[k])]
        mids.append(np.array([float(x) for x in exact_mid]))
        merrs.append(np.array([float_up(abs(x - Fraction(f))) for f, x in zip(mids[-1].tolist(), exact_mid)]))
        exact_line = [lo0[k] + i * h[k] for i in range(G.shape[k] + 1)]
        fl = np.array([float(x) for x in exact_line])
        coords.append(fl)
        # rigorous |x - fl(x)| per grid line: the float path adds it to its error bound, so
        # non-float widths (1/5, 2/7) stay on the fast path
        errs.append(np.array([float_up(abs(x - Fraction(f))) for f, x in zip(fl.tolist(), exact_line)]))
    idx = np.array(cells, dtype=np.intp).reshape(N, n)
    V = np.empty((N, rep.M, n))
    E = np.zeros((N, rep.M, n))
    for k in range(n):
        V[:, :, k] = coords[k][idx[:, k, None] + off[None, :, k]]
        if errs[k].any():
            E[:, :, k] = errs[k][idx[:, k, None] + off[None, :, k]]
    exact = np.full(N, rep.normals_exact)
    X = np.stack([mids[k][idx[:, k]] for k in range(n)], axis=1)  # float of the exact centres
    XE = np.stack([merrs[k][idx[:, k]] for k in range(n)], axis=1)
    return CellTable(tuple(cells), {c: i for i, c in enumerate(cells)}, np.zeros(N, dtype=np.intp),
                     np.arange(N, dtype=np.intp), (rep,), (V,), exact, np.full(N, rep.M, dtype=np.intp), X, (E,), XE)


def _generic_table(partition: Any) -> CellTable:
    cells = tuple(partition.cells)
    geoms: list[CellGeometry] = []
    keys: dict[int, int] = {}
    verts: list[list[np.ndarray]] = []
    verrs: list[list[np.ndarray]] = []
    struct = np.empty(len(cells), dtype=np.intp)
    local = np.empty(len(cells), dtype=np.intp)
    exact = np.empty(len(cells), dtype=bool)
    Ms = np.empty(len(cells), dtype=np.intp)
    for i, c in enumerate(cells):
        g = CellGeometry.of(partition.cell(c))
        k = keys.get(g.structure)
        if k is None:
            k = keys[g.structure] = len(geoms)
            geoms.append(g)
            verts.append([])
            verrs.append([])
        struct[i] = k
        local[i] = len(verts[k])
        verts[k].append(g.vertices_float)
        verrs[k].append(g.vertex_error)
        exact[i] = g.normals_exact and geoms[k].normals_exact
        Ms[i] = g.M
    V = tuple(np.stack(v) for v in verts)
    E = tuple(np.stack(v) for v in verrs)
    X = np.stack([partition.center_float(c) for c in cells]) if cells else np.zeros((0, partition.n))
    XE = np.zeros_like(X)
    for i, c in enumerate(cells):
        for k, x in enumerate(partition.center(c)):
            if Fraction(float(X[i, k])) != x:
                XE[i, k] = float_up(abs(Fraction(x) - Fraction(float(X[i, k]))))
    return CellTable(cells, {c: i for i, c in enumerate(cells)}, struct, local, tuple(geoms), V, exact, Ms, X, E, XE)


def rows_from_table(
    table: CellTable,
    cell: np.ndarray,
    facet: np.ndarray,
    A: np.ndarray,
    B: np.ndarray,
    c: np.ndarray,
    eps: np.ndarray,
    delta: np.ndarray | None,
    rho: np.ndarray,
) -> dict[int, VertexRows]:
    """Vertex-row blocks (keyed by ``R``) of jobs ``q``: cell row ``cell[q]`` of the table, exit
    facet ``facet[q]``, model ``A[q], B[q], c[q]``, ``eps[q]``, ``delta[q]`` (M,) (None: zeros),
    ``rho[q]``. Same content as :func:`prts_verify.reach.rows.flatten` of the matching problems."""
    parts: dict[int, list[dict[str, np.ndarray]]] = defaultdict(list)
    st = table.struct[cell]
    key = st * 4096 + facet
    for kv in np.unique(key).tolist():
        s, e = divmod(int(kv), 4096)
        ids = np.nonzero(key == kv)[0]
        geom = table.geoms[s]
        loc = table.local[cell[ids]]
        add_group(parts, ids, geom, e, table.vertices[s][loc], table.verr[s][loc], None, None, None,
                  None, None if delta is None else delta[ids], None,
                  table.exact[cell[ids]] & geom.normals_exact)
    return blocks_of(parts, {"A": A, "B": B, "c": c, "eps": eps, "rho": rho})


# ----------------------------------------------------------------------------- job batches
_CANDIDATES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def candidate_edges(partition: Any) -> list:
    """``partition.candidate_edges()``, cached per partition (same list, same order)."""
    c = _CANDIDATES.get(partition)
    if c is None:
        c = _CANDIDATES[partition] = list(partition.candidate_edges())
    return c


_JOBS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def candidate_jobs(partition: Any) -> tuple[list, list, np.ndarray, np.ndarray]:
    """``(edges, sources, rows, facets)`` of every candidate edge, cached per partition:
    :func:`candidate_edges`, their source cells, the sources' rows in :func:`cell_table` and
    the exit facets (read-only arrays; the per-edge Python passes run once per partition)."""
    j = _JOBS.get(partition)
    if j is None:
        from prts_verify.numeric import readonly

        todo = candidate_edges(partition)
        index = cell_table(partition).index
        j = _JOBS[partition] = (todo, [s for s, _t, _i in todo],
                                readonly(np.fromiter((index[s] for s, _t, _i in todo), dtype=np.intp, count=len(todo))),
                                readonly(np.fromiter((i for _s, _t, i in todo), dtype=np.intp, count=len(todo))))
    return j


class JobResults:
    """Decisions of a list of jobs, in arrays; verdict fields vectorized, certificates on demand.

    ``problem(k)`` builds the :class:`~prts_verify.reach.conditions.EdgeProblem` of job ``k``
    exactly as the per-edge API would (the partition's exact cell, the job's model and
    perturbations); ``certificate(k)`` the certificate of its decision.

    Parameters
    ----------
    partition : Partition
        The partition the jobs' source cells belong to (its exact cells build the problems).
    cells : list of cell ids
        Source cell of each of the ``N`` jobs.
    facet : (N,) int array
        Index of each job's exit facet in its source cell's facet list.
    models : sequence of AffineModel
        The distinct models; job ``k`` uses ``models[model_idx[k]]`` (the explored reference's
        model for a prediction, the cell's own for a direct decision).
    model_idx : (N,) int array
        Each job's index into ``models``.
    P_u : ControlSet
        The control set shared by every job.
    eps : (N,) float array
        Each job's ``eps_B`` (Appendix A: ``L_g ||x_2 - x_1||``), the B-term of Prop. 1-2.
    delta : (N, max M) float array or None
        Per-vertex perturbation ``delta(v_j)`` of each job (Appendix A's ``eps_A ||v|| +
        eps_c`` or the tight bound of docs/specification.md#erratum-4, plus any model enclosure); None
        means zeros.
    rho : (N,) float array
        Each job's nonlinearity margin (``nonlinear`` soundness, docs/specification.md#soundness-levels;
        0 for ``pwa``).
    """

    def __init__(self, partition: Any, cells: list, facet: np.ndarray, models: list, model_idx: np.ndarray,
                 P_u: Any, eps: np.ndarray, delta: np.ndarray | None, rho: np.ndarray) -> None:
        self.partition = partition
        self.cells = cells
        self.facet = facet
        self.models = models
        self.model_idx = model_idx
        self.P_u = P_u
        self.eps = eps
        self.delta = delta
        self.rho = rho
        self.outcomes: list = []  # (start, BatchOutcome)
        self._zeros: dict[int, np.ndarray] = {}

    def problem(self, k: int) -> Any:
        """The :class:`EdgeProblem` of job ``k``, built as the per-edge API would."""
        from prts_verify.numeric import readonly
        from prts_verify.reach.conditions import EdgeProblem

        geom = CellGeometry.of(self.partition.cell(self.cells[k]))
        if self.delta is None:
            d = self._zeros.get(geom.M)
            if d is None:
                d = self._zeros[geom.M] = readonly(np.zeros(geom.M))
        else:
            d = readonly(np.array(self.delta[k, : geom.M]))
        return EdgeProblem(geom, int(self.facet[k]), self.models[int(self.model_idx[k])], self.P_u,
                           float(self.eps[k]), d, float(self.rho[k]))

    def _locate(self, k: int) -> tuple[int, Any]:
        for start, out in reversed(self.outcomes):
            if k >= start:
                return k - start, out
        raise IndexError(k)

    def certificate(self, k: int) -> Any:
        """The certificate of job ``k``'s decision."""
        kk, out = self._locate(k)
        return out.certificate(kk, self.problem(k))


def run_jobs(
    partition: Any,
    cells: list,
    facet: np.ndarray,
    models: list,
    model_idx: np.ndarray,
    P_u: Any,
    eps: np.ndarray,
    delta: np.ndarray | None,
    rho: np.ndarray,
    *,
    backend: object,
    formulation: str,
    chunk: int = CHUNK_JOBS,
    model_arrays: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    mu: np.ndarray | None = None,
    rowsel: np.ndarray | None = None,
) -> tuple[JobResults, np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """Decide jobs ``k`` (source ``cells[k]``, exit ``facet[k]``, model ``models[model_idx[k]]``,
    perturbations) in chunks. Returns ``(results, cls, margin, slack_lower, reasons)``.

    ``mu`` (optional, per job): the largest model-enclosure radius already contained in
    ``delta``; an UNCERTAIN job whose narrowed margin lies within a few radii of zero gets the
    reason ``model enclosure`` (the float model alone might have decided it, its exact
    linearization cannot be told apart within the rounding of its evaluation).

    Parameters
    ----------
    partition, cells, facet, models, model_idx, P_u, eps, delta, rho
        The ``N`` jobs, as for :class:`JobResults`: source cells, exit facets, models and each
        job's index into them, the shared control set, ``eps_B`` (N,), ``delta(v_j)``
        (N, max M) or None, ``rho`` (N,).
    backend : str or LPBackend
        Proposal LP solver (:func:`prts_verify.reach.lp.get_backend`); its answers are
        verified, never trusted.
    formulation : {"orthant", "t"}
        How the narrowed union over the ``2^m`` sign orthants of Prop. 1 is solved
        (docs/specification.md#erratum-5; :func:`prts_verify.reach.engine.decide`).
    chunk : int
        Jobs per engine call (:data:`CHUNK_JOBS`), reduced for cells with more than 4
        vertices so that the vertex systems per call stay bounded.
    model_arrays : (A, B, c) of shapes (K, n, n), (K, n, m), (K, n), optional
        The stacked arrays of ``models`` when the caller has them (a
        :class:`LinearizedModels`), so that the models need not be built; otherwise stacked
        from ``models``.
    mu : (N,) float array, optional
        See above.
    rowsel : (N,) int array, optional
        The cells' rows in :func:`cell_table`, when the caller has them (looked up from
        ``cells`` otherwise).

    Notes
    -----
    Paper: conditions (1a)-(2b), Prop. 1 (narrow ineq), Prop. 2 (expand ineq).
    """
    from prts_verify.reach.engine import decide_rows
    from prts_verify.reach.lp import get_backend
    from prts_verify.reach.outcome import VerdictCode

    be = get_backend(backend)
    table = cell_table(partition)
    if rowsel is None:
        rowsel = np.fromiter((table.index[c] for c in cells), dtype=np.intp, count=len(cells))
    if model_arrays is not None:
        Am, Bm, cm = model_arrays  # the very arrays of the (lazily built) models
    else:
        Am = np.stack([m.A for m in models]) if len(models) else np.zeros((0, 1, 1))
        Bm = np.stack([m.B for m in models]) if len(models) else np.zeros((0, 1, 1))
        cm = np.stack([m.c for m in models]) if len(models) else np.zeros((0, 1))
    res = JobResults(partition, cells, facet, models, model_idx, P_u, eps, delta, rho)
    N = len(cells)
    cls = np.empty(N, dtype=np.int8)
    marg = np.empty(N)
    slack = np.empty(N)
    reasons: list[str] = []
    # bound the vertex systems per chunk (not only the jobs): a 4-D cell has 16 vertices
    Mmax = int(table.M[rowsel].max()) if N else 1
    chunk = max(1, min(chunk, chunk * 4 // max(4, Mmax)))
    for s0 in range(0, N, chunk):
        sl = slice(s0, min(N, s0 + chunk))
        mi = model_idx[sl]
        blocks = rows_from_table(table, rowsel[sl], facet[sl], Am[mi], Bm[mi], cm[mi], eps[sl],
                                 None if delta is None else delta[sl], rho[sl])
        out = decide_rows(blocks, table.M[rowsel[sl]], P_u, lambda k, s0=s0: res.problem(s0 + k), backend=be,
                          formulation=formulation)
        res.outcomes.append((s0, out))
        cls[sl] = out.cls
        marg[sl] = out.margins()
        slack[sl] = out.slack_lowers()
        reasons.extend(out.reasons())
    if mu is not None and N:
        near = (cls == VerdictCode.UNCERTAIN) & (mu > 0) & np.isfinite(marg) & (np.abs(marg) <= ENCLOSURE_REASON_RADII * mu)
        for k in np.nonzero(near)[0].tolist():
            reasons[k] = (f"model enclosure: undecided within {ENCLOSURE_REASON_RADII:g} radii "
                          f"(mu = {float(mu[k]):.2e}) of the rounded linearization")
    return res, cls, marg, slack, reasons


#: An UNCERTAIN verdict whose narrowed margin is within this many (norm-scaled) enclosure radii
#: of zero is reported with the reason ``model enclosure`` (a label only; never a verdict).
ENCLOSURE_REASON_RADII = 8.0


def table_radii(table: CellTable, rows: np.ndarray, radius_of: Any) -> np.ndarray:
    """``(len(rows), max M)`` per-vertex radii of the cells ``rows`` of the table:
    ``radius_of(ids, V, dv)`` gets the positions ``ids`` into ``rows`` of one structure, their
    float vertices ``V`` (G, M, n) and vertex errors ``dv``, and returns (G, M)."""
    Mmax = int(table.M[rows].max()) if rows.size else 1
    out = np.zeros((rows.size, Mmax))
    st = table.struct[rows]
    for s in np.unique(st).tolist():
        ids = np.nonzero(st == s)[0]
        loc = table.local[rows[ids]]
        V = table.vertices[s][loc]
        out[ids, : V.shape[1]] = radius_of(ids, V, table.verr[s][loc])
    return out


class LinearizedModels(Mapping):
    """Centre linearizations of many cells as arrays; the :class:`AffineModel` of a cell is
    built on first access (same arrays, so certificates see the numbers the engine saw).

    .. math::  \\bar A = \\nabla_x f(x_e),\\quad \\bar B = g(x_e),\\quad \\bar c = f(x_e) - \\bar A x_e

    Parameters
    ----------
    cells : tuple of cell ids
        The ``N`` cells, in the order of the arrays.
    X : (N, n) float array
        Float linearization centres ``x_e`` (the floats of the exact cell centres).
    A, B, c : (N, n, n), (N, n, m), (N, n) float arrays
        The centre linearizations (eq. (piecewise affine)).
    enclosure : (E_A, E_B, E_c) of the same shapes, optional
        Rigorous entrywise radii of the distance from the float models to the exact
        linearizations at the exact centres (:func:`prts_verify.dynamics.enclosure.enclose_linearizations`);
        None when the system has no interval extension (then nothing is claimed rigorous).
    X_err : (N, n) float array, optional
        Bounds on ``|x_e - X|`` (exact centre minus its float); zeros when omitted.

    Notes
    -----
    Paper: eq. (piecewise affine), the linearization at each cell's centre.
    """

    def __init__(self, cells: tuple, X: np.ndarray, A: np.ndarray, B: np.ndarray, c: np.ndarray,
                 enclosure: tuple[np.ndarray, ...] | None = None, X_err: np.ndarray | None = None) -> None:
        self.cells = cells
        self.index = {cid: k for k, cid in enumerate(cells)}
        self.X, self.A, self.B, self.c = X, A, B, c
        #: ``(E_A, E_B, E_c)`` radii of every model (:mod:`prts_verify.dynamics.enclosure`), or
        #: None when the system has no interval extension (then nothing is claimed rigorous)
        self.enclosure = enclosure
        self.X_err = np.zeros_like(X) if X_err is None else X_err
        self._built: dict = {}

    @classmethod
    def of(cls, system: Any, cells: tuple, X: np.ndarray, X_err: np.ndarray | None = None) -> LinearizedModels | None:
        """Vectorized linearization (``None`` if ``system`` has no vectorized ``f, g, grad_f``),
        with the rigorous enclosure of every model when ``system`` has exact expressions.

        Parameters
        ----------
        system : ControlAffineSystem
            Vectorized ``f, g, grad_f`` (taking (N, n) states); its exact expressions, or those
            of its ``symbolic`` twin, give the enclosure.
        cells : tuple of cell ids
            The ``N`` cells, in the order of ``X``.
        X : (N, n) float array
            The float linearization centres ``x_e``.
        X_err : (N, n) float array, optional
            Bounds on ``|x_e - X|`` for exact centres that are not floats; zeros when omitted.

        Notes
        -----
        Paper: eq. (piecewise affine).
        """
        if not all(hasattr(system, k) for k in ("f", "g", "grad_f")) or len(cells) == 0:
            return None
        A = np.asarray(system.grad_f(X), dtype=np.float64)
        B = np.asarray(system.g(X), dtype=np.float64)
        c = np.asarray(system.f(X), dtype=np.float64) - (A @ X[:, :, None])[:, :, 0]
        if A.shape != (len(cells), X.shape[1], X.shape[1]) or B.ndim != 3 or B.shape[0] != len(cells):
            return None
        enc = None
        # the exact expressions: the system's own, or those of its symbolic twin (a numeric
        # system such as a campaign's random member offers one as ``symbolic``)
        sym = system if hasattr(system, "f_expr") else getattr(system, "symbolic", None)
        if sym is not None and all(hasattr(sym, k) for k in ("f_expr", "g_expr", "jacobian_expr", "state")):
            from prts_verify.dynamics.enclosure import enclose_linearizations

            enc = enclose_linearizations(sym, X, A, B, c, X_err)
        return cls(cells, X, A, B, c, enc, X_err)

    def radii(self, k: np.ndarray, V: np.ndarray, dv: np.ndarray, u_bar: np.ndarray) -> np.ndarray:
        """Enclosure radii :math:`\\mu` of models ``k`` (Q,) at points ``V`` (Q, M, n) whose
        exact values lie within ``dv`` (Q, M, n); zeros without an enclosure. ``u_bar`` (m,):
        entrywise upper bounds of ``|u|`` over ``P_u`` (for the ``E_B`` term of
        :func:`prts_verify.dynamics.enclosure.enclosure_radii`). Returns (Q, M)."""
        from prts_verify.dynamics.enclosure import enclosure_radii

        if self.enclosure is None:
            return np.zeros(V.shape[:-1])
        EA, EB, Ec = self.enclosure
        return enclosure_radii(EA[k][:, None], EB[k][:, None], Ec[k][:, None], self.X[k][:, None],
                               self.X_err[k][:, None], V, dv, u_bar)

    def __getitem__(self, cid: Any) -> Any:
        mdl = self._built.get(cid)
        if mdl is None:
            from prts_verify.dynamics.affine import AffineModel
            from prts_verify.dynamics.enclosure import model_enclosure

            k = self.index[cid]
            enc = None
            if self.enclosure is not None:
                EA, EB, Ec = self.enclosure
                enc = model_enclosure(EA[k], EB[k], Ec[k], self.X[k], self.X_err[k])
            mdl = self._built[cid] = AffineModel(self.A[k], self.B[k], self.c[k], x_e=self.X[k], source="linearization",
                                                 enclosure=enc)
        return mdl

    def __iter__(self) -> Iterator:
        return iter(self.cells)

    def __len__(self) -> int:
        return len(self.cells)

    def __contains__(self, cid: object) -> bool:
        return cid in self.index


class _ModelSeq:
    """``models[k]`` for job batches backed by a :class:`LinearizedModels` (lazy)."""

    def __init__(self, lm: LinearizedModels) -> None:
        self.lm = lm

    def __getitem__(self, k: int) -> Any:
        return self.lm[self.lm.cells[k]]

    def __len__(self) -> int:
        return len(self.lm.cells)
