"""The CERTAIN side of the engine: vertex-control proposals and their rigorous checks.

For every vertex system, maximize the narrowed strict row (Prop. 1, eq. (narrow ineq); for an
own model conditions (1a)-(2b)) over the non-strict rows and ``P_u``, both tightened by
``LP_TIGHTEN`` (relative to the row size) so that the float optimum satisfies them exactly and
not just to solver tolerance. With ``eps_B > 0`` the narrowed set is the union over the ``2^m``
closed sign orthants of linear pieces (``|u| = sigma * u`` there), solved either piecewise
(``"orthant"``) or as the single LP in ``(u, t)``, ``t >= |u|`` (``"t"``;
docs/specification.md#erratum-5 says they are equal, and the tests check it). A proposed control
counts only once :func:`~prts_verify.reach.certificates.check_controls_float` (or, near zero, the
exact check in rationals) has verified it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from prts_verify.reach.certificates import check_controls_float, vertex_control_exact
from prts_verify.reach.conditions import ControlSet, EdgeProblem, Side
from prts_verify.reach.lp import LPBackend, LPBatch, LPStatus
from prts_verify.reach.rows import VertexRows

__all__ = ["ControlProposals", "propose_vertex_controls"]


@dataclass(frozen=True, eq=False)
class ControlProposals:
    """The CERTAIN side's evidence at vertex level (``Ntot`` vertex systems of ``N`` problems).

    ``U`` (Ntot, m) proposed controls, ``marg`` (Ntot,) their proposed narrowed slack,
    ``lower`` (Ntot,) the rigorous lower bound of the slack where the control verified (else
    -inf), ``vok`` where it verified, ``vbad`` where the proposal LP had solver trouble,
    ``eps_pos`` (N,) problems with a B-perturbation, ``perturbed`` (N,) problems with any
    perturbation (``eps_B``, ``delta`` or ``rho`` at some vertex); ``narrowed`` keeps, per row count, the
    narrowed LP's answer for the ABSENT side to reuse (:func:`prts_verify.reach.absent.refute_vertices`).
    """

    U: np.ndarray
    marg: np.ndarray
    lower: np.ndarray
    vok: np.ndarray
    vbad: np.ndarray
    eps_pos: np.ndarray
    narrowed: dict
    perturbed: np.ndarray

    def certain(self, off: np.ndarray) -> np.ndarray:
        """(N,) problems whose every vertex control verified (``off``: the vertex offsets)."""
        N = off.shape[0] - 1
        return np.logical_and.reduceat(self.vok, off[:-1]) if N else np.zeros(0, dtype=bool)


def propose_vertex_controls(blocks: dict[int, VertexRows], off: np.ndarray, P_u: ControlSet, be: LPBackend, *,
                            formulation: str, tighten: float, exact_fallback: bool,
                            problem_of: Callable[[int], EdgeProblem], reuse: bool) -> ControlProposals:
    """Propose a control at every vertex system of ``blocks`` and check it rigorously.

    Parameters
    ----------
    blocks : dict of int to VertexRows
        The vertex systems, keyed by their number of non-strict rows.
    off : (N+1,) int array
        Offsets of each problem's vertices in the vertex-level arrays.
    P_u : ControlSet
        The control set.
    be : LPBackend
        The proposal LP solver (verified, never trusted).
    formulation : {"orthant", "t"}
        How the narrowed union over sign orthants is solved.
    tighten : float
        Relative tightening of the non-strict rows and ``P_u`` in the proposal LPs.
    exact_fallback : bool
        Re-check in rationals a positive proposal the rigorous float check cannot confirm.
    problem_of : callable
        ``problem_of(k)`` -> the :class:`EdgeProblem` of problem ``k`` (exact re-checks only).
    reuse : bool
        Keep the narrowed LP's answers for the ABSENT side (``ControlProposals.narrowed``).
    """
    m = P_u.m
    N, Ntot = off.shape[0] - 1, int(off[-1])
    m = P_u.m
    U = np.full((Ntot, m), np.nan)
    marg = np.full(Ntot, -np.inf)
    lower = np.full(Ntot, -np.inf)
    vok = np.zeros(Ntot, dtype=bool)
    vbad = np.zeros(Ntot, dtype=bool)
    eps_pos = np.zeros(N, dtype=bool)
    perturbed = np.zeros(N, dtype=bool)
    # own-model reuse: where eps_B = rho = 0 the narrowed and expanded rows have the same
    # coefficients a, g (only the right-hand sides differ: by LP_TIGHTEN and by 2 ||n|| delta,
    # delta being the model enclosure of a true linearization), so the narrowed LP's optimal
    # vertex proposes the Farkas multipliers of the ABSENT side (see _refute_piece)
    nar: dict[int, tuple] = {}
    for R_b, rows in blocks.items():
        eps_pos[rows.job] = rows.eps > 0
        np.logical_or.at(perturbed, rows.job, (rows.eps > 0) | (rows.delta > 0) | (rows.rho > 0))
        u, mg, bad, nres = _propose_narrowed(rows, P_u, be, formulation, tighten)
        if reuse and nres is not None and nres[0].active is not None:
            nar[R_b] = (*nres, mg, (rows.eps == 0) & (rows.rho == 0))
        ok, lo = check_controls_float(rows, u, P_u)
        pos = off[rows.job] + rows.j
        if exact_fallback:
            for q in np.nonzero(~ok & (mg > 0) & np.all(np.isfinite(u), axis=1))[0]:
                val = vertex_control_exact(problem_of(int(rows.job[q])), int(rows.j[q]), u[q])
                if val is not None:
                    ok[q] = True
                    lo[q] = np.nextafter(float(val), -np.inf)
        U[pos] = u
        marg[pos] = mg
        lower[pos] = np.where(ok, lo, -np.inf)
        vok[pos] = ok
        vbad[pos] = bad
    return ControlProposals(U, marg, lower, vok, vbad, eps_pos, nar, perturbed)


def _tightening(g: np.ndarray, rg: np.ndarray, tighten: float) -> np.ndarray:
    return tighten * (1.0 + np.abs(g).sum(axis=-1) + np.abs(rg))


def _bad_status(status: np.ndarray) -> np.ndarray:
    """Where a proposal LP's status means "no trustworthy answer" (UNBOUNDED, INACCURATE, ERROR):
    three comparisons instead of ``np.isin``, whose sorting setup dominates on these small batches."""
    return (status == int(LPStatus.UNBOUNDED)) | (status == int(LPStatus.INACCURATE)) | (status == int(LPStatus.ERROR))


def _propose_narrowed(rows: VertexRows, P_u: ControlSet, backend: LPBackend, formulation: str,
                      tighten: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple | None]:
    """Best narrowed proposal per vertex system: ``(u, margin, bad_status, lp)``; ``lp`` is the
    one narrowed LP's result and its coefficients ``(res, (a, r, g, rg))`` when the block has
    no B-perturbation (else None)."""
    Q, m = rows.Q, P_u.m
    best_u = np.full((Q, m), np.nan)
    best = np.full(Q, -np.inf)
    bad = np.zeros(Q, dtype=bool)
    perturbed = bool(np.any(rows.eps > 0))
    if perturbed and formulation == "t":
        a, r, g, rg = rows.coefficients(Side.NARROWED, None)
        dom = P_u.tightened_rows(tighten, None)
        if dom is None:
            return best_u, best, bad, None
        D, d = dom
        I = np.eye(m)
        ones = np.ones(m)
        kap_e = (rows.nbe * rows.eps)[:, None] * ones  # (Q, m)
        kap_s = (rows.nbs * rows.eps[:, None])[..., None] * ones  # (Q, R, m)
        c = np.concatenate([a, -kap_e], axis=1)
        G_ns = np.concatenate([g, kap_s], axis=2)
        h_ns = -rg - _tightening(np.concatenate([g, kap_s], axis=2), rg, tighten)
        fixed = np.concatenate([
            np.concatenate([I, -I], axis=1),
            np.concatenate([-I, -I], axis=1),
            np.concatenate([D, np.zeros_like(D)], axis=1),
        ])
        G = np.concatenate([G_ns, np.broadcast_to(fixed, (Q, *fixed.shape))], axis=1)
        h = np.concatenate([h_ns, np.broadcast_to(np.concatenate([np.zeros(2 * m), d]), (Q, 2 * m + d.shape[0]))],
                           axis=1)
        res = backend.solve(LPBatch(c, G, h))
        okst = res.status == int(LPStatus.OPTIMAL)
        bad |= _bad_status(res.status)
        marg = np.where(okst, res.value + r, -np.inf)
        best_u = np.where(okst[:, None], res.x[:, :m], np.nan)
        return best_u, marg, bad, None
    sigmas = list(P_u.signs) if perturbed else [None]
    single = None
    for sigma in sigmas:
        sarr = None if sigma is None else np.asarray(sigma, dtype=float)
        dom = P_u.tightened_rows(tighten, sigma)
        if dom is None:
            continue
        D, d = dom
        a, r, g, rg = rows.coefficients(Side.NARROWED, sarr)
        G = np.concatenate([g, np.broadcast_to(D, (Q, *D.shape))], axis=1)
        h = np.concatenate([-rg - _tightening(g, rg, tighten), np.broadcast_to(d, (Q, d.shape[0]))], axis=1)
        res = backend.solve(LPBatch(a, G, h))
        okst = res.status == int(LPStatus.OPTIMAL)
        bad |= _bad_status(res.status)
        marg = np.where(okst, res.value + r, -np.inf)
        upd = marg > best
        best = np.where(upd, marg, best)
        best_u = np.where(upd[:, None], res.x, best_u)
        single = (res, (a, r, g, rg)) if sigma is None else None
    return best_u, best, bad, single
