"""The LP and SOCP solvers behind the adapter: the only module that imports clarabel or cvxpy.

:class:`ClarabelBackend`
    One direct Clarabel call per LP (the honest naive baseline).
:func:`solve_block_diagonal`
    All LPs of a batch in one Clarabel call (the ABSENT side's capped dual LPs).
:class:`CvxpyBackend`
    One cvxpy model per LP, solved by Clarabel (the reference oracle of the tests).
:func:`solve_socp`
    One Clarabel SOCP (the Euclidean-norm form of Prop. 1).

Every answer is a proposal; a solver exception becomes the status ERROR, never a verdict.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from prts_verify.errors import MissingDependencyError
from prts_verify.reach.lp.batch import LPBatch, LPResult, LPStatus

__all__ = ["ClarabelBackend", "CvxpyBackend", "clarabel_status", "solve_block_diagonal", "solve_socp"]

_CLARABEL_STATUS: dict | None = None


def clarabel_status(status: object) -> LPStatus:
    """Clarabel's ``SolverStatus`` in the small vocabulary of :class:`LPStatus` (the one map:
    ``Solved`` is OPTIMAL, the ``Almost*`` answers are INACCURATE and never used, anything
    unknown is ERROR).

    Parameters
    ----------
    status : clarabel.SolverStatus
        The ``status`` of a Clarabel solution (LP or SOCP); any other value maps to ERROR.
    """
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
        """Solve the LPs of ``batch`` (an :class:`LPBatch`) one Clarabel call each (the naive
        baseline); a solver exception gives that LP the status ERROR. No ``active`` rows."""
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
    """One cvxpy problem per LP, solved by Clarabel (the reference oracle).

    Parameters
    ----------
    solver : str
        The cvxpy solver name passed to ``Problem.solve`` (``"CLARABEL"`` by default; any
        installed LP-capable cvxpy solver works as a cross-check).
    """

    name = "cvxpy"

    def __init__(self, solver: str = "CLARABEL") -> None:
        try:
            import cvxpy
        except ImportError as e:  # pragma: no cover
            raise MissingDependencyError("cvxpy", purpose="the cvxpy LP backend") from e
        self._cp = cvxpy
        self.solver = solver

    def solve(self, batch: LPBatch) -> LPResult:
        """Solve the LPs of ``batch`` (an :class:`LPBatch`) one cvxpy problem each (a
        cross-check); cvxpy's statuses map into :class:`LPStatus`, a ``SolverError`` or an
        OPTIMAL answer without a value gives ERROR. No ``active`` rows."""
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


def solve_socp(q: np.ndarray, A: Any, b: np.ndarray, n_lin: int, soc_dims: list[int]
               ) -> tuple[LPStatus, np.ndarray | None]:
    """One Clarabel call: minimize ``q^T x`` s.t. ``b - A x`` in ``R_+^{n_lin} x Q^{d_1} x ...``.

    Returns ``(status, x)``: the :class:`~prts_verify.reach.lp.LPStatus` of the answer (the
    one Clarabel status map, :func:`~prts_verify.reach.lp.clarabel_status`) and ``x`` (None
    unless OPTIMAL). A proposal only: the caller checks it exactly.

    Parameters
    ----------
    q : (N,) float array
        The objective.
    A : (K, N) array or sparse matrix
        The constraint matrix: first the ``n_lin`` linear rows, then the cone blocks in order.
    b : (K,) float array
        The right-hand side.
    n_lin : int
        Number of rows in the nonnegative cone (``b - A x >= 0``).
    soc_dims : list of int
        Dimensions ``d_1, d_2, ...`` of the second-order cones that follow (``m + 1`` per
        vertex for ``(s, u)``, ``s >= ||u||_2``); their total with ``n_lin`` is ``K``.
    """
    try:
        import clarabel
        from scipy import sparse
    except ImportError as e:  # pragma: no cover - clarabel is a core dependency
        raise MissingDependencyError("clarabel", purpose="the SOCP form of Prop. 1") from e
    st = clarabel.DefaultSettings()
    st.verbose = False
    nx = q.shape[0]
    cones = [clarabel.NonnegativeConeT(n_lin)] + [clarabel.SecondOrderConeT(d) for d in soc_dims]
    try:
        sol = clarabel.DefaultSolver(sparse.csc_matrix((nx, nx)), q, sparse.csc_matrix(A), b, cones, st).solve()
    except Exception:  # noqa: BLE001 - any solver failure is UNCERTAIN, never a verdict
        return LPStatus.ERROR, None
    status = clarabel_status(sol.status)
    return status, (np.asarray(sol.x, dtype=np.float64) if status is LPStatus.OPTIMAL else None)
