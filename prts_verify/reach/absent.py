"""The ABSENT side of the engine: Farkas proposals for the expanded rows and their checks.

For the edges not CERTAIN, every vertex and orthant piece gets Farkas multipliers proposed for
the expanded rows (Prop. 2, eq. (expand ineq)): from the KKT conditions at the optimal vertex
of the expanded primal LP (or of the narrowed LP where its rows have the same coefficients),
from a phase-1 LP where the non-strict part is infeasible, and else from the capped dual LP
:math:`\\min_{y \\ge 0} \\max_w (a - G^\\top y)^\\top w - y^\\top r_G` (capped, so an
infeasible non-strict part gives large multipliers and a very negative bound instead of an
unbounded LP). A vertex is refuted when every piece's multipliers verify
(:func:`~prts_verify.reach.certificates.check_farkas_float`, exactly in rationals near zero);
one refuted vertex makes the edge ABSENT.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from prts_verify.numeric import (
    KKT_SIGN_TOL,
    LP_MARGIN_TOL,
    LP_SINGULAR_REL,
    PHASE1_FARKAS_MARGIN,
    PHASE1_POSITIVE_TOL,
    SCALE_FLOOR,
)
from prts_verify.reach.certificates import check_farkas_float, farkas_piece_bound_exact
from prts_verify.reach.conditions import ControlSet, EdgeProblem, Side
from prts_verify.reach.lp import LPBackend, LPBatch, LPResult, LPStatus
from prts_verify.reach.rigorous import float_up, is_float_exact
from prts_verify.reach.rows import VertexRows

__all__ = ["refute_vertices"]

# Cap on the normalized Farkas multipliers of the dual LP (rows scaled to max-abs 1). Large
# enough that an infeasible non-strict part drives the bound far below zero, small enough to
# keep the dual LP well conditioned; the cap only limits what can be proved, never soundness.
_DUAL_CAP = 1e6


def refute_vertices(blocks: dict[int, VertexRows], certain: np.ndarray, off: np.ndarray, P_u: ControlSet,
                    be: LPBackend, *, problem_of: Callable[[int], EdgeProblem], exact_fallback: bool,
                    narrowed: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict]:
    """Try to refute the vertex systems of every problem not ``certain``.

    Blocks go in order of their row count: vertices on the exit facet (fewest rows) refute most
    ABSENT edges, and later blocks only try the problems not refuted yet (one vertex suffices).

    Parameters
    ----------
    blocks : dict of int to VertexRows
        The vertex systems, keyed by their number of non-strict rows.
    certain : (N,) bool array
        Problems already CERTAIN (not tried).
    off : (N+1,) int array
        Offsets of each problem's vertices in the vertex-level arrays.
    P_u : ControlSet
        The control set.
    be : LPBackend
        The proposal LP solver (verified, never trusted).
    problem_of : callable
        ``problem_of(k)`` -> the :class:`EdgeProblem` of problem ``k`` (exact re-checks only).
    exact_fallback : bool
        Re-check in rationals a Farkas proposal the rigorous float check cannot confirm.
    narrowed : dict
        The narrowed LP's answers kept by the CERTAIN side, reused where the rows agree.

    Returns
    -------
    refuted, upper, fbad : (Ntot,) arrays
        Refuted vertex systems, their rigorous upper bounds (<= 0; inf elsewhere), and where a
        proposal met solver trouble.
    ys : dict
        Per piece ``sigma``: (Ntot, Rmax) Farkas multipliers (NaN where none).
    """
    N, Ntot = off.shape[0] - 1, int(off[-1])
    refuted = np.zeros(Ntot, dtype=bool)
    upper = np.full(Ntot, np.inf)
    fbad = np.zeros(Ntot, dtype=bool)
    Rmax = max(blocks) if blocks else 0
    ys: dict[tuple | None, np.ndarray] = {}
    # Blocks in order of R: vertices on the exit facet (fewest rows) refute most ABSENT
    # edges; later blocks only try the edges that are not refuted yet (one vertex suffices).
    done = np.zeros(N, dtype=bool)
    for R_b in sorted(blocks):
        rows = blocks[R_b]
        sel = ~certain[rows.job] & ~done[rows.job]
        if not sel.any():
            continue
        for pert in (False, True):
            s2 = sel & ((rows.eps > 0) == pert)
            if not s2.any():
                continue
            sub = rows.select(s2)
            sigmas = [s for s in (P_u.signs if pert else [None]) if P_u.piece_vertices(s) is not None]
            if len(sigmas) > 1:
                # ABSENT needs EVERY piece of a vertex refuted: a vertex with one clearly
                # feasible piece can never be, so the cheap primal screen of all pieces runs
                # first and the Farkas proposals (phase 1, dual LPs) only where no piece is
                # clearly feasible (same verdicts: those vertices were dropped anyway)
                keep = np.ones(sub.Q, dtype=bool)
                for sigma in sigmas:
                    idx = np.nonzero(keep)[0]
                    if idx.size == 0:
                        break
                    keep[idx] = _expanded_may_be_infeasible(sub.select(idx), sigma, P_u, be, LP_MARGIN_TOL)
                if not keep.all():
                    s2 = s2.copy()
                    s2[np.nonzero(s2)[0][~keep]] = False
                    if not s2.any():
                        continue
                    sub = rows.select(s2)
            pos = off[sub.job] + sub.j
            all_ok = np.ones(sub.Q, dtype=bool)
            worst = np.full(sub.Q, -np.inf)
            for sigma in sigmas:
                if sigma not in ys:
                    ys[sigma] = np.full((Ntot, Rmax), np.nan)
                live = np.nonzero(all_ok)[0]
                if live.size == 0:
                    break
                sv = sub.select(live) if live.size < sub.Q else sub
                pre = None
                if sigma is None and R_b in narrowed:
                    nres, coef, nmg, nmask = narrowed[R_b]
                    bi = np.nonzero(s2)[0][live]
                    if nmask[bi].any():
                        pre = (nres.status[bi], nres.active[bi], nmg[bi], nmask[bi], tuple(x[bi] for x in coef))
                ok, up, y, bad = _refute_piece(sv, sigma, P_u, be, problem_of, exact_fallback, pre)
                fbad[pos[live]] |= bad
                all_ok[live] = ok
                worst[live] = np.maximum(worst[live], np.where(ok, up, np.inf))
                ys[sigma][pos[live], : sub.R] = y
            refuted[pos] = all_ok
            upper[pos] = np.where(all_ok, worst, np.inf)
            done[sub.job[all_ok]] = True
    return refuted, upper, fbad, ys


def _expanded_may_be_infeasible(rows: VertexRows, sigma: tuple[int, ...] | None, P_u: ControlSet,
                                backend: LPBackend, tol: float) -> np.ndarray:
    """Cheap primal screen: False where the expanded system on this piece is clearly feasible
    (float margin above ``tol``), so no Farkas certificate can exist and the dual LP is skipped.
    Only a filter for speed -- it never creates a verdict."""
    sarr = None if sigma is None else np.asarray(sigma, dtype=float)
    dom = P_u.tightened_rows(0.0, sigma)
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
    scale = np.maximum(np.maximum(np.abs(g).max(axis=-1), np.abs(rg)), SCALE_FLOOR)  # (Q, R)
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


def _phase1_farkas(g: np.ndarray, rg: np.ndarray, a: np.ndarray, r: np.ndarray, D: np.ndarray, d: np.ndarray,
                   W: np.ndarray, backend: LPBackend) -> np.ndarray:
    """Farkas multipliers where the expanded non-strict part is infeasible on the piece.

    The phase-1 LP :math:`\\min_{u \\in D,\\,t} t` s.t. :math:`\\hat g_i^\\top u + \\hat r_i \\le t`
    (rows scaled to max-abs 1) has optimum :math:`t^* > 0`; its KKT multipliers ``y`` on the
    rows (``sum y = 1``) give :math:`y^\\top(\\hat g u + \\hat r) \\ge t^*` on all of ``D``, so
    ``Y y`` with :math:`Y t^* > \\max_{w} a^\\top w + r` refutes the strict row: the ABSENT
    bound is at most :math:`\\max_w (a^\\top w + r) - Y t^* < 0`. A closed-form replacement of
    the capped dual LP (whose enumeration is combinatorial in ``m``). NaN where it does not
    apply (``t^*`` not clearly positive, degenerate vertex): those go to the dual LP. A
    proposal only -- :func:`check_farkas_float` decides."""
    Q, R, m = g.shape[0], g.shape[1], g.shape[2]
    y = np.full((Q, R), np.nan)
    if Q == 0 or R == 0:
        return y
    scale = np.maximum(np.maximum(np.abs(g).max(axis=-1), np.abs(rg)), SCALE_FLOOR)  # (Q, R)
    gt = g / scale[..., None]
    rt = rg / scale
    Gp = np.concatenate([np.concatenate([gt, -np.ones((Q, R, 1))], axis=2),
                         np.broadcast_to(np.concatenate([D, np.zeros((D.shape[0], 1))], axis=1),
                                         (Q, D.shape[0], m + 1))], axis=1)
    hp = np.concatenate([-rt, np.broadcast_to(d, (Q, d.shape[0]))], axis=1)
    cp = np.zeros((Q, m + 1))
    cp[:, m] = -1.0
    res = backend.solve(LPBatch(cp, Gp, hp))
    if res.active is None:
        return y
    tstar = -res.value
    okst = (res.status == int(LPStatus.OPTIMAL)) & (tstar > PHASE1_POSITIVE_TOL) & np.all(res.active >= 0, axis=1)
    if not okst.any():
        return y
    idx = np.nonzero(okst)[0]
    S = res.active[idx]
    GS = np.take_along_axis(Gp[idx], S[:, :, None], axis=1)
    from prts_verify.reach.lp.enumeration import _solve_small

    lam, ok = _solve_small(np.swapaxes(GS, 1, 2), cp[idx], tol=LP_SINGULAR_REL)
    ok &= np.all(np.isfinite(lam), axis=1) & np.all(lam >= -KKT_SIGN_TOL, axis=1)
    yy = _row_multipliers(S, np.maximum(lam, 0.0), R)
    amax = (a[idx] @ W.T).max(axis=1) + r[idx]
    Y = (2.0 * np.maximum(amax, 0.0) + PHASE1_FARKAS_MARGIN * (1.0 + np.abs(r[idx]))) / tstar[idx]
    yy = yy * Y[:, None] / scale[idx]
    ok &= np.all(np.isfinite(yy), axis=1)
    y[idx[ok]] = yy[ok]
    return y


def _kkt_farkas(rows: VertexRows, res: LPResult, G: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Farkas multipliers from the optimal vertex of the expanded primal LP (KKT).

    At an optimal vertex with active rows ``S`` (``|S| = p``), :math:`G_S^\\top \\lambda = a`
    gives the LP dual; its entries on the non-strict rows are multipliers ``y`` for which the
    ABSENT bound :math:`\\max_w (a - G^\\top y)^\\top w - y^\\top r_G + r` equals the primal
    optimum (Lagrangian duality with the piece kept). NaN where the active set is unknown,
    singular or the multipliers are negative: those go to the dual LP. A proposal only."""
    if res.active is None:
        return np.full((rows.Q, rows.R), np.nan)
    return _kkt_multipliers(res.status, res.active, G, a, rows.R)


