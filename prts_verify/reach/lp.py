"""LP backends behind one small adapter (the only importer of cvxpy and clarabel).

Every LP here is a *proposal*: ``maximize c^T x subject to G x <= h``. Its answer becomes a
CERTAIN or ABSENT verdict only after a certificate built from it has been verified
(:mod:`prts_verify.reach.certificates`). Solver statuses map into :class:`LPStatus`, which
keeps "inaccurate" apart from "optimal"; only OPTIMAL answers are used.

Backends
--------
:class:`EnumerationBackend`
    Vectorized vertex enumeration: every ``p``-subset of the rows of each tiny LP is solved
    at once with numpy, infeasible points are dropped, the best remaining one is returned.
    Exact in exact arithmetic for a *pointed* feasible set with a bounded objective (the
    optimum is attained at a vertex) -- true for every LP the reach layer builds (the
    controls live in the bounded ``P_u``). It cannot detect unboundedness. Cost grows like
    ``C(R, p)``, so it is meant for the small ``m`` of this toolbox. For ``p = 2`` a
    closed-form kernel (:meth:`EnumerationBackend._solve_p2`) gives the same answers faster.
:class:`ClarabelBackend`
    One direct Clarabel call per LP (the honest naive baseline).
:class:`CvxpyBackend`
    One cvxpy model per LP, solved by Clarabel (the reference oracle of the tests).
"""

from __future__ import annotations

import enum
import itertools
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from prts_verify.errors import DimensionError, MissingDependencyError, NonFiniteError, OptionError
from prts_verify.numeric import LP_FEAS_TOL

__all__ = [
    "ClarabelBackend",
    "CvxpyBackend",
    "EnumerationBackend",
    "LPBackend",
    "LPBatch",
    "LPResult",
    "LPStatus",
    "get_backend",
    "solve_block_diagonal",
]

# Largest number of row subsets x LPs handled in one numpy chunk (memory ~ 8 bytes * R * p).
_CHUNK_ELEMS = 2_000_000
# Elements of one (LPs, row pairs) plane of the p = 2 kernel (8 bytes each: ~L2-cache sized).
_P2_CHUNK_PLANE = 16_384


class LPStatus(enum.IntEnum):
    """Outcome of one LP solve; only OPTIMAL proposals are ever used."""

    OPTIMAL = 0
    INFEASIBLE = 1
    UNBOUNDED = 2
    INACCURATE = 3
    ERROR = 4


@dataclass(frozen=True, eq=False)
class LPBatch:
    """``L`` independent LPs of equal shape: maximize ``c[l] @ x`` s.t. ``G[l] @ x <= h[l]``.

    Shapes: ``c`` (L, p), ``G`` (L, R, p), ``h`` (L, R).
    """

    c: np.ndarray
    G: np.ndarray
    h: np.ndarray

    def __post_init__(self) -> None:
        c, G, h = (np.asarray(a, dtype=np.float64) for a in (self.c, self.G, self.h))
        if c.ndim != 2 or G.ndim != 3 or h.ndim != 2 or G.shape[0] != c.shape[0] or G.shape[2] != c.shape[1] \
                or h.shape != G.shape[:2]:
            raise DimensionError(f"LPBatch: need c (L,p), G (L,R,p), h (L,R); got {c.shape}, {G.shape}, {h.shape}")
        if not (np.all(np.isfinite(c)) and np.all(np.isfinite(G)) and np.all(np.isfinite(h))):
            raise NonFiniteError("LPBatch: non-finite data")
        object.__setattr__(self, "c", c)
        object.__setattr__(self, "G", G)
        object.__setattr__(self, "h", h)

    @property
    def L(self) -> int:
        """Number of LPs in the batch."""
        return self.c.shape[0]

    @property
    def p(self) -> int:
        """Number of variables per LP."""
        return self.c.shape[1]

    @property
    def R(self) -> int:
        """Number of inequality rows per LP."""
        return self.G.shape[1]


