"""Prop. 1 with the tighter B-term :math:`\\varepsilon_B \\|n\\| \\|u\\|_2`: one SOCP per vertex
(docs/specification.md#erratum-5).

Why
---
Prop. 1 bounds the B-difference term as :math:`|n^\\top (B_s - B_r) u| \\le \\varepsilon_B \\|n\\|
\\|u\\|_1` (sign orthants, or ``t >= |u|``). The true bound is the Euclidean one,

.. math::  |n^\\top (B_s - B_r) u| \\le \\|n\\|\\,\\|B_s - B_r\\|_2\\,\\|u\\|_2 \\le \\varepsilon_B \\|n\\| \\|u\\|_2 ,

and :math:`\\|u\\|_2 \\le \\|u\\|_1`, so the rows below are implied by the L1 rows: every control
that passes the L1 form passes this one (it is never more conservative, strictly less so as
soon as two components of ``u`` are non-zero and :math:`\\varepsilon_B > 0`).

Rows (vertex ``j`` of the *unexplored* source cell, reference model ``(A_r, B_r, c_r)``,
:math:`\\nu_i \\ge \\|n_i\\|` the rigorous rational norm bounds of :class:`CellGeometry`,
:math:`\\delta_j` the vertex bound of the pair, :math:`\\rho` the nonlinear margin)

.. math::
   n_e^\\top (A_r v_j + c_r) + n_e^\\top B_r u - \\nu_e(\\varepsilon_B s + \\delta_j + \\rho) &> 0 \\\\
   n_i^\\top (A_r v_j + c_r) + n_i^\\top B_r u + \\nu_i(\\varepsilon_B s + \\delta_j + \\rho) &\\le 0,
   \\quad i \\in W_j \\setminus \\{e\\} \\\\
   u \\in P_u,\\quad s &\\ge \\|u\\|_2 .

Soundness: for the true centre model ``(A_s, B_s, c_s)`` of the source,
:math:`n^\\top(A_s v + B_s u + c_s)` differs from :math:`n^\\top(A_r v + B_r u + c_r)` by at most
:math:`\\|n\\|(\\delta_j + \\varepsilon_B \\|u\\|_2)`; the rows hold with any :math:`s \\ge \\|u\\|_2`,
so the true conditions (1a)-(2b) hold with the same controls (and with ``rho`` for the true
nonlinear system at ``soundness="nonlinear"``, exactly as for the L1 form).

Proposal
--------
Per vertex: maximize the strict-row slack over ``(u, s)`` subject to the non-strict rows, the
rows of :math:`P_u` (both tightened by a small relative margin so that the interior-point answer
lands inside), ``s <= max_{P_u} ||u|| + 1`` (keeps the set compact when ``eps_B = 0``) and the
cone :math:`(s, u) \\in \\mathcal{Q}^{m+1}` (Clarabel ``SecondOrderConeT``). The ``M`` vertex
SOCPs of one edge share no variable and are solved in ONE Clarabel call (block-diagonal); the
optimum of the sum is the optimum of every block (all blocks feasible, each bounded). Only the
status ``Solved`` is used: ``AlmostSolved``, infeasible, or a solver exception give UNCERTAIN.
If the exact check rejects the answer, the solve is repeated with a larger tightening
(``_TIGHTEN``), then the edge is UNCERTAIN.

Certification
-------------
The solver output is only a proposal. The controls ``u_j`` (floats, hence exact rationals) are
checked in :class:`fractions.Fraction` arithmetic: :math:`u_j \\in P_u` exactly, and every row
with ``s`` replaced by the rational upper bound
:math:`\\bar s_j = \\min(\\mathrm{sqrt\\_upper}(\\sum_k u_{jk}^2), \\|u_j\\|_1) \\ge \\|u_j\\|_2`
(:func:`prts_verify.reach.rigorous.sqrt_upper` on the exact sum of squares; the ``||u||_1`` arm
makes the check at least as permissive as the L1 check on the same ``u`` even where the square
root rounds up). CERTAIN needs every strict row ``> 0`` and every non-strict row ``<= 0`` at every
vertex; the :class:`SocpCertificate` (problem + controls) repeats that check from scratch in
:meth:`SocpCertificate.verify`. The verdict's ``slack_lower`` is the exact minimum strict-row
value rounded down (a valid ``c1`` of the time bound, docs/specification.md#erratum-9). This option only ever
proves CERTAIN: everything else is UNCERTAIN (ABSENT stays with Prop. 2, whose union is not
convex).

Numbers (paper problem, 20x20 grid, ``P_u = [-5, 5]^2``, ``L_df = L_g = 0.03``, true centre
models as references, every ordered adjacent pair (r, s) and every exit of ``s``;
``tests/reach/test_socp.py``): ``bounds="tight"``: 5848 classifications, L1 CERTAIN 2875,
SOCP CERTAIN 3126 (+251, every L1 CERTAIN kept); combined over references 823 -> 884 of the 1520
candidate edges (+61; ground truth: 1041 CERTAIN). ``bounds="paper"``: 1626 -> 1765 (+139),
combined 475 -> 514 (+39). Cost: ~1 ms per edge (one Clarabel call + the exact check), about
10x the batched L1 path; 6 s for the whole grid. With ``m = 1`` the rows coincide with the L1
ones (no gain, by construction).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from prts_verify.dynamics.affine import AffineModel
from prts_verify.errors import CertificateError
from prts_verify.numeric import SCALE_FLOOR, SOCP_TIGHTEN
from prts_verify.reach.certificates import CertificateKind
from prts_verify.reach.conditions import EdgeProblem
from prts_verify.reach.lp import LPStatus
from prts_verify.reach.lp.solvers import solve_socp
from prts_verify.reach.predict import prediction_problem
from prts_verify.reach.rigorous import sqrt_upper
from prts_verify.verdict import EdgeClass, EdgeVerdict

__all__ = ["SocpCertificate", "decide_socp", "predict_edge_socp", "socp_vertex_value", "solve_socp"]

# Relative tightening of the non-strict and P_u rows of the proposal, tried in turn.
_TIGHTEN = SOCP_TIGHTEN

SOCP_KIND = CertificateKind.SOCP


# ----------------------------------------------------------------------------- exact check
def _exact_model(model: AffineModel) -> tuple[list[list[Fraction]], list[list[Fraction]], list[Fraction]]:
    A = [[Fraction(x) for x in row] for row in model.A.tolist()]
    B = [[Fraction(x) for x in row] for row in model.B.tolist()]
    c = [Fraction(x) for x in model.c.tolist()]
    return A, B, c


def _norm2_upper(u: tuple[Fraction, ...]) -> Fraction:
    """A rational upper bound of ``||u||_2``, never above ``||u||_1``."""
    return min(sqrt_upper(sum((x * x for x in u), Fraction(0))), sum((abs(x) for x in u), Fraction(0)))


def _row_value(problem: EdgeProblem, exact: tuple, j: int, i: int, u: tuple[Fraction, ...], s: Fraction) -> Fraction:
    """Exact value of the SOCP row ``i`` at vertex ``j`` for control ``u`` and ``s >= ||u||_2``."""
    A, B, c = exact
    nrm = problem.cell.normals[i]
    v = problem.cell.vertices[j]
    n, m = problem.cell.n, problem.model.m
    sgn = -1 if i == problem.exit_facet else 1
    nb = Fraction(float(problem.cell.norm_ub[i]))
    extra = Fraction(problem.eps_B) * s + Fraction(float(problem.delta[j])) + Fraction(problem.rho)
    val = Fraction(0)
    for k in range(n):
        if nrm[k] == 0:
            continue
        drift = sum((A[k][l] * v[l] for l in range(n)), Fraction(0)) + c[k]
        drive = sum((B[k][l] * u[l] for l in range(m)), Fraction(0))
        val += nrm[k] * (drift + drive)
    return val + sgn * nb * extra


def socp_vertex_value(problem: EdgeProblem, j: int, u: object, *, exact: tuple | None = None) -> Fraction | None:
    """Exact check of one vertex control against the SOCP rows (see module doc).

    Returns the exact strict-row value (``> 0``) if ``u`` is in ``P_u`` and every row holds with
    ``s`` the rational upper bound of ``||u||_2``; else ``None``.

    Parameters
    ----------
    problem : EdgeProblem
        The edge (source cell, exit facet, reference model, ``P_u``, ``eps_B``, ``delta``,
        ``rho``).
    j : int
        The vertex ``v_j`` of the source cell whose rows are checked: the strict row of the
        exit facet and the non-strict rows of :meth:`EdgeProblem.nonstrict_facets`.
    u : (m,) float array
        The proposed control ``u_j``, taken at its exact binary value.
    exact : tuple, optional
        The model's ``(A, B, c)`` as Fraction lists, when the caller checks many vertices of one
        problem (computed from ``problem.model`` otherwise).

    Notes
    -----
    Paper: Prop. 1 (narrow ineq) with the B-term ``eps_B ||n|| ||u||_2`` (docs/specification.md#erratum-5).
    """
    ua = np.asarray(u, dtype=np.float64).reshape(-1)
    if ua.shape != (problem.model.m,) or not np.all(np.isfinite(ua)):
        return None
    uq = tuple(Fraction(float(x)) for x in ua)
    U = problem.P_u
    if U.is_box:
        if not all(a <= x <= b for a, x, b in zip(U.lo, uq, U.hi)):
            return None
    elif not U.contains_exact(uq):
        return None
    ex = exact if exact is not None else _exact_model(problem.model)
    s = _norm2_upper(uq)
    val = _row_value(problem, ex, j, problem.exit_facet, uq, s)
    if not val > 0:
        return None
    for i in problem.nonstrict_facets(j):
        if not _row_value(problem, ex, j, i, uq, s) <= 0:
            return None
    return val


def _check_all(problem: EdgeProblem, controls: np.ndarray) -> list[Fraction] | None:
    U = np.asarray(controls, dtype=np.float64)
    if U.shape != (problem.cell.M, problem.model.m) or not np.all(np.isfinite(U)):
        return None
    ex = _exact_model(problem.model)
    vals = []
    for j in range(problem.cell.M):
        v = socp_vertex_value(problem, j, U[j], exact=ex)
        if v is None:
            return None
        vals.append(v)
    return vals


@dataclass(frozen=True, eq=False)
class SocpCertificate:
    """Vertex controls that satisfy the SOCP rows of Prop. 1 (see module doc).

    Attributes
    ----------
    problem : EdgeProblem
        Source cell, exit facet, reference model, ``P_u``, ``eps_B``, ``delta``, ``rho``.
    controls : (M, m) float array
        One control per vertex of the source cell.
    """

    problem: EdgeProblem
    controls: np.ndarray
    kind: CertificateKind = SOCP_KIND

    def __post_init__(self) -> None:
        if not isinstance(self.problem, EdgeProblem):
            raise CertificateError(f"SocpCertificate: expected an EdgeProblem, got {type(self.problem).__name__}")
        U = np.array(self.controls, dtype=np.float64)
        if U.shape != (self.problem.cell.M, self.problem.model.m):
            raise CertificateError(
                f"controls: expected shape ({self.problem.cell.M}, {self.problem.model.m}), got {U.shape}")
        U.setflags(write=False)
        object.__setattr__(self, "controls", U)
        if self.kind != SOCP_KIND:
            raise CertificateError(f"SocpCertificate: kind must be {SOCP_KIND}, got {self.kind!r}")

    def verify(self, *, exact: bool = True) -> bool:
        """Re-verify from scratch, exactly in rationals (``exact`` is accepted for interface
        compatibility with :class:`prts_verify.reach.Certificate`; the check is always exact)."""
        return _check_all(self.problem, self.controls) is not None

    def slack_exact(self) -> Fraction | None:
        """The exact minimum over vertices of the strict-row value (None if it does not verify)."""
        vals = _check_all(self.problem, self.controls)
        return None if vals is None else min(vals)


# ----------------------------------------------------------------------------- proposal
def _build(problem: EdgeProblem, tighten: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, list[int], np.ndarray]:
    """The block-diagonal SOCP of all vertices of one edge; returns ``(q, A, b, n_lin, socs, r0)``
    with ``r0`` the constant parts of the strict rows (to recover the slack per vertex)."""
    geom, mdl, U = problem.cell, problem.model, problem.P_u
    m, M, e = mdl.m, geom.M, problem.exit_facet
    p = m + 1  # (u, s) per vertex
    Nf, V, nb = geom.normals_float, geom.vertices_float, geom.norm_ub
    eps = problem.eps_B
    H, h_t = U.tightened_hrep(tighten)
    s_cap = U.norm_max_upper + 1.0
    lin_A: list[np.ndarray] = []
    lin_b: list[float] = []
    soc_A: list[np.ndarray] = []
    q = np.zeros(M * p)
    r0 = np.zeros(M)
    for j in range(M):
        off = j * p
        drift = mdl.A @ V[j] + mdl.c
        extra = float(problem.delta[j]) + problem.rho
        q[off:off + m] = -(Nf[e] @ mdl.B)
        q[off + m] = eps * nb[e]
        r0[j] = float(Nf[e] @ drift) - nb[e] * extra
        for i in problem.nonstrict_facets(j):
            row = np.zeros(M * p)
            row[off:off + m] = Nf[i] @ mdl.B
            row[off + m] = eps * nb[i]
            rhs = -float(Nf[i] @ drift) - nb[i] * extra
            scale = max(float(np.abs(row).max()), abs(rhs), SCALE_FLOOR)
            lin_A.append(row / scale)
            lin_b.append(rhs / scale - tighten * (np.abs(row).sum() + abs(rhs)) / scale)
        for k in range(H.shape[0]):
            row = np.zeros(M * p)
            row[off:off + m] = H[k]
            lin_A.append(row)
            lin_b.append(float(h_t[k]))
        row = np.zeros(M * p)
        row[off + m] = 1.0
        lin_A.append(row)
        lin_b.append(s_cap)
        blk = np.zeros((p, M * p))
        blk[0, off + m] = -1.0  # cone slack (s, u) = 0 - A x
        blk[1:, off:off + m] = -np.eye(m)
        soc_A.append(blk)
    A = np.vstack(lin_A + soc_A)
    b = np.concatenate([np.asarray(lin_b, dtype=np.float64), np.zeros(M * p)])
    return q, A, b, len(lin_b), [p] * M, r0


def _uncertain(facet: int, reason: str, margin: float = math.nan) -> EdgeVerdict:
    return EdgeVerdict(None, None, facet, EdgeClass.UNCERTAIN, None, margin, f"Prop. 1 (SOCP): {reason}")


def predict_edge_socp(
    cell_s: Any,
    exit_facet: int,
    model_r: AffineModel,
    bound: Any,
    P_u: object,
    *,
    rho: float = 0.0,
) -> EdgeVerdict:
    """Classify one exit of an unexplored cell by Prop. 1 with the ``||u||_2`` B-term (module doc).

    Parameters
    ----------
    cell_s, exit_facet, model_r, bound, P_u, rho
        As for :func:`prts_verify.reach.predict.predict_edge`.

    Returns
    -------
    EdgeVerdict
        CERTAIN with a :class:`SocpCertificate`, or UNCERTAIN (never ABSENT). ``source`` and
        ``target`` are None.

    Raises
    ------
    PartitionError, DimensionError, NonFiniteError
        Bad input, as for :func:`prts_verify.reach.predict.prediction_problem`.
    """
    return decide_socp(prediction_problem(cell_s, exit_facet, model_r, bound, P_u, rho=rho))


def decide_socp(prob: EdgeProblem) -> EdgeVerdict:
    """Prop. 1 with the ``||u||_2`` B-term on an already built problem (its ``delta`` already
    holds the Appendix A term and any model enclosure): CERTAIN with a :class:`SocpCertificate`
    (checked exactly) or UNCERTAIN. ``source``, ``target`` are None.

    Parameters
    ----------
    prob : EdgeProblem
        The edge (:func:`~prts_verify.reach.predict.prediction_problem`): source cell, exit
        facet, reference model, ``P_u``, ``eps_B``, ``delta``, ``rho``.

    Notes
    -----
    Paper: Prop. 1 (narrow ineq) with the tighter B-term ``eps_B ||n|| ||u||_2``
    (docs/specification.md#erratum-5); never ABSENT (Prop. 2's union is not convex).
    """
    geom, model_r = prob.cell, prob.model
    facet = int(prob.exit_facet)
    M, p = geom.M, model_r.m + 1
    reason = "no proposal"
    margin = math.nan
    for tighten in _TIGHTEN:
        q, A, b, n_lin, socs, r0 = _build(prob, tighten)
        status, x = solve_socp(q, A, b, n_lin, socs)
        if status is not LPStatus.OPTIMAL:
            return _uncertain(facet, f"solver {status.name.lower()}")
        xa = np.asarray(x, dtype=np.float64).reshape(-1) if x is not None else np.zeros(0)
        if xa.shape != (M * p,) or not np.all(np.isfinite(xa)):
            return _uncertain(facet, "malformed solver answer")
        X = xa.reshape(M, p)
        slack = -(q.reshape(M, p) * X).sum(axis=1) + r0
        margin = float(slack.min())
        if not margin > 0:
            return _uncertain(facet, "narrowed SOCP slack <= 0", margin)
        cert = SocpCertificate(prob, X[:, : p - 1])
        low = cert.slack_exact()
        if low is not None:
            lo_f = float(low)
            if Fraction(lo_f) > low:
                lo_f = math.nextafter(lo_f, -math.inf)
            return EdgeVerdict(None, None, facet, EdgeClass.CERTAIN, cert, margin,
                               "Prop. 1 (SOCP): vertex controls verified exactly", None, lo_f)
        reason = "proposal failed the exact check"
    return _uncertain(facet, reason, margin)
