"""Oracles of a campaign, independent of the engine under test: the HiGHS vertex-LP oracle (ABSENT), the
batched rigorous re-verification of CERTAIN controls, and the enclosure-aware violation test."""

from __future__ import annotations

import functools
import math
import threading
from typing import Any

import numpy as np

from prts_verify.dynamics.affine import AffineModel
from prts_verify.geometry import Polytope
from prts_verify.numeric import LINPROG_ACCEPT_TOL
from prts_verify.reach import (
    Certificate,
    ControlSet,
)
from prts_verify.reach.certificates import check_controls_float
from prts_verify.reach.rows import flatten


# ----------------------------------------------------------------------------- oracles
def _oracle_lp(cell: Polytope, facet: int, model: AffineModel, U: ControlSet, j: int
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """The oracle's LP at vertex ``j``: ``max obj @ u + const`` s.t. ``A_ub u <= b_ub``."""
    v = cell.vertices_float[j]
    N = cell.A_float
    A, B, c = np.asarray(model.A), np.asarray(model.B), np.asarray(model.c)
    drift = A @ v + c
    rows = [i for i in cell.W[j] if i != facet]
    A_ub = [N[i] @ B for i in rows]
    b_ub = [-(N[i] @ drift) for i in rows]
    H, h = U.H_float, U.h_float
    A_ub = np.vstack([np.asarray(A_ub).reshape(-1, B.shape[1]), H])
    b_ub = np.concatenate([np.asarray(b_ub, dtype=float), h])
    return N[facet] @ B, A_ub, b_ub, float(N[facet] @ drift)


def _oracle_margin(obj: np.ndarray, x: np.ndarray, const: float) -> float:
    val = float(obj @ x + const)
    scale = 1.0 + float(np.abs(obj).sum() * np.abs(x).max(initial=0.0) + abs(const))
    return val / scale


_INFEASIBLE = np.zeros(0)


class _HighsOracle:
    """``scipy.optimize.linprog(method="highs")`` for the oracle LP without its per-call
    option checking, on the public ``highspy`` API (a dependency of cvxpy, so installed with
    the package): linprog's options (presolve on, dual simplex, no output), the same
    column-wise model, and linprog's acceptance test of an optimal solution. Only an optimal
    accepted solution or HiGHS's "infeasible" (linprog's status 2) is answered here; every
    other outcome returns None and the caller asks ``linprog`` itself (so the rare statuses and
    NaN stay linprog's). One solver per thread, cleared before each LP, so no basis carries
    over from one LP to the next. ``tests/campaigns/test_campaign_speed.py`` compares the margins
    with :func:`_oracle_vertex_margin` bit for bit (highspy and scipy may bundle different
    HiGHS releases; the test is what makes them interchangeable here)."""

    def __init__(self) -> None:
        import highspy
        from scipy.sparse import csc_array

        class _QuietHighs(highspy.Highs):
            def enableCallbacks(self) -> None:
                # Highs() enables its callbacks while constructing, and HiGHS writes its
                # banner to the C stdout then unless output is already off: the CLI's
                # stdout (and a piped JSON) would carry it.
                self.silent()
                super().enableCallbacks()

        self._hp, self._csc, self._new = highspy, csc_array, _QuietHighs
        self._local = threading.local()

    def _solver(self) -> Any:
        hs = getattr(self._local, "highs", None)
        if hs is None:
            hs = self._new()
            hs.setOptionValue("presolve", "on")
            hs.setOptionValue("simplex_strategy", 1)  # kSimplexStrategyDual, as linprog asks
            self._local.highs = hs
        hs.clearSolver()
        return hs

    def solve(self, obj: np.ndarray, A_ub: np.ndarray, b_ub: np.ndarray) -> np.ndarray | None:
        """The optimal ``x`` of ``max obj @ u`` s.t. ``A_ub u <= b_ub`` as linprog returns it,
        ``_INFEASIBLE`` where linprog reports status 2, else None (ask linprog)."""
        hp = self._hp
        inf = float(hp.kHighsInf)
        A = self._csc(np.asarray(A_ub, dtype=np.float64))
        rhs = np.asarray(b_ub, dtype=np.float64).copy()
        n, mrows = A.shape[1], rhs.size
        rhs[np.isinf(rhs)] = np.sign(rhs[np.isinf(rhs)]) * inf
        lp = hp.HighsLp()
        lp.num_col_ = n
        lp.num_row_ = mrows
        lp.a_matrix_.num_col_ = n
        lp.a_matrix_.num_row_ = mrows
        lp.a_matrix_.format_ = hp.MatrixFormat.kColwise
        lp.col_cost_ = -np.asarray(obj, dtype=np.float64)
        lp.col_lower_ = np.full(n, -inf)
        lp.col_upper_ = np.full(n, inf)
        lp.row_lower_ = np.full(mrows, -inf)
        lp.row_upper_ = rhs
        lp.a_matrix_.start_ = A.indptr
        lp.a_matrix_.index_ = A.indices
        lp.a_matrix_.value_ = A.data
        hs = self._solver()
        if hs.passModel(lp) == hp.HighsStatus.kError or hs.run() == hp.HighsStatus.kError:
            return None
        status = hs.getModelStatus()
        if status == hp.HighsModelStatus.kInfeasible:  # linprog: status 2, no x
            return _INFEASIBLE
        if status != hp.HighsModelStatus.kOptimal:
            return None
        sol = hs.getSolution()
        x = np.array(sol.col_value, dtype=np.float64)
        slack = rhs - np.asarray(sol.row_value, dtype=np.float64)
        # linprog's _check_result turns an optimal solution with a NaN or a row violated by
        # more than its tolerance into status 4; those go back to linprog
        if np.isnan(x).any() or np.isnan(slack).any() or (slack < -LINPROG_ACCEPT_TOL).any():
            return None
        if math.isnan(hs.getInfo().objective_function_value):
            return None
        return x


@functools.lru_cache(maxsize=1)
def _fast_highs() -> _HighsOracle | None:
    try:
        return _HighsOracle()
    except ImportError:  # no highspy: linprog answers every LP
        return None


def _oracle_vertex_margin_fast(cell: Polytope, facet: int, model: AffineModel, U: ControlSet, j: int) -> float:
    """:func:`_oracle_vertex_margin` with the optimal case through :class:`_HighsOracle`."""
    fast = _fast_highs()
    if fast is not None:
        obj, A_ub, b_ub, const = _oracle_lp(cell, facet, model, U, j)
        x = fast.solve(obj, A_ub, b_ub)
        if x is _INFEASIBLE:  # as in _oracle_vertex_margin: the vertex system is infeasible too
            return -math.inf
        if x is not None:
            return _oracle_margin(obj, x, const)
    return _oracle_vertex_margin(cell, facet, model, U, j)


def _oracle_vertex_margin(cell: Polytope, facet: int, model: AffineModel, U: ControlSet, j: int) -> float:
    """Independent LP oracle (scipy HiGHS): max of the strict row at vertex ``j`` over the
    non-strict rows and ``P_u`` of the TRUE model, relative to the row size (NaN if it failed)."""
    from scipy.optimize import linprog

    obj, A_ub, b_ub, const = _oracle_lp(cell, facet, model, U, j)
    res = linprog(-obj, A_ub=A_ub, b_ub=b_ub, bounds=[(None, None)] * obj.shape[0], method="highs")
    if res.status == 2:  # the non-strict rows and P_u are infeasible: the vertex system is too
        return -math.inf
    if res.status != 0:
        return math.nan
    val = float(obj @ res.x + const)
    scale = 1.0 + float(np.abs(obj).sum() * np.abs(res.x).max(initial=0.0) + abs(const))
    return val / scale


# ----------------------------------------------------------------------------- batched checks
def _verify_controls_float_batch(certs: list[Certificate], U: ControlSet) -> list[bool]:
    """``[c.verify(exact=False) for c in certs]`` (vertex-controls certificates sharing ``U``)
    with one :func:`flatten` and one :func:`check_controls_float` per row count for all of them.

    Every vertex system is checked by the same elementwise float operations as in
    ``Certificate.verify`` (the rigorous sums run along the term axis, per system), so each
    result is the per-certificate one; certificates that ``verify`` sends elsewhere are left to
    it: inexact normals or ``P_u`` (the exact check), and cells with off-grid vertices (whose
    vertex error term ``verify`` adds per certificate). tests/campaigns/test_campaign_speed.py
    compares the two on every certificate of a campaign."""
    out: list[bool | None] = [None] * len(certs)
    batch = []
    for q, c in enumerate(certs):
        cell = c.problem.cell
        if cell.normals_exact and c.problem.P_u.float_exact and not np.any(cell.vertex_error):
            batch.append(q)
        else:
            out[q] = c.verify(exact=False)
    if batch:
        probs = [certs[q].problem for q in batch]
        good = np.ones(len(batch), dtype=bool)
        for rows in flatten(probs).values():
            u = np.stack([certs[batch[i]].controls[jj] for i, jj in zip(rows.job.tolist(), rows.j.tolist())])
            ok, _ = check_controls_float(rows, u, U)
            good[rows.job[~ok]] = False
        for i, q in enumerate(batch):
            out[q] = bool(good[i])
    return [bool(x) for x in out]


def _fails_for_every_model(cell: Polytope, facet: int, model: AffineModel, U: ControlSet, controls: Any) -> bool:
    """Whether the vertex controls violate the conditions for EVERY model within the truth's
    enclosure radius (exact rows of the float truth, widened by ``||n|| mu(v)``). Without an
    enclosure the float truth is the truth (a plain exact check)."""
    from fractions import Fraction

    from prts_verify.reach.conditions import CellGeometry, EdgeProblem, Side

    geom = CellGeometry.of(cell)
    enc = getattr(model, "enclosure", None)
    mu = np.zeros(geom.M) if enc is None else enc.radius(geom.vertices_float, U.abs_max_upper, v_err=geom.vertex_error)
    plain = AffineModel(model.A, model.B, model.c, x_e=model.x_e, source=model.source)
    mu.setflags(write=False)
    prob = EdgeProblem(geom, int(facet), plain, U, 0.0, mu, 0.0)
    C = np.asarray(controls, dtype=np.float64)
    for j in range(geom.M):
        uq = tuple(Fraction(float(x)) for x in C[j])
        if not U.contains_exact(uq):
            return True
        g, r = prob.row_affine_exact(j, int(facet), Side.EXPANDED, None)
        if not sum((a * x for a, x in zip(g, uq)), Fraction(0)) + r > 0:
            return True
        for i in prob.nonstrict_facets(j):
            g, r = prob.row_affine_exact(j, i, Side.EXPANDED, None)
            if sum((a * x for a, x in zip(g, uq)), Fraction(0)) + r > 0:
                return True
    return False