@dataclass(frozen=True, eq=False)
class LPResult:
    """Answers of an :class:`LPBatch`: ``status`` (L,) int codes of :class:`LPStatus`,
    ``x`` (L, p) and ``value`` (L,) (NaN unless OPTIMAL). ``active`` (L, p) optionally names
    ``p`` rows that define the optimal vertex (-1 where not OPTIMAL); backends that do not know
    it leave it ``None``. It only seeds Farkas proposals (KKT multipliers), never a verdict."""

    status: np.ndarray
    x: np.ndarray
    value: np.ndarray
    active: np.ndarray | None = None

    def status_of(self, l: int) -> LPStatus:
        """The :class:`LPStatus` of LP ``l``."""
        return LPStatus(int(self.status[l]))


class LPBackend(Protocol):
    """A solver of LP batches (proposals only)."""

    name: str

    def solve(self, batch: LPBatch) -> LPResult:
        """Solve every LP of the batch: statuses, solutions and optimal values (proposals)."""
        ...


# ----------------------------------------------------------------------------- Clarabel
_CLARABEL_STATUS: dict | None = None


def clarabel_status(status: object) -> LPStatus:
    """Clarabel's ``SolverStatus`` in the small vocabulary of :class:`LPStatus` (the one map:
    ``Solved`` is OPTIMAL, the ``Almost*`` answers are INACCURATE and never used, anything
    unknown is ERROR)."""
    global _CLARABEL_STATUS
    if _CLARABEL_STATUS is None:
        import clarabel

        S = clarabel.SolverStatus
        _CLARABEL_STATUS = {
            S.Solved: LPStatus.OPTIMAL,
            S.PrimalInfeasible: LPStatus.INFEASIBLE,
            S.DualInfeasible: LPStatus.UNBOUNDED,
            S.AlmostSolved: LPStatus.INACCURATE,
            S.AlmostPrimalInfeasible: LPStatus.INACCURATE,
            S.AlmostDualInfeasible: LPStatus.INACCURATE,
        }
    return _CLARABEL_STATUS.get(status, LPStatus.ERROR)