def _kkt_multipliers(status: np.ndarray, act: np.ndarray, G: np.ndarray, a: np.ndarray, R: int) -> np.ndarray:
    """The non-strict-row entries of the KKT multipliers :math:`G_S^\\top \\lambda = a` at the
    optimal vertices with active rows ``act`` (see :func:`_kkt_farkas`)."""
    Q = status.shape[0]
    y = np.full((Q, R), np.nan)
    if Q == 0:
        return y
    okst = (status == int(LPStatus.OPTIMAL)) & np.all(act >= 0, axis=1)
    if not okst.any():
        return y
    idx = np.nonzero(okst)[0]
    S = act[idx]
    GS = np.take_along_axis(G[idx], S[:, :, None], axis=1)  # (q, p, p)
    from prts_verify.reach.lp.enumeration import _solve_small

    lam, ok = _solve_small(np.swapaxes(GS, 1, 2), a[idx], tol=LP_SINGULAR_REL)
    ok &= np.all(np.isfinite(lam), axis=1) & np.all(lam >= -KKT_SIGN_TOL * (1.0 + np.abs(lam).max(axis=1, keepdims=True)),
                                                     axis=1)
    yy = _row_multipliers(S, np.maximum(lam, 0.0), R)
    y[idx[ok]] = yy[ok]
    return y


