"""The batched decision engine: LP proposals for many vertex systems, then certificates.

Float proposes, exact disposes (docs/ARCHITECTURE.md#layers-and-style). For a list of :class:`EdgeProblem` s:

1. **CERTAIN side** (narrowed rows). For every vertex, maximize the narrowed strict row over
   the non-strict rows and ``P_u``, both tightened by ``LP_TIGHTEN`` (relative to the row
   size) so that the float optimum satisfies them exactly and not just to solver tolerance.
   With ``eps_B > 0`` the narrowed set is the union over the ``2^m`` closed sign orthants of
   linear pieces (``|u| = sigma * u`` there), solved either piecewise (``formulation=
   "orthant"``) or as the single LP in ``(u, t)``, ``t >= |u|`` (``"t"``;
   docs/specification.md#erratum-5 says they are equal, and the tests check it). An edge is
   CERTAIN when every vertex control passes the rigorous check.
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

import enum
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from prts_verify.errors import DimensionError, OptionError
from prts_verify.numeric import (
    KKT_SIGN_TOL,
    LP_MARGIN_TOL,
    LP_SINGULAR_REL,
    LP_TIGHTEN,
    PHASE1_FARKAS_MARGIN,
    PHASE1_POSITIVE_TOL,
    ROW_OVERFLOW_LIMIT,
    SCALE_FLOOR,
)
from prts_verify.reach.certificates import (
    Certificate,
    CertificateKind,
    check_controls_float,
    check_farkas_float,
    farkas_piece_bound_exact,
    vertex_control_exact,
)
from prts_verify.reach.conditions import ControlSet, EdgeProblem, Side
from prts_verify.reach.lp import LPBackend, LPBatch, LPResult, LPStatus, get_backend
from prts_verify.reach.rigorous import float_up, is_float_exact
from prts_verify.reach.rows import VertexRows, flatten
from prts_verify.verdict import EdgeClass

__all__ = ["BatchOutcome", "Decision", "UncertainReason", "VerdictCode", "decide", "decide_rows"]

# Cap on the normalized Farkas multipliers of the dual LP (rows scaled to max-abs 1). Large
# enough that an infeasible non-strict part drives the bound far below zero, small enough to
# keep the dual LP well conditioned; the cap only limits what can be proved, never soundness.
_DUAL_CAP = 1e6

# Reuse the narrowed LP's optimal vertex on the ABSENT side where eps_B = delta = rho = 0
# (decide_rows, _refute_piece). Off: the expanded primal LP is solved as before (tests compare).
_REUSE_NARROWED = True


class VerdictCode(enum.IntEnum):
    """The engine's per-problem class in its int8 arrays (``BatchOutcome.cls``); ``edge_class``
    gives the :class:`~prts_verify.graph.EdgeClass` it stands for."""

    CERTAIN = 0
    ABSENT = 1
    UNCERTAIN = 2

    @property
    def edge_class(self) -> EdgeClass:
        """The edge class this code stands for."""
        return _CLASSES[int(self)]


_CERTAIN, _ABSENT, _UNCERTAIN = int(VerdictCode.CERTAIN), int(VerdictCode.ABSENT), int(VerdictCode.UNCERTAIN)


class UncertainReason(enum.IntEnum):
    """Why a problem stayed UNCERTAIN (``BatchOutcome.why``, int8); ``text`` is the verdict's reason."""

    SOLVER_TROUBLE = 0
    CONTROLS_DID_NOT_VERIFY = 1
    NARROWED_INFEASIBLE_EXPANDED_FEASIBLE = 2
    OVERFLOW = 3

    @property
    def text(self) -> str:
        """The reason string the verdict carries."""
        return _WHY[int(self)]


