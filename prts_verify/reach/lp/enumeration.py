"""Vectorized vertex enumeration: the batched LP kernel that needs no solver.

Every ``p``-subset of the rows of each tiny LP is solved at once with numpy, infeasible points
are dropped, the best remaining one is returned. Exact in exact arithmetic for a *pointed*
feasible set with a bounded objective (the optimum is attained at a vertex) -- true for every
LP the reach layer builds (the controls live in the bounded ``P_u``). It cannot detect
unboundedness. Cost grows like ``C(R, p)``, so it is meant for the small ``m`` of this
toolbox; for ``p = 2`` a closed-form kernel (:meth:`EnumerationBackend._solve_p2`) and for
box-bounded controls a bound-pattern kernel give the same answers faster.

Why one module of about 500 lines: the kernel's chunking, its closed forms and its box
specialization share one array layout and one set of tolerances; split, each part would be
read only with the others open.
"""

from __future__ import annotations

import itertools

import numpy as np

from prts_verify.numeric import LP_CLEAR_OPT_TOL, LP_FEAS_TOL, LP_SINGULAR_REL, SCALE_FLOOR
from prts_verify.reach.lp.batch import LPBatch, LPResult, LPStatus

__all__ = ["EnumerationBackend"]

# Largest number of row subsets x LPs handled in one numpy chunk (memory ~ 8 bytes * R * p).
_CHUNK_ELEMS = 2_000_000
# Elements of one (LPs, row pairs) plane of the p = 2 kernel (8 bytes each: ~L2-cache sized).
_P2_CHUNK_PLANE = 16_384
# LPs per chunk of the box kernel's enumeration: its (LPs, bound patterns <= 2^p) planes stay
# cache-sized; its clear-optimum pass works on (LPs,) vectors and takes larger chunks.
_BOX_CHUNK_LPS = 4096
_BOX_KKT_CHUNK_LPS = 32768