def _row_multipliers(S: np.ndarray, lam: np.ndarray, R: int) -> np.ndarray:
    """Scatter the KKT multipliers ``lam`` (q, p) of the active rows ``S`` (q, p) onto the ``R``
    non-strict rows (indices below ``R``; the rows of the piece get none): (q, R)."""
    yy = np.zeros((S.shape[0], R))
    for k in range(S.shape[1]):
        on = S[:, k] < R
        yy[np.nonzero(on)[0], S[on, k]] = lam[on, k]
    return yy


def _piece(P_u: ControlSet, sigma: tuple[int, ...] | None) -> tuple[np.ndarray, bool]:
    """Float vertices of a (full-dimensional) piece and whether they are its exact vertices: the
    float Farkas check evaluates the bound there, which is rigorous only in that case (else
    every proposal goes to the exact check)."""
    Wx = P_u.piece_vertices(sigma)
    return np.array([[float(x) for x in w] for w in Wx]), is_float_exact(Wx)


def _refutation_outputs(Q: int, R: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(ok, upper, y, bad)`` of Q vertex systems before any proposal: nothing refuted."""
    return np.zeros(Q, dtype=bool), np.full(Q, np.inf), np.full((Q, R), np.nan), np.zeros(Q, dtype=bool)


def _check_into(sub: VertexRows, idx: np.ndarray, sigma: tuple[int, ...] | None, Wf: np.ndarray, w_exact: bool,
                yk: np.ndarray, ok: np.ndarray, up: np.ndarray, y: np.ndarray) -> None:
    """Check the proposals ``yk[idx]`` rigorously and record them in ``ok, up, y``."""
    if idx.size == 0:
        return
    okk, upk = check_farkas_float(sub.select(idx), sigma, Wf, yk[idx])
    ok[idx] = okk & w_exact
    up[idx] = upk
    y[idx] = yk[idx]


def _refute_piece(sub: VertexRows, sigma: tuple[int, ...] | None, P_u: ControlSet, be: LPBackend,
                  problem_of: Callable[[int], EdgeProblem], exact_fallback: bool,
                  pre: tuple | None = None,
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Try to refute the expanded strict row on one piece for every vertex system of ``sub``:
    KKT multipliers of the primal LP first, the capped dual LP for the rest; every proposal is
    checked rigorously (exactly near zero). Returns ``(ok, upper, y, bad)``.

    ``pre = (status, active, margin, same, (a, r, g, rg))``: the narrowed LP of these vertex
    systems (``sigma`` None) and its coefficients, ``same`` where its ``a`` and ``g`` equal the
    expanded ones (no B-term: only the right-hand sides ``r, rg`` differ, by the LP tightening
    and by ``2 ||n|| delta``). There the narrowed answer replaces the expanded primal LP: a margin
    above the screen tolerance skips the vertex (the expanded system contains the narrowed one,
    so it is feasible), an optimal vertex's active set gives the KKT multipliers (they depend on
    ``G`` and ``a`` only, so they are the expanded LP's whenever its optimum has the same active
    set), an infeasible one goes straight to the phase-1 LP on the expanded right-hand sides.
    Whatever does not verify this way takes the path below unchanged.

    Where the tightened piece is empty (``ControlSet.tightened_rows`` gives None) nothing is claimed: the
    callers only pass full-dimensional pieces, so this cannot happen for a valid ``P_u``, and
    an empty piece is no evidence of absence."""
    if pre is not None and sub.R > 0:
        return _refute_reused(sub, sigma, P_u, be, problem_of, exact_fallback, pre)
    Q, R = sub.Q, sub.R
    Wf, w_exact = _piece(P_u, sigma)
    sarr = None if sigma is None else np.asarray(sigma, dtype=float)
    ok, up, y, bad = _refutation_outputs(Q, R)
    # primal screen with KKT multipliers
    dom = P_u.tightened_rows(0.0, sigma)
    if dom is None:
        return ok, up, y, bad
    D, d = dom
    a, r, g, rg = sub.coefficients(Side.EXPANDED, sarr)
    G = np.concatenate([g, np.broadcast_to(D, (Q, *D.shape))], axis=1)
    h = np.concatenate([-rg, np.broadcast_to(d, (Q, d.shape[0]))], axis=1)
    res = be.solve(LPBatch(a, G, h))
    clear = (res.status == int(LPStatus.OPTIMAL)) & (res.value + r > LP_MARGIN_TOL * (1.0 + np.abs(r)))
    yk = _kkt_farkas(sub, res, G, a)
    infeas = (res.status == int(LPStatus.INFEASIBLE)) & ~np.all(np.isfinite(yk), axis=1)
    if R and infeas.any() and res.active is not None:
        fi = np.nonzero(infeas)[0]
        yk[fi] = _phase1_farkas(g[fi], rg[fi], a[fi], r[fi], D, d, Wf, be)
    try_k = ~clear & np.all(np.isfinite(yk), axis=1)
    if R == 0:
        try_k = ~clear
        yk = np.zeros((Q, 0))
    _check_into(sub, np.nonzero(try_k)[0], sigma, Wf, w_exact, yk, ok, up, y)
    rest = np.nonzero(~clear & ~ok)[0]
    if rest.size:
        sv = sub.select(rest)
        y2, claimed, bad2 = _propose_farkas(sv, sigma, Wf, _dual_backend(be, Wf.shape[0], R))
        ok2, up2 = check_farkas_float(sv, sigma, Wf, y2)
        ok2 &= w_exact
        if exact_fallback:
            for q in np.nonzero(~ok2 & (claimed <= 0) & ~bad2)[0]:
                # the margin reported is the exact bound rounded up (still <= 0), not the
                # solver's claimed value
                bound = farkas_piece_bound_exact(problem_of(int(sv.job[q])), int(sv.j[q]), sigma, y2[q])
                if bound is not None and bound <= 0:
                    ok2[q] = True
                    up2[q] = min(0.0, float_up(bound))
        ok[rest] = ok2
        up[rest] = up2
        y[rest] = y2
        bad[rest] = bad2
    return ok, up, y, bad


def _refute_reused(sub: VertexRows, sigma: None, P_u: ControlSet, be: LPBackend,
                   problem_of: Callable[[int], EdgeProblem], exact_fallback: bool,
                   pre: tuple,
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_refute_piece` with the narrowed LP's answer reused (its docstring)."""
    Q, R = sub.Q, sub.R
    st, act, nmg, same, (a, r, g, rg) = pre
    if np.any(sub.delta):
        # expanded right-hand sides: the narrowed ones moved by 2 ||n|| delta (rho = 0 here);
        # proposals only (every multiplier is checked on the rows themselves), and unchanged
        # where delta = 0
        r = r + 2.0 * sub.nbe * sub.delta
        rg = rg - 2.0 * sub.nbs * sub.delta[:, None]
    ok, up, y, bad = _refutation_outputs(Q, R)
    dom = P_u.tightened_rows(0.0, sigma)
    if dom is None:
        return _refute_piece(sub, sigma, P_u, be, problem_of, exact_fallback)
    D, d = dom
    Wf, w_exact = _piece(P_u, sigma)
    opt = same & (st == int(LPStatus.OPTIMAL))
    clear = opt & (nmg > LP_MARGIN_TOL * (1.0 + np.abs(r)))
    yk = np.full((Q, R), np.nan)
    kk = np.nonzero(opt & ~clear & np.all(act >= 0, axis=1))[0]
    if kk.size:
        G = np.concatenate([g[kk], np.broadcast_to(D, (kk.size, *D.shape))], axis=1)
        yk[kk] = _kkt_multipliers(st[kk], act[kk], G, a[kk], R)
    ph = np.nonzero(same & (st == int(LPStatus.INFEASIBLE)))[0]
    if ph.size:
        yk[ph] = _phase1_farkas(g[ph], rg[ph], a[ph], r[ph], D, d, Wf, be)
    _check_into(sub, np.nonzero(np.all(np.isfinite(yk), axis=1))[0], sigma, Wf, w_exact, yk, ok, up, y)
    rest = np.nonzero(~clear & ~ok)[0]
    if rest.size:
        ok2, up2, y2, bad2 = _refute_piece(sub.select(rest), sigma, P_u, be, problem_of, exact_fallback)
        ok[rest] = ok2
        up[rest] = up2
        y[rest] = y2
        bad[rest] = bad2
    return ok, up, y, bad


#: Largest number of row subsets per dual LP for which the enumeration backend solves the
#: capped dual LPs itself; above it (m >= 3 with 2^m piece vertices) they are solved in one
#: block-diagonal Clarabel call (:func:`prts_verify.reach.lp.solve_block_diagonal`).
_DUAL_ENUM_MAX_SUBSETS = 3000


class _BlockDual:
    name = "clarabel-block"

    def solve(self, batch: LPBatch) -> LPResult:
        from prts_verify.reach.lp import solve_block_diagonal

        return solve_block_diagonal(batch)


def _dual_backend(be: LPBackend, Nw: int, R: int) -> LPBackend:
    from math import comb

    from prts_verify.reach.lp import EnumerationBackend

    if isinstance(be, EnumerationBackend) and comb(Nw + 2 * R, R + 1) > _DUAL_ENUM_MAX_SUBSETS:
        return _BlockDual()
    return be