_SOLVER, _UNVERIFIED, _BETWEEN, _OVERFLOW = (int(r) for r in UncertainReason)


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
    """Float rows ``D u <= d`` of the tightened piece (:meth:`ControlSet.tightened_rows`)."""
    return P_u.tightened_rows(tighten, sigma)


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
        bad |= _bad_status(res.status)
        marg = np.where(okst, res.value + r, -np.inf)
        best_u = np.where(okst[:, None], res.x[:, :m], np.nan)
        return best_u, marg, bad, None
    sigmas = list(P_u.signs) if perturbed else [None]
    single = None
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
        bad |= _bad_status(res.status)
        marg = np.where(okst, res.value + r, -np.inf)
        upd = marg > best
        best = np.where(upd, marg, best)
        best_u = np.where(upd[:, None], res.x, best_u)
        single = (res, (a, r, g, rg)) if sigma is None else None
    return best_u, best, bad, single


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
    from prts_verify.reach.lp import _solve_small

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
    from prts_verify.reach.lp import _solve_small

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


@dataclass(frozen=True, eq=False)
class BatchOutcome:
    """Array form of the decisions of one batch (certificates are built on demand).

    ``cls`` (N,) int8 :class:`VerdictCode` values; ``off`` (N+1,) vertex offsets;
    ``U`` (Ntot, m) proposed narrowed controls; ``marg``/``lower`` (Ntot,) proposed / rigorous
    narrowed slacks; ``ref`` (N,) refuting vertex (-1); ``upper`` (Ntot,) ABSENT bounds;
    ``ys`` sigma -> (Ntot, Rmax) Farkas multipliers; ``why`` (N,) :class:`UncertainReason` of UNCERTAIN.
    """

    P_u: ControlSet
    off: np.ndarray
    cls: np.ndarray
    U: np.ndarray
    marg: np.ndarray
    lower: np.ndarray
    ref: np.ndarray
    upper: np.ndarray
    ys: dict
    why: np.ndarray
    eps_pos: np.ndarray

    def __len__(self) -> int:
        return self.cls.shape[0]

    @property
    def edge_classes(self) -> list[EdgeClass]:
        """The class of every problem of the batch."""
        return [_CLASSES[c] for c in self.cls.tolist()]

    def margin(self, k: int) -> float:
        """The ``margin`` of :class:`Decision` for problem ``k``."""
        c = int(self.cls[k])
        sl = slice(int(self.off[k]), int(self.off[k + 1]))
        if c == _CERTAIN:
            return float(self.marg[sl].min())
        if c == _ABSENT:
            return float(self.upper[int(self.off[k]) + int(self.ref[k])])
        vm = self.marg[sl]
        return float(vm.min()) if np.all(np.isfinite(vm)) else float("nan")

    def margins(self) -> np.ndarray:
        """Per-problem ``margin`` of :class:`Decision`, vectorized."""
        N = len(self)
        mn = np.minimum.reduceat(self.marg, self.off[:-1]) if N else np.zeros(0)
        fin = np.logical_and.reduceat(np.isfinite(self.marg), self.off[:-1]) if N else np.zeros(0, bool)
        out = np.where(fin, mn, np.nan)
        out = np.where(self.cls == _CERTAIN, mn, out)
        ab = self.cls == _ABSENT
        if ab.any():
            out[ab] = self.upper[self.off[:-1][ab] + self.ref[ab]]
        return out

    def slack_lowers(self) -> np.ndarray:
        """Per problem: the rigorous lower bound of the narrowed strict row (CERTAIN), else NaN."""
        N = len(self)
        lo = np.minimum.reduceat(self.lower, self.off[:-1]) if N else np.zeros(0)
        return np.where(self.cls == _CERTAIN, lo, np.nan)

    def reason(self, k: int) -> str:
        """The reason string of problem ``k``."""
        c = int(self.cls[k])
        if c == _CERTAIN:
            return "vertex controls verified"
        if c == _ABSENT:
            return f"expanded system infeasible at vertex {int(self.ref[k])}"
        return _WHY[int(self.why[k])]

    def reasons(self) -> list[str]:
        """``[self.reason(k) for k in range(len(self))]`` (one string per distinct reason)."""
        memo: dict[tuple[int, int], str] = {}
        out = []
        for c, j, w in zip(self.cls.tolist(), self.ref.tolist(), self.why.tolist()):
            key = (c, j if c == _ABSENT else w)
            r = memo.get(key)
            if r is None:
                r = memo[key] = ("vertex controls verified" if c == _CERTAIN else
                                 f"expanded system infeasible at vertex {j}" if c == _ABSENT else _WHY[w])
            out.append(r)
        return out

    def certificate(self, k: int, problem: EdgeProblem) -> Certificate | None:
        """The certificate of problem ``k`` (None when UNCERTAIN), built now."""
        c = int(self.cls[k])
        sl = slice(int(self.off[k]), int(self.off[k + 1]))
        if c == _CERTAIN:
            return Certificate(CertificateKind.VERTEX_CONTROLS, problem, controls=self.U[sl])
        if c == _ABSENT:
            j = int(self.ref[k])
            p = int(self.off[k]) + j
            sigmas = self.P_u.signs if problem.eps_B > 0 else [None]
            R_j = len(problem.nonstrict_facets(j))
            pieces = tuple((s, self.ys[s][p, :R_j].copy()) for s in sigmas if self.P_u.piece_vertices(s) is not None)
            return Certificate(CertificateKind.FARKAS, problem, vertex=j, pieces=pieces)
        return None

    def decision(self, k: int, problem: EdgeProblem) -> Decision:
        """The :class:`Decision` of problem ``k``."""
        sl = slice(int(self.off[k]), int(self.off[k + 1]))
        c = int(self.cls[k])
        slack = float(self.lower[sl].min()) if c == _CERTAIN else float("nan")
        return Decision(_CLASSES[c], self.certificate(k, problem), self.margin(k), slack, self.reason(k),
                        self.marg[sl].copy())