def _solve_small(M: np.ndarray, r: np.ndarray, *, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Solve batched ``M x = r`` for tiny square ``M`` (..., p, p); return ``(x, ok)`` with
    ``ok`` False where ``M`` is (numerically) singular."""
    # rows near the float range may overflow here: the result is then inf/NaN and is rejected
    # by the callers' finiteness checks (a proposal only), so the warning is noise
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        return _solve_small_impl(M, r, tol=tol)


def _solve_small_impl(M: np.ndarray, r: np.ndarray, *, tol: float) -> tuple[np.ndarray, np.ndarray]:
    p = M.shape[-1]
    scale = np.prod(np.maximum(np.abs(M).max(axis=-1), SCALE_FLOOR), axis=-1)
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


def _box_block(batch: LPBatch) -> tuple[int, int, bool] | None:
    """``(R0, q, lo_first)`` when the last ``2 q`` rows of every LP of the batch are the bound
    rows ``[I; -I]`` (``lo_first``: ``[-I; I]``) of its first ``q`` variables, ``q = p`` or
    ``p - 1`` (one free variable), with ``R0`` general rows before them; else None."""
    R, p = batch.R, batch.p
    for q in (p, p - 1):
        if q < 1 or R < 2 * q:
            continue
        I = np.zeros((q, p))
        I[:, :q] = np.eye(q)
        blk = batch.G[:, R - 2 * q:]
        for lo_first, pat in ((False, np.concatenate([I, -I])), (True, np.concatenate([-I, I]))):
            if np.array_equal(blk[0], pat) and np.array_equal(blk, np.broadcast_to(pat, blk.shape)):
                return R - 2 * q, q, lo_first
    return None


def _unit_rows(R0: int, q: int, lo_first: bool) -> list[tuple[int, bool]]:
    """``(variable, upper)`` of the bound rows ``R0, R0 + 1, ...`` of :func:`_box_block`'s layout."""
    return [(k % q, (k < q) != lo_first) for k in range(2 * q)]


def _box_candidates(R0: int, q: int, p: int, lo_first: bool) -> list[tuple]:
    """Groups ``(S, F, X, patterns, ranks, rows)`` of the candidate vertices of
    :meth:`EnumerationBackend._solve_box`: ``k = |S| = |F|`` active general rows ``S`` and
    variables ``F`` (all free variables among them), the boxed variables ``X`` outside ``F`` at
    ``lo``/``hi`` per row of ``patterns`` (P, |X|) bool (True: hi); per candidate its row subset
    ``rows`` (P, p) in the full row numbering (sorted) and that subset's position ``ranks`` (P,)
    in :meth:`EnumerationBackend._solve_general`'s order (``itertools.combinations``)."""
    free = tuple(range(q, p))
    boxed = tuple(range(q))
    hi_row = (lambda l: R0 + q + l) if lo_first else (lambda l: R0 + l)
    lo_row = (lambda l: R0 + l) if lo_first else (lambda l: R0 + q + l)
    cands = []
    for k in range(len(free), min(R0, p) + 1):
        for S in itertools.combinations(range(R0), k):
            for Fb in itertools.combinations(boxed, k - len(free)):
                F = Fb + free
                X = tuple(l for l in boxed if l not in F)
                pats = np.array(list(itertools.product((False, True), repeat=len(X))), dtype=bool).reshape(2 ** len(X), len(X))
                rows = np.array([sorted(S + tuple(hi_row(l) if u else lo_row(l) for l, u in zip(X, pt)))
                                 for pt in pats.tolist()], dtype=np.intp).reshape(-1, p)
                cands.append([S, F, X, pats, rows])
    # ranks: the position of each subset among all C(R, p) in lexicographic order
    allrows = np.concatenate([cd[4] for cd in cands]) if cands else np.zeros((0, p), dtype=np.intp)
    order = np.lexsort(allrows.T[::-1]) if allrows.size else np.zeros(0, dtype=np.intp)
    rk = np.empty(allrows.shape[0], dtype=np.intp)
    rk[order] = np.arange(allrows.shape[0])
    out, i = [], 0
    for S, F, X, pats, rows in cands:
        out.append((S, F, X, pats, rk[i:i + rows.shape[0]], rows))
        i += rows.shape[0]
    return out


def _inverse_planar(M: list, scale: np.ndarray) -> tuple[list, np.ndarray]:
    """Inverses of tiny square matrices given entrywise, ``M[i][j]`` (n,) vectors (k <= 4 here),
    with the singularity test of :func:`_solve_small` (``ok`` False where
    ``|det M| <= LP_SINGULAR_REL * scale``; the inverse is garbage there). Returns ``(inv, ok)``,
    ``inv[i][j]`` (n,)."""
    k = len(M)
    if k == 0:
        return [], np.ones(scale.shape, dtype=bool)
    if k == 1:
        det = M[0][0]
        ok = np.abs(det) > LP_SINGULAR_REL * scale
        return [[1.0 / np.where(ok, det, 1.0)]], ok
    if k == 2:
        (a, b), (c, d) = M
        det = a * d - b * c
        ok = np.abs(det) > LP_SINGULAR_REL * scale
        r = 1.0 / np.where(ok, det, 1.0)
        return [[d * r, -b * r], [-c * r, a * r]], ok
    if k == 3:
        (a, b, c), (d, e, f), (g, h, i) = M
        A, B, C = e * i - f * h, f * g - d * i, d * h - e * g
        det = a * A + b * B + c * C
        ok = np.abs(det) > LP_SINGULAR_REL * scale
        r = 1.0 / np.where(ok, det, 1.0)
        return [[A * r, (c * h - b * i) * r, (b * f - c * e) * r],
                [B * r, (a * i - c * g) * r, (c * d - a * f) * r],
                [C * r, (b * g - a * h) * r, (a * e - b * d) * r]], ok
    Mf = np.stack([np.stack(row, axis=-1) for row in M], axis=-2)  # (n, k, k)
    det = np.linalg.det(Mf)
    ok = np.abs(det) > LP_SINGULAR_REL * scale
    Mi = np.linalg.inv(np.where(ok[:, None, None], Mf, np.eye(k)))
    return [[np.ascontiguousarray(Mi[:, i, j]) for j in range(k)] for i in range(k)], ok


def _solve_multi(M: np.ndarray, rhs: np.ndarray, scale: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Solve ``M x = r`` for tiny square ``M`` (n, k, k) and many right-hand sides ``rhs``
    (n, P, k) at once; ``ok`` (n,) False where ``|det M| <= LP_SINGULAR_REL * scale`` (the singularity test
    of :func:`_solve_small`, ``scale`` the product of the full rows' max-abs entries)."""
    k = M.shape[-1]
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        if k == 1:
            det = M[:, 0, 0]
            ok = np.abs(det) > LP_SINGULAR_REL * scale
            return rhs / np.where(ok, det, 1.0)[:, None, None], ok
        if k == 2:
            a, b, c, d = M[:, 0, 0, None], M[:, 0, 1, None], M[:, 1, 0, None], M[:, 1, 1, None]
            det = a * d - b * c
            ok = np.abs(det[:, 0]) > LP_SINGULAR_REL * scale
            dd = np.where(ok[:, None], det, 1.0)
            r0, r1 = rhs[..., 0], rhs[..., 1]
            return np.stack([(d * r0 - b * r1) / dd, (a * r1 - c * r0) / dd], axis=-1), ok
        if k == 3:
            c0 = np.cross(M[:, 1], M[:, 2])
            c1 = np.cross(M[:, 2], M[:, 0])
            c2 = np.cross(M[:, 0], M[:, 1])
            det = np.einsum("nk,nk->n", M[:, 0], c0)
            ok = np.abs(det) > LP_SINGULAR_REL * scale
            dd = np.where(ok, det, 1.0)[:, None, None]
            x = (rhs[..., 0, None] * c0[:, None] + rhs[..., 1, None] * c1[:, None] + rhs[..., 2, None] * c2[:, None])
            return x / dd, ok
        det = np.linalg.det(M)
        ok = np.abs(det) > LP_SINGULAR_REL * scale
        Ms = np.where(ok[:, None, None], M, np.eye(k))
        return np.swapaxes(np.linalg.solve(Ms, np.swapaxes(rhs, 1, 2)), 1, 2), ok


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
        if self.specialize and batch.L > 0 and batch.R >= batch.p:
            if batch.p == 2:
                return self._solve_p2(batch)
            box = _box_block(batch)
            if box is not None:
                return self._solve_box(batch, *box)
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
        # bound rows e_l / -e_l (every LP's P_u piece): the row value 1 * x_l + 0 * x_o is x_l
        # exactly for finite x (infinite x is infeasible anyway), so the test skips the products
        box = _box_block(batch)
        R0, unit = (R, []) if box is None else (box[0], _unit_rows(*box))
        both = box is not None and box[1] == 2
        C = S.shape[0]
        status = np.empty(L, dtype=np.int8)
        x_out = np.empty((L, 2))
        v_out = np.empty(L)
        act = np.empty((L, 2), dtype=np.intp)
        step = max(1, _P2_CHUNK_PLANE // C)  # (step, C) planes stay cache-resident
        ar = np.arange(min(L, step))
        G0, G1 = np.ascontiguousarray(np.moveaxis(batch.G, 2, 0))  # contiguous columns gather faster
        for s0 in range(0, L, step):
            sl = slice(s0, min(L, s0 + step))
            n = sl.stop - sl.start
            h, c = batch.h[sl], batch.c[sl]
            g0, g1 = G0[sl], G1[sl]  # (n, R)
            rmax = np.maximum(np.maximum(np.abs(g0), np.abs(g1)), SCALE_FLOOR)
            a, b, hi = g0[:, I], g1[:, I], h[:, I]  # (n, C): first row of each pair
            cc, d, hj = g0[:, J], g1[:, J], h[:, J]  # second row
            det = a * d - b * cc
            ok = np.abs(det) > LP_SINGULAR_REL * (rmax[:, I] * rmax[:, J])
            dd = np.where(ok, det, 1.0)
            x0 = (d * hi - b * hj) / dd
            x1 = (a * hj - cc * hi) / dd
            bound = h + self.feas_tol * (1.0 + np.abs(h))  # (n, R)
            # with both bounds of both variables among the rows and finite, the bound tests below
            # fail for every NaN or infinite x (NaN compares False, +-inf exceeds one side), so the
            # isfinite pass would change nothing
            feas = ok if both and np.isfinite(bound[:, R0:]).all() else ok & np.isfinite(x0) & np.isfinite(x1)
            for k in range(R0):
                feas &= g0[:, k, None] * x0 + g1[:, k, None] * x1 <= bound[:, k, None]
            xs = (x0, x1)
            for k, (l, up) in enumerate(unit, R0):
                feas &= xs[l] <= bound[:, k, None] if up else xs[l] >= -bound[:, k, None]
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

    def _box_groups(self, R0: int, q: int, p: int, lo_first: bool) -> list[tuple]:
        """The candidate vertices of :meth:`_solve_box`, grouped by (active general rows ``S``,
        variables ``F`` not at a bound); see there. Cached per shape."""
        key = ("box", R0, q, p, lo_first)
        if key not in self._combos:
            self._combos[key] = _box_candidates(R0, q, p, lo_first)
        return self._combos[key]

    def _solve_box(self, batch: LPBatch, R0: int, q: int, lo_first: bool) -> LPResult:
        """Enumeration for LPs whose last ``2q`` rows are the bounds ``lo <= x_k <= hi`` of the
        first ``q`` variables (the box ``P_u`` or its orthant pieces; the phase-1 and capped dual
        LPs with one more free variable): the same candidate vertices as :meth:`_solve_general`
        without the ``C(R, p)`` subsets that are singular by construction (both bounds of one
        variable), each solved in the ``k x k`` system of its ``k`` active general rows on the
        ``k`` variables not at a bound, with the other variables at their bounds.

        Two passes. (1) :meth:`_box_kkt`: per candidate basis only the one bound pattern its
        reduced costs allow; an LP is answered there when a basis is *clearly* optimal (strictly
        complementary, every inactive row and bound away from its limit by a relative
        :data:`~prts_verify.numeric.LP_CLEAR_OPT_TOL`), because then its vertex is the unique
        optimum, no other candidate (feasible within the tolerance) comes close to its objective,
        and the enumeration of (2) would pick the same vertex and active rows. (2) :meth:`_box_enumerate` for the rest:
        every candidate, the same feasibility test (every row, the same relative tolerance) and
        the same tie-breaking (the best objective, ties to the first row subset in
        :meth:`_solve_general`'s order) as the general path. The answers are the general path's
        up to the rounding of the smaller solves (tests/reach/test_lp.py). A proposal
        solver only, like the rest of this backend."""
        L, p = batch.L, batch.p
        status = np.empty(L, dtype=np.int8)
        x_out = np.empty((L, p))
        v_out = np.empty(L)
        act = np.empty((L, p), dtype=np.intp)
        step = max(1, _BOX_KKT_CHUNK_LPS)
        rest = []
        for s0 in range(0, L, step):
            sl = slice(s0, min(L, s0 + step))
            done, x, v, a = self._box_kkt(batch.G[sl], batch.h[sl], batch.c[sl], R0, q, lo_first)
            status[sl] = int(LPStatus.OPTIMAL)
            x_out[sl], v_out[sl], act[sl] = x, v, a
            rest.append(s0 + np.flatnonzero(~done))
        idx = np.concatenate(rest) if rest else np.zeros(0, dtype=np.intp)
        step = max(1, _BOX_CHUNK_LPS)
        for s0 in range(0, idx.size, step):
            ii = idx[s0:s0 + step]
            st, x, v, a = self._box_enumerate(batch.G[ii], batch.h[ii], batch.c[ii], R0, q, lo_first)
            status[ii], x_out[ii], v_out[ii], act[ii] = st, x, v, a
        return LPResult(status, x_out, v_out, act)

    def _box_bounds(self, G: np.ndarray, h: np.ndarray, R0: int, q: int, lo_first: bool) -> tuple:
        """``(G0, h0, lo, hi)``: the general rows and the bounds of the boxed variables."""
        hb = h[:, R0:]
        lo, hi = (-hb[:, :q], hb[:, q:]) if lo_first else (-hb[:, q:], hb[:, :q])
        return G[:, :R0], h[:, :R0], lo, hi

    def _box_kkt(self, G: np.ndarray, h: np.ndarray, c: np.ndarray, R0: int, q: int, lo_first: bool
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Pass (1) of :meth:`_solve_box`: ``(done, x, value, active)`` where a candidate basis
        is clearly optimal. Basis ``(S, F)``: ``lambda`` solves :math:`G_{S,F}^\\top \\lambda = c_F`
        (the multipliers of the active rows), the reduced costs
        :math:`\\mu_X = c_X - G_{S,X}^\\top \\lambda` of the variables at a bound put each at
        ``hi`` (``mu > 0``) or ``lo`` (``mu < 0``), and ``x_F`` solves the active rows. Clearly
        optimal: ``lambda`` and ``|mu|`` above :data:`~prts_verify.numeric.LP_CLEAR_OPT_TOL`
        (relative to ``max |c|``), every other row and bound slack above it (relative to the
        row's size). Planar layout: every
        entry is one contiguous (n,) vector, so each operation is one numpy call over all LPs."""
        n, p = c.shape
        G0, h0, lo, hi = self._box_bounds(G, h, R0, q, lo_first)
        hi_row = (lambda l: R0 + q + l) if lo_first else (lambda l: R0 + l)
        lo_row = (lambda l: R0 + l) if lo_first else (lambda l: R0 + q + l)
        tau = LP_CLEAR_OPT_TOL
        done = np.zeros(n, dtype=bool)
        bx = np.full((n, p), np.nan)
        bv = np.full(n, np.nan)
        bact = np.full((n, p), -1, dtype=np.intp)
        cs_all = tau * np.abs(c).max(axis=1)
        ids = np.flatnonzero(cs_all > 0)  # the LPs still open (a zero objective ties everywhere)

        def planar(sel: np.ndarray) -> tuple:
            Gt = np.ascontiguousarray(G0[sel].transpose(1, 2, 0))  # (R0, p, n')
            lot, hit = np.ascontiguousarray(lo[sel].T), np.ascontiguousarray(hi[sel].T)
            return (Gt, np.ascontiguousarray(h0[sel].T), np.ascontiguousarray(c[sel].T), lot, hit, cs_all[sel],
                    np.maximum(np.abs(Gt).max(axis=1), SCALE_FLOOR),
                    # a variable at a bound needs a wide box (else the enumeration decides)
                    hit - lot > tau * (1.0 + np.abs(lot) + np.abs(hit)))

        Gt, ht, ct, lot, hit, cs, rmax, wide = planar(ids)
        for S, F, X, _pat, _ranks, _rows in self._box_groups(R0, q, p, lo_first):
            if ids.size == 0:
                break
            k = len(S)
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                # dual part on every open LP: multipliers and reduced costs of this basis
                inv, clear = _inverse_planar([[Gt[i, l] for l in F] for i in S], np.prod(rmax[list(S)], axis=0))
                lam = [sum(inv[j][i] * ct[F[j]] for j in range(k)) for i in range(k)]
                for i in range(k):
                    clear &= lam[i] * rmax[S[i]] > cs
                ups = []
                for l in X:
                    mu = ct[l] - sum(lam[i] * Gt[S[i], l] for i in range(k)) if k else ct[l]
                    clear &= (np.abs(mu) > cs) & wide[l]
                    ups.append(mu > 0)
                w = np.flatnonzero(clear)
                if w.size == 0:
                    continue
                # primal part on the dual-feasible ones only
                x: list = [None] * p
                for col, l in enumerate(X):
                    x[l] = np.where(ups[col][w], hit[l, w], lot[l, w])
                rhs = [ht[S[i], w] - sum(Gt[S[i], l, w] * x[l] for l in X) if X else ht[S[i], w] for i in range(k)]
                ok = np.ones(w.size, dtype=bool)
                for j, l in enumerate(F):
                    x[l] = sum(inv[j][i][w] * rhs[i] for i in range(k))
                    ok &= np.isfinite(x[l])
                    if l < q:
                        ok &= (x[l] - lot[l, w] > tau * (1.0 + np.abs(lot[l, w]))) & \
                              (hit[l, w] - x[l] > tau * (1.0 + np.abs(hit[l, w])))
                for i in range(R0):
                    if i in S:
                        continue
                    Gi = Gt[i][:, w]
                    lhs = sum(Gi[l] * x[l] for l in range(p))
                    size = 1.0 + np.abs(ht[i, w]) + sum(np.abs(Gi[l]) * np.abs(x[l]) for l in range(p))
                    ok &= ht[i, w] - lhs > tau * size
            if not ok.any():
                continue
            wo = w[ok]
            g = ids[wo]
            done[g] = True
            xw = np.stack([x[l][ok] for l in range(p)], axis=1)
            bx[g] = xw
            bv[g] = sum(c[g, l] * xw[:, l] for l in range(p))
            rows = np.empty((g.size, p), dtype=np.intp)
            rows[:, :k] = S
            for col, l in enumerate(X):
                rows[:, k + col] = np.where(ups[col][wo], hi_row(l), lo_row(l))
            bact[g] = np.sort(rows, axis=1)
            keep = np.ones(ids.size, dtype=bool)
            keep[wo] = False
            if keep.sum() < 0.75 * ids.size:  # compact the open set (its arrays) now and then
                ids = ids[keep]
                Gt, ht, ct, lot, hit, cs, rmax, wide = planar(ids)
            else:
                cs = np.where(keep, cs, np.inf)  # closed: no basis can be clear any more
        return done, bx, bv, bact

    def _box_enumerate(self, G: np.ndarray, h: np.ndarray, c: np.ndarray, R0: int, q: int, lo_first: bool
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Pass (2) of :meth:`_solve_box`: every candidate vertex; ``(status, x, value, active)``."""
        n, p = c.shape
        groups = self._box_groups(R0, q, p, lo_first)
        tol = self.feas_tol
        G0, h0, lo, hi = self._box_bounds(G, h, R0, q, lo_first)
        bound = h0 + tol * (1.0 + np.abs(h0))  # (n, R0)
        hi_b = hi + tol * (1.0 + np.abs(hi))
        lo_b = lo - tol * (1.0 + np.abs(lo))
        # a variable at one bound must satisfy the other one's row (the general path checks it)
        at_lo_ok = lo <= hi_b
        at_hi_ok = hi >= lo_b
        rmax = np.maximum(np.abs(G0).max(axis=-1), SCALE_FLOOR)  # (n, R0)
        best = np.full(n, -np.inf)
        rank = np.full(n, np.iinfo(np.intp).max)
        bx = np.full((n, p), np.nan)
        bact = np.full((n, p), -1, dtype=np.intp)
        for S, F, X, pat, ranks, rows in groups:
            k, P = len(S), pat.shape[0]
            x = np.empty((n, P, p))
            feas = np.ones((n, P), dtype=bool)
            for col, l in enumerate(X):  # variables at a bound: lo or hi per pattern
                up = pat[:, col]
                x[:, :, l] = np.where(up[None, :], hi[:, l, None], lo[:, l, None])
                feas &= np.where(up[None, :], at_hi_ok[:, l, None], at_lo_ok[:, l, None])
            if k:
                Si = list(S)
                M = G0[:, Si][:, :, list(F)]  # (n, k, k)
                rhs = np.broadcast_to(h0[:, None, Si], (n, P, k)).copy()
                for l in X:
                    rhs -= G0[:, None, Si, l] * x[:, :, l, None]
                xf, ok = _solve_multi(M, rhs, np.prod(rmax[:, Si], axis=1))
                feas &= ok[:, None]
                for col, l in enumerate(F):
                    xl = xf[:, :, col]
                    x[:, :, l] = xl
                    feas &= np.isfinite(xl)
                    if l < q:
                        feas &= (xl <= hi_b[:, l, None]) & (xl >= lo_b[:, l, None])
            for i in range(R0):
                lhs = G0[:, i, 0, None] * x[:, :, 0]
                for l in range(1, p):
                    lhs += G0[:, i, l, None] * x[:, :, l]
                feas &= lhs <= bound[:, i, None]
            obj = c[:, 0, None] * x[:, :, 0]
            for l in range(1, p):
                obj += c[:, l, None] * x[:, :, l]
            obj = np.where(feas, obj, -np.inf)
            # best per LP within the group (ties: smallest rank), then against the running best
            o = np.argsort(ranks, kind="stable")
            ob = obj[:, o]
            j = np.argmax(ob, axis=1)
            gj = o[j]
            go = ob[np.arange(n), j]
            gr = ranks[gj]
            upd = (go > best) | ((go == best) & (gr < rank) & np.isfinite(go))
            if upd.any():
                best = np.where(upd, go, best)
                rank = np.where(upd, gr, rank)
                bx[upd] = x[upd, gj[upd]]
                bact[upd] = rows[gj[upd]]
        anyf = np.isfinite(best)
        st = np.where(anyf, int(LPStatus.OPTIMAL), int(LPStatus.INFEASIBLE)).astype(np.int8)
        return (st, np.where(anyf[:, None], bx, np.nan), np.where(anyf, best, np.nan),
                np.where(anyf[:, None], bact, -1))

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
            x, ok = _solve_small(M, r, tol=LP_SINGULAR_REL)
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
