"""The batched decision engine: LP proposals for many vertex systems, then certificates.

Float proposes, exact disposes (STYLE.md). For a list of :class:`EdgeProblem` s:

1. **CERTAIN side** (narrowed rows). For every vertex, maximize the narrowed strict row over
   the non-strict rows and ``P_u``, both tightened by ``LP_TIGHTEN`` (relative to the row
   size) so that the float optimum satisfies them exactly and not just to solver tolerance.
   With ``eps_B > 0`` the narrowed set is the union over the ``2^m`` closed sign orthants of
   linear pieces (``|u| = sigma * u`` there), solved either piecewise (``formulation=
   "orthant"``) or as the single LP in ``(u, t)``, ``t >= |u|`` (``"t"``; SPEC erratum 5 says
   they are equal, and the tests check it). An edge is CERTAIN when every vertex control
   passes the rigorous check.
2. **ABSENT side** (expanded rows), for edges not CERTAIN. For every vertex and orthant piece,
   the dual LP :math:`\\min_{y \\ge 0} \\max_w (a - G^\\top y)^\\top w - y^\\top r_G` proposes
   Farkas multipliers (capped, so an infeasible non-strict part gives large multipliers and a
   very negative bound instead of an unbounded LP). An edge is ABSENT when at some vertex
   every piece's multipliers verify.
3. Everything else is UNCERTAIN, with the reason.

A near-zero float margin that fails the rigorous float check is re-checked exactly in
rationals (``exact_fallback``), so floating point never decides a close case either way.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from prts_verify.errors import DimensionError
from prts_verify.graph import EdgeClass
from prts_verify.numeric import LP_MARGIN_TOL, LP_TIGHTEN
from prts_verify.reach.certificates import (
    Certificate,
    CertificateKind,
    check_controls_float,
    check_farkas_float,
    farkas_piece_exact,
    vertex_control_exact,
)
from prts_verify.reach.conditions import ControlSet, EdgeProblem, Side
from prts_verify.reach.lp import LPBackend, LPBatch, LPStatus, get_backend
from prts_verify.reach.rows import VertexRows, flatten

__all__ = ["Decision", "decide"]

# Cap on the normalized Farkas multipliers of the dual LP (rows scaled to max-abs 1). Large
# enough that an infeasible non-strict part drives the bound far below zero, small enough to
# keep the dual LP well conditioned; the cap only limits what can be proved, never soundness.
_DUAL_CAP = 1e6


@dataclass(frozen=True, eq=False)
class Decision:
    """Engine outcome for one problem (wrapped into an ``EdgeVerdict`` by the callers).

    ``margin``: CERTAIN -- min over vertices of the proposed narrowed slack; ABSENT -- the
    rigorous upper bound (``<= 0``) of the expanded strict row at the refuting vertex;
    UNCERTAIN -- the min proposed narrowed slack (NaN if no proposal). ``slack_lower``: a
    rigorous lower bound of the narrowed strict row over all vertices (CERTAIN only; the
    ``c1`` of the time bound). ``vertex_margins``: proposed narrowed slack per vertex.
    """

    edge_class: EdgeClass
    certificate: Certificate | None
    margin: float
    slack_lower: float
    reason: str
    vertex_margins: np.ndarray


def _domain_rows(P_u: ControlSet, sigma: tuple[int, ...] | None, tighten: float) -> tuple[np.ndarray, np.ndarray] | None:
    """Float rows ``D u <= d`` of the tightened piece (P_u sides tightened, orthant sides not)."""
    m = P_u.m
    if P_u.is_box:
        lo = np.array([float(x) for x in P_u.lo])
        hi = np.array([float(x) for x in P_u.hi])
        tl = tighten * (1.0 + np.abs(lo))
        th = tighten * (1.0 + np.abs(hi))
        lo_t, hi_t = lo + tl, hi - th
        if sigma is not None:
            s = np.asarray(sigma)
            lo_t = np.where(s > 0, np.where(lo >= 0, lo_t, 0.0), lo_t)
            hi_t = np.where(s < 0, np.where(hi <= 0, hi_t, 0.0), hi_t)
        if np.any(lo_t > hi_t):
            return None
        D = np.concatenate([np.eye(m), -np.eye(m)])
        d = np.concatenate([hi_t, -lo_t])
        return D, d
    H, h = P_u.H_float, P_u.h_float
    d = h - tighten * (np.abs(H).sum(axis=1) + np.abs(h))
    D = H
    if sigma is not None:
        D = np.concatenate([H, -np.diag(np.asarray(sigma, dtype=float))])
        d = np.concatenate([d, np.zeros(m)])
    return D, d


def _tightening(g: np.ndarray, rg: np.ndarray, tighten: float) -> np.ndarray:
    return tighten * (1.0 + np.abs(g).sum(axis=-1) + np.abs(rg))


def _propose_narrowed(rows: VertexRows, P_u: ControlSet, backend: LPBackend, formulation: str,
                      tighten: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Best narrowed proposal per vertex system: ``(u, margin, bad_status)``."""
    Q, m = rows.Q, P_u.m
    best_u = np.full((Q, m), np.nan)
    best = np.full(Q, -np.inf)
    bad = np.zeros(Q, dtype=bool)
    perturbed = bool(np.any(rows.eps > 0))
    if perturbed and formulation == "t":
        a, r, g, rg = rows.coefficients(Side.NARROWED, None)
        dom = _domain_rows(P_u, None, tighten)
        if dom is None:
            return best_u, best, bad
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
        bad |= np.isin(res.status, [int(LPStatus.INACCURATE), int(LPStatus.ERROR), int(LPStatus.UNBOUNDED)])
        marg = np.where(okst, res.value + r, -np.inf)
        best_u = np.where(okst[:, None], res.x[:, :m], np.nan)
        return best_u, marg, bad
    sigmas = list(P_u.signs) if perturbed else [None]
    for sigma in sigmas:
        sarr = None if sigma is None else np.asarray(sigma, dtype=float)
        dom = _domain_rows(P_u, sigma, tighten)
        if dom is None:
            continue
        D, d = dom
        a, r, g, rg = rows.coefficients(Side.NARROWED, sarr)
        G = np.concatenate([g, np.broadcast_to(D, (Q, *D.shape))], axis=1)
        h = np.concatenate([-rg - _tightening(g, rg, tighten), np.broadcast_to(d, (Q, d.shape[0]))], axis=1)
        res = backend.solve(LPBatch(a, G, h))
        okst = res.status == int(LPStatus.OPTIMAL)
        bad |= np.isin(res.status, [int(LPStatus.INACCURATE), int(LPStatus.ERROR), int(LPStatus.UNBOUNDED)])
        marg = np.where(okst, res.value + r, -np.inf)
        upd = marg > best
        best = np.where(upd, marg, best)
        best_u = np.where(upd[:, None], res.x, best_u)
    return best_u, best, bad