_CLASSES = (EdgeClass.CERTAIN, EdgeClass.ABSENT, EdgeClass.UNCERTAIN)
# indexed by UncertainReason
_WHY = (
    "LP solver inaccurate or failed; no verified certificate",
    "positive narrowed margins but the vertex controls did not verify",
    "narrowed system infeasible at some vertex but the expanded system is feasible at every vertex",
    "overflow: the vertex rows reach the float64 range (|value| > 1e300), not decided",
)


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
        blocks = {R: _select(rows, ~over[rows.job]) for R, rows in blocks.items()}
        blocks = {R: rows for R, rows in blocks.items() if rows.Q}
    off = np.concatenate([[0], np.cumsum(Ms)]).astype(np.intp)
    Ntot = int(off[-1])
    m = P_u.m
    U = np.full((Ntot, m), np.nan)
    marg = np.full(Ntot, -np.inf)
    lower = np.full(Ntot, -np.inf)
    vok = np.zeros(Ntot, dtype=bool)
    vbad = np.zeros(Ntot, dtype=bool)
    eps_pos = np.zeros(N, dtype=bool)
    # own-model reuse: where eps_B = rho = 0 the narrowed and expanded rows have the same
    # coefficients a, g (only the right-hand sides differ: by LP_TIGHTEN and by 2 ||n|| delta,
    # delta being the model enclosure of a true linearization), so the narrowed LP's optimal
    # vertex proposes the Farkas multipliers of the ABSENT side (see _refute_piece)
    nar: dict[int, tuple] = {}
    for R_b, rows in blocks.items():
        eps_pos[rows.job] = rows.eps > 0
        u, mg, bad, nres = _propose_narrowed(rows, P_u, be, formulation, tighten)
        if _REUSE_NARROWED and nres is not None and nres[0].active is not None:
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
    certain = np.logical_and.reduceat(vok, off[:-1]) if N else np.zeros(0, dtype=bool)

    # ABSENT side --------------------------------------------------------------------------
    refuted = np.zeros(Ntot, dtype=bool)
    upper = np.full(Ntot, np.inf)
    fbad = np.zeros(Ntot, dtype=bool)
    Rmax = max(blocks) if blocks else 0
    ys: dict[tuple | None, np.ndarray] = {}
    if absent and not certain.all():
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
                sub = _select(rows, s2)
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
                        keep[idx] = _expanded_may_be_infeasible(_select(sub, idx), sigma, P_u, be, LP_MARGIN_TOL)
                    if not keep.all():
                        s2 = s2.copy()
                        s2[np.nonzero(s2)[0][~keep]] = False
                        if not s2.any():
                            continue
                        sub = _select(rows, s2)
                pos = off[sub.job] + sub.j
                all_ok = np.ones(sub.Q, dtype=bool)
                worst = np.full(sub.Q, -np.inf)
                for sigma in sigmas:
                    if sigma not in ys:
                        ys[sigma] = np.full((Ntot, Rmax), np.nan)
                    live = np.nonzero(all_ok)[0]
                    if live.size == 0:
                        break
                    sv = _select(sub, live) if live.size < sub.Q else sub
                    pre = None
                    if sigma is None and R_b in nar:
                        nres, coef, nmg, nmask = nar[R_b]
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

    cls = np.full(N, _UNCERTAIN, dtype=np.int8)
    ref = np.full(N, -1, dtype=np.intp)
    why = np.zeros(N, dtype=np.int8)
    cls[certain] = _CERTAIN
    rest = np.nonzero(~certain)[0]
    if rest.size and np.all(Ms > 0):
        # refuting vertex: the one with the most negative rigorous bound (first one on ties,
        # as np.argmin), vectorized over the vertex segments
        ub = np.where(refuted, upper, np.inf)
        seg = np.repeat(np.arange(N), Ms)
        segmin = np.minimum.reduceat(ub, off[:-1])
        hit = np.flatnonzero((ub == segmin[seg]) & ~certain[seg])
        sh = seg[hit]
        first = hit[np.concatenate([[True], sh[1:] != sh[:-1]])] if hit.size else hit
        jpos = np.full(N, -1, dtype=np.intp)
        jpos[seg[first]] = first
        isab = ~certain & (jpos >= 0) & np.isfinite(segmin) & refuted[np.maximum(jpos, 0)]
        cls[isab] = _ABSENT
        ref[isab] = jpos[isab] - off[:-1][isab]
        unc = ~certain & ~isab
        anybad = np.logical_or.reduceat(vbad | fbad, off[:-1])
        allpos = np.logical_and.reduceat(marg > 0, off[:-1])
        why[unc] = np.where(anybad[unc], _SOLVER, np.where(allpos[unc], _UNVERIFIED, _BETWEEN))
        why[unc & over] = _OVERFLOW
    elif rest.size:
        ub = np.where(refuted, upper, np.inf)
        for k in rest.tolist():
            sl = ub[off[k]:off[k + 1]]
            j = int(np.argmin(sl))
            if np.isfinite(sl[j]) and refuted[off[k] + j]:
                cls[k] = _ABSENT
                ref[k] = j
            else:
                s_ = slice(off[k], off[k + 1])
                if over[k]:
                    why[k] = _OVERFLOW
                elif vbad[s_].any() or fbad[s_].any():
                    why[k] = _SOLVER
                elif np.all(marg[s_] > 0):
                    why[k] = _UNVERIFIED
                else:
                    why[k] = _BETWEEN
    return BatchOutcome(P_u, off, cls, U, marg, lower, ref, upper, ys, why, eps_pos)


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
    okk, upk = check_farkas_float(_select(sub, idx), sigma, Wf, yk[idx])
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

    Where the tightened piece is empty (``_domain_rows`` gives None) nothing is claimed: the
    callers only pass full-dimensional pieces, so this cannot happen for a valid ``P_u``, and
    an empty piece is no evidence of absence."""
    if pre is not None and sub.R > 0:
        return _refute_reused(sub, sigma, P_u, be, problem_of, exact_fallback, pre)
    Q, R = sub.Q, sub.R
    Wf, w_exact = _piece(P_u, sigma)
    sarr = None if sigma is None else np.asarray(sigma, dtype=float)
    ok, up, y, bad = _refutation_outputs(Q, R)
    # primal screen with KKT multipliers
    dom = _domain_rows(P_u, sigma, 0.0)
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
        sv = _select(sub, rest)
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
    dom = _domain_rows(P_u, sigma, 0.0)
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
        ok2, up2, y2, bad2 = _refute_piece(_select(sub, rest), sigma, P_u, be, problem_of, exact_fallback)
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


def _select(rows: VertexRows, sel: np.ndarray) -> VertexRows:
    return VertexRows(**{k: getattr(rows, k)[sel] for k in rows.__dataclass_fields__})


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
