"""The engine's outcome: verdict codes, UNCERTAIN reasons, and the class of every problem.

The engine works on int8 arrays; :class:`VerdictCode` and :class:`UncertainReason` name their
values, :class:`BatchOutcome` holds a batch's decisions (certificates are built on demand) and
:func:`settle` turns the vertex-level evidence of the CERTAIN side
(:mod:`prts_verify.reach.certain`) and the ABSENT side (:mod:`prts_verify.reach.absent`) into
one class per problem.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from prts_verify.reach.certificates import Certificate, CertificateKind
from prts_verify.reach.conditions import ControlSet, EdgeProblem
from prts_verify.verdict import EdgeClass

if TYPE_CHECKING:
    from prts_verify.reach.certain import ControlProposals

__all__ = ["BatchOutcome", "Decision", "UncertainReason", "VerdictCode", "settle"]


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
    # the same with no perturbation at all (an own model's conditions (1a)-(2b)): a near-tie
    TIE = 4

    @property
    def text(self) -> str:
        """The reason string the verdict carries."""
        return _WHY[int(self)]


_SOLVER, _UNVERIFIED, _BETWEEN, _OVERFLOW, _TIE = (int(r) for r in UncertainReason)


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
    "a near-tie: at some vertex the best velocity across the exit facet is too close to zero to prove it "
    "positive or to prove it zero or negative (e.g. an almost zero velocity at the vertex, or the control "
    "that would push out just inside the boundary of P_u), so the facet is neither proved crossable nor "
    "proved closed",
)


def settle(P_u: ControlSet, Ms: np.ndarray, off: np.ndarray, controls: ControlProposals, refuted: np.ndarray,
           upper: np.ndarray, fbad: np.ndarray, ys: dict, over: np.ndarray) -> BatchOutcome:
    """The class of every problem from its vertex-level evidence.

    CERTAIN where every vertex control verified; ABSENT where some vertex's expanded system is
    refuted on every piece (the refuting vertex is the one with the most negative rigorous
    bound, the first on ties); else UNCERTAIN with its :class:`UncertainReason`: overflow,
    solver trouble, positive margins that did not verify, or a narrowed system infeasible
    where the expanded one is feasible.

    Parameters
    ----------
    P_u : ControlSet
        The control set of the batch.
    Ms, off : (N,) and (N+1,) int arrays
        Vertices per problem and their offsets into the vertex-level arrays.
    controls : ControlProposals
        The CERTAIN side (:func:`prts_verify.reach.certain.propose_vertex_controls`).
    refuted, upper, fbad : (Ntot,) arrays
        The ABSENT side (:func:`prts_verify.reach.absent.refute_vertices`): refuted vertices,
        their rigorous bounds, and where a Farkas proposal met solver trouble.
    ys : dict
        Farkas multipliers per piece, for the certificates built on demand.
    over : (N,) bool array
        Problems whose rows reach the float64 range (never decided).
    """
    N = int(Ms.shape[0])
    certain = controls.certain(off)
    marg, vbad = controls.marg, controls.vbad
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
    # with no perturbation (eps_B = delta = rho = 0) "narrowed infeasible, expanded feasible" is a tie
    why[(cls == _UNCERTAIN) & (why == _BETWEEN) & ~controls.perturbed] = _TIE
    return BatchOutcome(P_u, off, cls, controls.U, marg, controls.lower, ref, upper, ys, why, controls.eps_pos)