# ----------------------------------------------------------------------------- enumeration
def _solve_small(M: np.ndarray, r: np.ndarray, *, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Solve batched ``M x = r`` for tiny square ``M`` (..., p, p); return ``(x, ok)`` with
    ``ok`` False where ``M`` is (numerically) singular."""
    # rows near the float range may overflow here: the result is then inf/NaN and is rejected
    # by the callers' finiteness checks (a proposal only), so the warning is noise
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        return _solve_small_impl(M, r, tol=tol)


def _solve_small_impl(M: np.ndarray, r: np.ndarray, *, tol: float) -> tuple[np.ndarray, np.ndarray]:
    p = M.shape[-1]
    scale = np.prod(np.maximum(np.abs(M).max(axis=-1), 1e-300), axis=-1)
    if p == 1:
        det = M[..., 0, 0]
        ok = np.abs(det) > tol * scale
        x = (r / np.where(ok, det, 1.0)[..., None])
        return x, ok
    if p == 2:
        a, b, c, d = M[..., 0, 0], M[..., 0, 1], M[..., 1, 0], M[..., 1, 1]
        det = a * d - b * c
        ok = np.abs(det) > tol * scale
        dd = np.where(ok, det, 1.0)
        x0 = (d * r[..., 0] - b * r[..., 1]) / dd
        x1 = (a * r[..., 1] - c * r[..., 0]) / dd
        return np.stack([x0, x1], axis=-1), ok
    if p == 3:
        # Cramer's rule: much faster than LAPACK for millions of 3x3 systems.
        c0 = np.cross(M[..., 1, :], M[..., 2, :])
        c1 = np.cross(M[..., 2, :], M[..., 0, :])
        c2 = np.cross(M[..., 0, :], M[..., 1, :])
        det = np.einsum("...k,...k->...", M[..., 0, :], c0)
        ok = np.abs(det) > tol * scale
        dd = np.where(ok, det, 1.0)
        x = (r[..., 0, None] * c0 + r[..., 1, None] * c1 + r[..., 2, None] * c2) / dd[..., None]
        return x, ok
    det = np.linalg.det(M)
    ok = np.abs(det) > tol * scale
    Ms = np.where(ok[..., None, None], M, np.eye(p))
    x = np.linalg.solve(Ms, r[..., None])[..., 0]
    return x, ok


class EnumerationBackend:
    """Vectorized vertex-enumeration LP solver for many tiny LPs (see module docstring).

    Parameters
    ----------
    feas_tol : float
        Relative feasibility tolerance of a candidate vertex (a proposal tolerance only).
    specialize : bool
        Use the closed-form ``p = 2`` kernel (:meth:`_solve_p2`, the paper's ``m = 2``
        LPs); ``False`` forces the general path (the reference of the tests).
    """

    name = "enumeration"

    def __init__(self, *, feas_tol: float = LP_FEAS_TOL, specialize: bool = True) -> None:
        self.feas_tol = feas_tol
        self.specialize = specialize
        self._combos: dict[tuple[int, int], np.ndarray] = {}

    def _subsets(self, R: int, p: int) -> np.ndarray:
        key = (R, p)
        if key not in self._combos:
            self._combos[key] = np.array(list(itertools.combinations(range(R), p)), dtype=np.intp).reshape(-1, p)
        return self._combos[key]

    def solve(self, batch: LPBatch) -> LPResult:
        """Solve the batch by vectorized enumeration of the candidate vertices (closed form for two variables)."""
        if self.specialize and batch.p == 2 and batch.R >= 2 and batch.L > 0:
            return self._solve_p2(batch)
        return self._solve_general(batch)

    def _solve_p2(self, batch: LPBatch) -> LPResult:
        """Closed-form path for ``p = 2``: the same enumeration as :meth:`_solve_general`
        (same row pairs in the same order, same singularity and feasibility tests, same
        tie-breaking), written on ``(L, C)`` planes with 2x2 Cramer solves and one fused
        feasibility pass per row instead of ``(L, C, 2, 2)`` gathers, einsums and small-axis
        reductions. Same answers up to the rounding of the 2-term dot products."""
        L, R = batch.L, batch.R
        S = self._subsets(R, 2)
        I, J = S[:, 0], S[:, 1]
        C = S.shape[0]
        status = np.empty(L, dtype=np.int8)
        x_out = np.empty((L, 2))
        v_out = np.empty(L)
        act = np.empty((L, 2), dtype=np.intp)
        step = max(1, _P2_CHUNK_PLANE // C)  # (step, C) planes stay cache-resident
        ar = np.arange(min(L, step))
        for s0 in range(0, L, step):
            sl = slice(s0, min(L, s0 + step))
            n = sl.stop - sl.start
            G, h, c = batch.G[sl], batch.h[sl], batch.c[sl]
            g0, g1 = G[:, :, 0], G[:, :, 1]  # (n, R)
            rmax = np.maximum(np.maximum(np.abs(g0), np.abs(g1)), 1e-300)
            a, b, hi = g0[:, I], g1[:, I], h[:, I]  # (n, C): first row of each pair
            cc, d, hj = g0[:, J], g1[:, J], h[:, J]  # second row
            det = a * d - b * cc
            ok = np.abs(det) > 1e-13 * (rmax[:, I] * rmax[:, J])
            dd = np.where(ok, det, 1.0)
            x0 = (d * hi - b * hj) / dd
            x1 = (a * hj - cc * hi) / dd
            feas = ok & np.isfinite(x0) & np.isfinite(x1)
            bound = h + self.feas_tol * (1.0 + np.abs(h))  # (n, R)
            for k in range(R):
                feas &= g0[:, k, None] * x0 + g1[:, k, None] * x1 <= bound[:, k, None]
            obj = c[:, 0, None] * x0 + c[:, 1, None] * x1
            obj = np.where(feas, obj, -np.inf)
            best = np.argmax(obj, axis=1)
            idx = ar[:n]
            any_feas = feas.any(axis=1)
            status[sl] = np.where(any_feas, int(LPStatus.OPTIMAL), int(LPStatus.INFEASIBLE))
            x_out[sl, 0] = np.where(any_feas, x0[idx, best], np.nan)
            x_out[sl, 1] = np.where(any_feas, x1[idx, best], np.nan)
            v_out[sl] = np.where(any_feas, obj[idx, best], np.nan)
            act[sl] = np.where(any_feas[:, None], S[best], -1)
        return LPResult(status, x_out, v_out, act)

    def _solve_general(self, batch: LPBatch) -> LPResult:
        L, R, p = batch.L, batch.R, batch.p
        status = np.full(L, int(LPStatus.INFEASIBLE), dtype=np.int8)
        x_out = np.full((L, p), np.nan)
        v_out = np.full(L, np.nan)
        act = np.full((L, p), -1, dtype=np.intp)
        if L == 0:
            return LPResult(status, x_out, v_out, act)
        if R < p:
            status[:] = int(LPStatus.UNBOUNDED)
            return LPResult(status, x_out, v_out, act)
        S = self._subsets(R, p)
        C = S.shape[0]
        step = max(1, _CHUNK_ELEMS // max(1, C * R))
        for s0 in range(0, L, step):
            sl = slice(s0, min(L, s0 + step))
            G, h, c = batch.G[sl], batch.h[sl], batch.c[sl]
            M = G[:, S, :]  # (l, C, p, p)
            r = h[:, S]  # (l, C, p)
            x, ok = _solve_small(M, r, tol=1e-13)
            lhs = np.einsum("lrp,lcp->lcr", G, x)
            slack_tol = self.feas_tol * (1.0 + np.abs(h))[:, None, :]
            feas = ok & np.all(lhs <= h[:, None, :] + slack_tol, axis=-1) & np.all(np.isfinite(x), axis=-1)
            obj = np.einsum("lp,lcp->lc", c, x)
            obj = np.where(feas, obj, -np.inf)
            best = np.argmax(obj, axis=1)
            any_feas = feas.any(axis=1)
            idx = np.arange(best.shape[0])
            xb = x[idx, best]
            status[sl] = np.where(any_feas, int(LPStatus.OPTIMAL), int(LPStatus.INFEASIBLE))
            x_out[sl] = np.where(any_feas[:, None], xb, np.nan)
            v_out[sl] = np.where(any_feas, obj[idx, best], np.nan)
            act[sl] = np.where(any_feas[:, None], S[best], -1)
        return LPResult(status, x_out, v_out, act)


# ----------------------------------------------------------------------------- clarabel
class ClarabelBackend:
    """One direct Clarabel solve per LP (naive baseline)."""

    name = "clarabel"

    def __init__(self) -> None:
        try:
            import clarabel
            from scipy import sparse
        except ImportError as e:  # pragma: no cover - clarabel is a core dependency
            raise MissingDependencyError("clarabel", purpose="the Clarabel LP backend") from e
        self._clarabel = clarabel
        self._sparse = sparse
        st = clarabel.DefaultSettings()
        st.verbose = False
        self._settings = st

    def solve(self, batch: LPBatch) -> LPResult:
        """Solve the LPs one Clarabel call each (the naive baseline)."""
        cl, sp = self._clarabel, self._sparse
        L, p = batch.L, batch.p
        status = np.full(L, int(LPStatus.ERROR), dtype=np.int8)
        x_out = np.full((L, p), np.nan)
        v_out = np.full(L, np.nan)
        P = sp.csc_matrix((p, p))
        for l in range(L):
            try:
                solver = cl.DefaultSolver(P, -batch.c[l], sp.csc_matrix(batch.G[l]), batch.h[l],
                                          [cl.NonnegativeConeT(batch.R)], self._settings)
                sol = solver.solve()
            except Exception:  # noqa: BLE001 - any solver failure is an ERROR status, never a verdict
                continue
            st = clarabel_status(sol.status)
            status[l] = int(st)
            if st is LPStatus.OPTIMAL:
                x_out[l] = np.asarray(sol.x)
                v_out[l] = float(batch.c[l] @ x_out[l])
        return LPResult(status, x_out, v_out)


def solve_block_diagonal(batch: LPBatch) -> LPResult:
    """Solve all LPs of a batch in ONE Clarabel call on the block-diagonal LP.

    The blocks share no variable, so the stacked LP is feasible and bounded exactly when every
    block is, and its optimum is the optimum of every block. Meant for LPs known to be feasible
    and bounded (the capped dual LPs of the ABSENT side) whose enumeration would be
    combinatorial (``C(R, p)`` large): one sparse interior-point solve instead of ``L`` Python
    calls. If the stacked solve is not OPTIMAL every block gets its status (a proposal only).
    """
    try:
        import clarabel
        from scipy import sparse
    except ImportError as e:  # pragma: no cover - clarabel is a core dependency
        raise MissingDependencyError("clarabel", purpose="the Clarabel LP backend") from e
    L, R, p = batch.L, batch.R, batch.p
    status = np.full(L, int(LPStatus.ERROR), dtype=np.int8)
    x_out = np.full((L, p), np.nan)
    v_out = np.full(L, np.nan)
    if L == 0:
        return LPResult(status, x_out, v_out)
    rows = (np.arange(L)[:, None, None] * R + np.arange(R)[None, :, None]) + np.zeros((1, 1, p), dtype=np.intp)
    cols = (np.arange(L)[:, None, None] * p + np.arange(p)[None, None, :]) + np.zeros((1, R, 1), dtype=np.intp)
    nz = batch.G != 0
    A = sparse.csc_matrix((batch.G[nz], (rows[nz], cols[nz])), shape=(L * R, L * p))
    st = clarabel.DefaultSettings()
    st.verbose = False
    try:
        sol = clarabel.DefaultSolver(sparse.csc_matrix((L * p, L * p)), -batch.c.reshape(-1), A,
                                     batch.h.reshape(-1), [clarabel.NonnegativeConeT(L * R)], st).solve()
    except Exception:  # noqa: BLE001 - any solver failure is an ERROR status, never a verdict
        return LPResult(status, x_out, v_out)
    code = clarabel_status(sol.status)
    status[:] = int(code)
    if code is LPStatus.OPTIMAL:
        x_out = np.asarray(sol.x, dtype=np.float64).reshape(L, p)
        v_out = np.einsum("lp,lp->l", batch.c, x_out)
    return LPResult(status, x_out, v_out)


# ----------------------------------------------------------------------------- cvxpy
class CvxpyBackend:
    """One cvxpy problem per LP, solved by Clarabel (the reference oracle)."""

    name = "cvxpy"

    def __init__(self, solver: str = "CLARABEL") -> None:
        try:
            import cvxpy
        except ImportError as e:  # pragma: no cover
            raise MissingDependencyError("cvxpy", purpose="the cvxpy LP backend") from e
        self._cp = cvxpy
        self.solver = solver

    def solve(self, batch: LPBatch) -> LPResult:
        """Solve the LPs one cvxpy problem each (a cross-check)."""
        cp = self._cp
        L, p = batch.L, batch.p
        status = np.full(L, int(LPStatus.ERROR), dtype=np.int8)
        x_out = np.full((L, p), np.nan)
        v_out = np.full(L, np.nan)
        smap = {
            cp.OPTIMAL: LPStatus.OPTIMAL,
            cp.INFEASIBLE: LPStatus.INFEASIBLE,
            cp.UNBOUNDED: LPStatus.UNBOUNDED,
            cp.OPTIMAL_INACCURATE: LPStatus.INACCURATE,
            cp.INFEASIBLE_INACCURATE: LPStatus.INACCURATE,
            cp.UNBOUNDED_INACCURATE: LPStatus.INACCURATE,
        }
        for l in range(L):
            x = cp.Variable(p)
            prob = cp.Problem(cp.Maximize(batch.c[l] @ x), [batch.G[l] @ x <= batch.h[l]])
            try:
                prob.solve(solver=self.solver)
            except cp.error.SolverError:
                continue
            st = smap.get(prob.status, LPStatus.ERROR)
            status[l] = int(st)
            if st is LPStatus.OPTIMAL and x.value is not None:
                x_out[l] = np.asarray(x.value, dtype=float)
                v_out[l] = float(batch.c[l] @ x_out[l])
            elif st is LPStatus.OPTIMAL:
                status[l] = int(LPStatus.ERROR)
        return LPResult(status, x_out, v_out)


def get_backend(backend: object) -> LPBackend:
    """Resolve ``"enumeration" | "clarabel" | "cvxpy"`` or pass a backend object through."""
    if isinstance(backend, str):
        table = {"enumeration": EnumerationBackend, "clarabel": ClarabelBackend, "cvxpy": CvxpyBackend}
        if backend not in table:
            raise OptionError(f"unknown LP backend {backend!r}; expected one of {sorted(table)}")
        return table[backend]()
    if not hasattr(backend, "solve"):
        raise DimensionError(f"LP backend must have a solve(batch) method, got {type(backend).__name__}")
    return backend  # type: ignore[return-value]