def _expanded_may_be_infeasible(rows: VertexRows, sigma: tuple[int, ...] | None, P_u: ControlSet,
                                backend: LPBackend, tol: float) -> np.ndarray:
    """Cheap primal screen: False where the expanded system on this piece is clearly feasible
    (float margin above ``tol``), so no Farkas certificate can exist and the dual LP is skipped.
    Only a filter for speed -- it never creates a verdict."""
    sarr = None if sigma is None else np.asarray(sigma, dtype=float)
    dom = _domain_rows(P_u, sigma, 0.0)
    if dom is None:
        return np.zeros(rows.Q, dtype=bool)
    D, d = dom
    a, r, g, rg = rows.coefficients(Side.EXPANDED, sarr)
    Q = rows.Q
    G = np.concatenate([g, np.broadcast_to(D, (Q, *D.shape))], axis=1)
    h = np.concatenate([-rg, np.broadcast_to(d, (Q, d.shape[0]))], axis=1)
    res = backend.solve(LPBatch(a, G, h))
    clear = (res.status == int(LPStatus.OPTIMAL)) & (res.value + r > tol * (1.0 + np.abs(r)))
    return ~clear


def _propose_farkas(rows: VertexRows, sigma: tuple[int, ...] | None, W: np.ndarray,
                    backend: LPBackend) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Dual-LP multipliers per vertex system on one piece: ``(y, claimed_bound, bad_status)``."""
    Q, R = rows.Q, rows.R
    sarr = None if sigma is None else np.asarray(sigma, dtype=float)
    a, r, g, rg = rows.coefficients(Side.EXPANDED, sarr)
    aw = a @ W.T  # (Q, Nw)
    if R == 0:
        return np.zeros((Q, 0)), r + aw.max(axis=1), np.zeros(Q, dtype=bool)
    scale = np.maximum(np.maximum(np.abs(g).max(axis=-1), np.abs(rg)), 1e-300)  # (Q, R)
    gt = g / scale[..., None]
    rt = rg / scale
    gw = np.einsum("qrm,wm->qwr", gt, W)  # (Q, Nw, R)
    Nw = W.shape[0]
    rows_w = np.concatenate([-gw, -np.ones((Q, Nw, 1))], axis=2)
    I = np.eye(R)
    rows_y = np.concatenate([np.concatenate([-I, np.zeros((R, 1))], axis=1),
                             np.concatenate([I, np.zeros((R, 1))], axis=1)])
    G = np.concatenate([rows_w, np.broadcast_to(rows_y, (Q, 2 * R, R + 1))], axis=1)
    h = np.concatenate([-aw, np.zeros((Q, R)), np.full((Q, R), _DUAL_CAP)], axis=1)
    c = np.concatenate([rt, -np.ones((Q, 1))], axis=1)
    res = backend.solve(LPBatch(c, G, h))
    okst = res.status == int(LPStatus.OPTIMAL)
    bad = ~okst
    y = np.where(okst[:, None], np.maximum(res.x[:, :R], 0.0) / scale, np.nan)
    claimed = np.where(okst, r - res.value, np.inf)
    return y, claimed, bad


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
    Paper: conditions (1a)-(2b), Prop. 1 (narrow ineq), Prop. 2 (expand ineq); SPEC errata 2, 5.
    """
    if formulation not in ("orthant", "t"):
        raise DimensionError(f"formulation must be 'orthant' or 't', got {formulation!r}")
    if not problems:
        return []
    P_u = problems[0].P_u
    if any(p.P_u is not P_u for p in problems):
        raise DimensionError("decide: all problems of one batch must share the same P_u object")
    be = get_backend(backend)
    Ms = np.array([p.cell.M for p in problems])
    off = np.concatenate([[0], np.cumsum(Ms)])
    Ntot = int(off[-1])
    m = P_u.m
    U = np.full((Ntot, m), np.nan)
    marg = np.full(Ntot, -np.inf)
    lower = np.full(Ntot, -np.inf)
    vok = np.zeros(Ntot, dtype=bool)
    vbad = np.zeros(Ntot, dtype=bool)
    blocks = flatten(problems)
    exact_count = 0
    for rows in blocks.values():
        u, mg, bad = _propose_narrowed(rows, P_u, be, formulation, tighten)
        ok, lo = check_controls_float(rows, u, P_u)
        pos = off[rows.job] + rows.j
        if exact_fallback:
            for q in np.nonzero(~ok & (mg > 0) & np.all(np.isfinite(u), axis=1))[0]:
                val = vertex_control_exact(problems[rows.job[q]], int(rows.j[q]), u[q])
                if val is not None:
                    ok[q] = True
                    lo[q] = np.nextafter(float(val), -np.inf)
                    exact_count += 1
        U[pos] = u
        marg[pos] = mg
        lower[pos] = np.where(ok, lo, -np.inf)
        vok[pos] = ok
        vbad[pos] = bad
    certain = np.logical_and.reduceat(vok, off[:-1])

    # ABSENT side --------------------------------------------------------------------------
    refuted = np.zeros(Ntot, dtype=bool)
    upper = np.full(Ntot, np.inf)
    fbad = np.zeros(Ntot, dtype=bool)
    Rmax = max(blocks)
    ys: dict[tuple | None, np.ndarray] = {}
    if absent and not certain.all():
        for rows in blocks.values():
            sel = ~certain[rows.job]
            if not sel.any():
                continue
            for pert in (False, True):
                s2 = sel & ((rows.eps > 0) == pert)
                if not s2.any():
                    continue
                sub = VertexRows(**{k: getattr(rows, k)[s2] for k in rows.__dataclass_fields__})
                sigmas = [s for s in (P_u.signs if pert else [None]) if P_u.piece_vertices(s) is not None]
                cand = np.ones(sub.Q, dtype=bool)
                for sigma in sigmas:
                    cand &= _expanded_may_be_infeasible(sub, sigma, P_u, be, LP_MARGIN_TOL)
                sub = VertexRows(**{k: getattr(sub, k)[cand] for k in sub.__dataclass_fields__})
                pos = off[sub.job] + sub.j
                all_ok = np.ones(sub.Q, dtype=bool)
                worst = np.full(sub.Q, -np.inf)
                if sub.Q == 0:
                    continue
                for sigma in sigmas:
                    Wx = P_u.piece_vertices(sigma)
                    Wf = np.array([[float(x) for x in w] for w in Wx])
                    y, claimed, bad = _propose_farkas(sub, sigma, Wf, be)
                    ok, up = check_farkas_float(sub, sigma, Wf, y)
                    if exact_fallback:
                        for q in np.nonzero(~ok & (claimed <= 0) & ~bad)[0]:
                            if farkas_piece_exact(problems[sub.job[q]], int(sub.j[q]), sigma, y[q]):
                                ok[q] = True
                                up[q] = min(0.0, float(claimed[q]))
                                exact_count += 1
                    fbad[pos] |= bad
                    all_ok &= ok
                    worst = np.maximum(worst, np.where(ok, up, np.inf))
                    if sigma not in ys:
                        ys[sigma] = np.full((Ntot, Rmax), np.nan)
                    ys[sigma][pos, : sub.R] = y
                refuted[pos] = all_ok
                upper[pos] = worst

    out: list[Decision] = []
    for k, prob in enumerate(problems):
        sl = slice(off[k], off[k + 1])
        vm = marg[sl].copy()
        if certain[k]:
            cert = Certificate(CertificateKind.VERTEX_CONTROLS, prob, controls=U[sl])
            out.append(Decision(EdgeClass.CERTAIN, cert, float(vm.min()), float(lower[sl].min()),
                                "vertex controls verified", vm))
            continue
        ref = np.nonzero(refuted[sl])[0]
        if ref.size:
            j = int(ref[np.argmin(upper[sl][ref])])
            p = off[k] + j
            sigmas = P_u.signs if prob.eps_B > 0 else [None]
            R_j = len(prob.nonstrict_facets(j))
            pieces = tuple((s, ys[s][p, :R_j].copy()) for s in sigmas if P_u.piece_vertices(s) is not None)
            cert = Certificate(CertificateKind.FARKAS, prob, vertex=j, pieces=pieces)
            out.append(Decision(EdgeClass.ABSENT, cert, float(upper[p]), float("nan"),
                                f"expanded system infeasible at vertex {j}", vm))
            continue
        finite = vm[np.isfinite(vm)]
        mmin = float(finite.min()) if finite.size == vm.size else float("nan")
        if vbad[sl].any() or fbad[sl].any():
            why = "LP solver inaccurate or failed; no verified certificate"
        elif np.all(vm > 0):
            why = "positive narrowed margins but the vertex controls did not verify"
        else:
            why = "narrowed system infeasible at some vertex but the expanded system is feasible at every vertex"
        out.append(Decision(EdgeClass.UNCERTAIN, None, mmin, float("nan"), why, vm))
    return out
