"""The batched decision engine: LP proposals for many vertex systems, then certificates.

Float proposes, exact disposes (docs/ARCHITECTURE.md#layers-and-style). For a list of
:class:`EdgeProblem` s, :func:`decide_rows` runs three steps, each in its own module:

1. **CERTAIN side** (:mod:`prts_verify.reach.certain`): for every vertex, a control proposed on
   the narrowed rows and checked rigorously; an edge is CERTAIN when every vertex control
   passes.
2. **ABSENT side** (:mod:`prts_verify.reach.absent`), for edges not CERTAIN: Farkas multipliers
   proposed for the expanded rows on every piece and checked; an edge is ABSENT when at some
   vertex every piece is refuted.
3. **Outcome** (:mod:`prts_verify.reach.outcome`): everything else is UNCERTAIN, with its
   :class:`~prts_verify.reach.outcome.UncertainReason`.

A near-zero float margin that fails the rigorous float check is re-checked exactly in
rationals (``exact_fallback``), so floating point never decides a close case either way.
Vertex systems whose numbers reach the float64 range are not decided (overflow screen).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from prts_verify.errors import DimensionError, OptionError
from prts_verify.numeric import LP_TIGHTEN, ROW_OVERFLOW_LIMIT
from prts_verify.reach.absent import refute_vertices
from prts_verify.reach.certain import propose_vertex_controls
from prts_verify.reach.conditions import ControlSet, EdgeProblem
from prts_verify.reach.lp import get_backend
from prts_verify.reach.outcome import BatchOutcome, Decision, settle
from prts_verify.reach.rows import VertexRows, flatten

__all__ = ["decide", "decide_rows"]

# Reuse the narrowed LP's optimal vertex on the ABSENT side where eps_B = delta = rho = 0
# (prts_verify.reach.absent). Off: the expanded primal LP is solved as before (tests compare).
_REUSE_NARROWED = True


def _overflowing(rows: VertexRows) -> np.ndarray:
    """(Q,) vertex systems with a non-finite or near-overflow model, vertex or perturbation."""
    lim = ROW_OVERFLOW_LIMIT
    with np.errstate(all="ignore"):
        # one cheap global bound first: with every factor below these maxima no row can overflow
        mA, mB, mc, mv = (float(np.max(np.abs(x), initial=0.0)) for x in (rows.A, rows.B, rows.c, rows.v))
        mp = max(float(np.max(rows.delta, initial=0.0)), float(np.max(rows.eps, initial=0.0)),
                 float(np.max(rows.rho, initial=0.0)))
        n = rows.v.shape[1] if rows.v.ndim == 2 else 1
        if max(mA, mB, mc, mv, mp) <= lim and n * mA * mv + mc <= lim:
            return np.zeros(rows.Q, dtype=bool)
        big = ~(np.abs(rows.A) <= lim).all(axis=(1, 2)) | ~(np.abs(rows.B) <= lim).all(axis=(1, 2))
        big |= ~(np.abs(rows.c) <= lim).all(axis=1) | ~(np.abs(rows.v) <= lim).all(axis=1)
        big |= ~(np.abs(rows.delta) <= lim) | ~(np.abs(rows.eps) <= lim) | ~(np.abs(rows.rho) <= lim)
        # the row values themselves (n^T (A v + c) and n^T B): a sum of products of bounded factors
        Avc = np.abs(np.einsum("qkl,ql->qk", np.abs(rows.A), np.abs(rows.v))) + np.abs(rows.c)
        big |= ~(Avc <= lim).all(axis=1)
    return big


def decide_rows(
    blocks: dict[int, VertexRows],
    Ms: np.ndarray,
    P_u: ControlSet,
    problem_of: Callable[[int], EdgeProblem],
    *,
    backend: object = "enumeration",
    formulation: str = "orthant",
    exact_fallback: bool = True,
    tighten: float = LP_TIGHTEN,
    absent: bool = True,
) -> BatchOutcome:
    """The engine on already flattened rows (see :func:`decide`); ``problem_of(k)`` builds the
    :class:`EdgeProblem` of problem ``k`` for the (rare) exact re-checks.

    Parameters
    ----------
    blocks : dict of int to VertexRows
        The vertex systems of the ``N`` problems, keyed by their number ``R`` of non-strict
        rows (:func:`~prts_verify.reach.rows.flatten`,
        :func:`~prts_verify.reach.structured.rows_from_table`); ``rows.job`` indexes the
        problems, ``rows.j`` the vertex.
    Ms : (N,) int array
        Number of vertices ``M`` of each problem's cell (a problem is CERTAIN only when all its
        ``M`` vertex systems are).
    P_u : ControlSet
        The control set shared by every problem.
    problem_of : callable
        ``problem_of(k)`` -> the :class:`EdgeProblem` of problem ``k`` (exact re-checks only).
    backend, formulation, exact_fallback, tighten, absent
        As for :func:`decide`: the proposal LP solver (verified, never trusted); ``"orthant"``
        or ``"t"`` for the narrowed union of Prop. 1 (docs/specification.md#erratum-5); whether to re-check in
        rationals what the rigorous float path cannot decide; the relative tightening of the
        non-strict rows and ``P_u`` in the proposal LPs; whether to try Prop. 2 (ABSENT).

    Returns
    -------
    BatchOutcome
        Classes, margins, reasons and deferred certificates of the ``N`` problems.

    Notes
    -----
    Paper: conditions (1a)-(2b), Prop. 1 (narrow ineq), Prop. 2 (expand ineq), corrected as in
    docs/specification.md#erratum-2 and docs/specification.md#erratum-5.
    """
    if formulation not in ("orthant", "t"):
        raise OptionError(f"formulation must be 'orthant' or 't', got {formulation!r}")
    be = get_backend(backend)
    N = int(Ms.shape[0])
    # vertex systems whose numbers are near the float64 limit are not decided (OVERFLOW): drop
    # every vertex of such a problem before any LP sees it
    over = np.zeros(N, dtype=bool)
    for rows in blocks.values():
        over[rows.job[_overflowing(rows)]] = True
    if over.any():
        blocks = {R: rows.select(~over[rows.job]) for R, rows in blocks.items()}
        blocks = {R: rows for R, rows in blocks.items() if rows.Q}
    off = np.concatenate([[0], np.cumsum(Ms)]).astype(np.intp)
    controls = propose_vertex_controls(blocks, off, P_u, be, formulation=formulation, tighten=tighten,
                                       exact_fallback=exact_fallback, problem_of=problem_of, reuse=_REUSE_NARROWED)
    certain = controls.certain(off)
    Ntot = int(off[-1])
    if absent and not certain.all():
        refuted, upper, fbad, ys = refute_vertices(blocks, certain, off, P_u, be, problem_of=problem_of,
                                                   exact_fallback=exact_fallback, narrowed=controls.narrowed)
    else:
        refuted, upper, fbad, ys = np.zeros(Ntot, dtype=bool), np.full(Ntot, np.inf), np.zeros(Ntot, dtype=bool), {}
    return settle(P_u, Ms, off, controls, refuted, upper, fbad, ys, over)


def decide(
    problems: Sequence[EdgeProblem],
    *,
    backend: object = "enumeration",
    formulation: str = "orthant",
    exact_fallback: bool = True,
    tighten: float = LP_TIGHTEN,
    absent: bool = True,
) -> list[Decision]:
    """Classify every problem as CERTAIN / ABSENT / UNCERTAIN with certificates.

    Parameters
    ----------
    problems : sequence of EdgeProblem
        All must share one ``P_u`` object.
    backend : {"enumeration", "clarabel", "cvxpy"} or LPBackend
        Proposal solver (answers are verified, never trusted).
    formulation : {"orthant", "t"}
        How the narrowed union over sign orthants is solved (module docstring).
    exact_fallback : bool
        Re-check exactly in rationals what the rigorous float path cannot decide.
    tighten : float
        Relative tightening of non-strict rows and ``P_u`` in the proposal LPs.
    absent : bool
        Whether to try to prove absence for edges that are not CERTAIN.

    Returns
    -------
    list of Decision, one per problem.

    Notes
    -----
    Paper: conditions (1a)-(2b), Prop. 1 (narrow ineq), Prop. 2 (expand ineq), corrected as in
    docs/specification.md#erratum-2 and docs/specification.md#erratum-5.
    """
    if formulation not in ("orthant", "t"):
        raise OptionError(f"formulation must be 'orthant' or 't', got {formulation!r}")
    if not problems:
        return []
    P_u = problems[0].P_u
    if any(p.P_u is not P_u for p in problems):
        raise DimensionError("decide: all problems of one batch must share the same P_u object")
    Ms = np.array([p.cell.M for p in problems], dtype=np.intp)
    out = decide_rows(flatten(problems), Ms, P_u, problems.__getitem__, backend=backend, formulation=formulation,
                      exact_fallback=exact_fallback, tighten=tighten, absent=absent)
    return [out.decision(k, p) for k, p in enumerate(problems)]
