"""Certificates of CERTAIN and ABSENT verdicts and their verification (exact and rigorous float).

**CERTAIN** (vertex controls). The certificate is one control :math:`u_j` per vertex. It is
valid when, for every vertex ``j``, the narrowed strict row is :math:`> 0`, every narrowed
non-strict row is :math:`\\le 0` (both evaluated with the exact :math:`|u_j|`, so the
:math:`t \\ge |u|` relaxation of Prop. 1 plays no role in the check) and :math:`u_j \\in P_u`.
By Prop. 1 (docs/specification.md#erratum-5) the true source system then satisfies (1a)-(2b) with the same
controls.

**ABSENT** (robust Lagrangian / Farkas form). For one vertex ``j`` and every closed orthant
piece :math:`D_\\sigma` of :math:`P_u` (or :math:`P_u` itself when :math:`\\varepsilon_B = 0`),
multipliers :math:`y \\ge 0` on the expanded non-strict rows :math:`g_i^\\top u + r_i \\le 0`
give, for every feasible :math:`u \\in D_\\sigma`,

.. math::  a^\\top u + r \\le \\max_{w \\in \\mathrm{vert}(D_\\sigma)}
           \\Bigl(a - \\textstyle\\sum_i y_i g_i\\Bigr)^\\top w - \\sum_i y_i r_i + r .

If the right-hand side is :math:`\\le 0` the expanded strict row cannot hold on
:math:`D_\\sigma`; if it holds on no piece, the expanded system is infeasible at ``v_j``, hence
(Prop. 2) so is the true one, and no vertex-control certificate exists. No equality is needed,
so inexact float multipliers are fine: the check is exact.

**Float path.** Every row is a sum of products of exact float factors; the float path
accepts only if the computed value clears zero by the rigorous bound of
:func:`prts_verify.reach.rigorous.rigorous_sum`. The tests show it never accepts what the
exact check rejects.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from prts_verify.errors import CertificateError
from prts_verify.numeric import gamma_bound
from prts_verify.reach.conditions import ControlSet, EdgeProblem, Side
from prts_verify.reach.rigorous import (
    _UNDERFLOW_PER_TERM,
    is_float_exact,
    rigorous_sum,
    rigorous_sum_planar,
    vertex_error_bound,
)
from prts_verify.reach.rows import VertexRows, flatten, row_terms_planar

__all__ = [
    "Certificate",
    "CertificateKind",
    "check_controls_float",
    "check_farkas_float",
    "farkas_piece_bound_exact",
    "farkas_piece_exact",
    "vertex_control_exact",
    "verify_controls_exact",
    "verify_farkas_exact",
]


class CertificateKind(enum.Enum):
    """What a certificate consists of: vertex controls checked on the L1 rows (CERTAIN), Farkas
    multipliers (ABSENT), or vertex controls checked on the SOCP rows of Prop. 1
    (:mod:`prts_verify.reach.socp`, CERTAIN)."""

    VERTEX_CONTROLS = "vertex controls"
    FARKAS = "farkas"
    SOCP = "socp vertex controls"


# ----------------------------------------------------------------------------- float path
def check_controls_float(rows: VertexRows, u: np.ndarray, P_u: ControlSet) -> tuple[np.ndarray, np.ndarray]:
    """Rigorously check narrowed rows and ``u in P_u`` for every vertex system in ``rows``.

    Returns
    -------
    ok : (Q,) bool
        True only where the exact check would pass too.
    lower : (Q,) float
        A rigorous lower bound of the narrowed strict-row value (the vertex slack).

    Notes
    -----
    The strict row (sign -1) and the ``R`` non-strict rows (sign +1) are evaluated together as
    planar (T, 1 + R, Q) products (:func:`~prts_verify.reach.rows.row_terms_planar`: each
    product the same IEEE operations as in the row-by-row oracle) and summed with
    :func:`~prts_verify.reach.rigorous.rigorous_sum_planar` (the same Higham bound -- rigorous
    for any order -- with the sums in numpy's own order), so values, bounds, ``ok`` and
    ``lower`` equal those of the row-by-row evaluation
    (the row-by-row reference in tests/reach/oracles.py, compared bitwise in tests/reach/test_kernels.py).
    """
    u = np.asarray(u, dtype=np.float64)
    finite = np.all(np.isfinite(u), axis=-1)
    u = np.where(finite[:, None], u, 0.0)
    au = np.abs(u)
    R = rows.R
    if R:
        nrm = np.concatenate([rows.ne[:, None], rows.ns], axis=1)  # (Q, 1+R, n)
        nb = np.concatenate([rows.nbe[:, None], rows.nbs], axis=1)  # (Q, 1+R)
        sgn = _SIGNS.get(R)
        if sgn is None:
            sgn = _SIGNS[R] = np.concatenate([[-1.0], np.ones(R)])[:, None]
    else:
        nrm, nb, sgn = rows.ne[:, None], rows.nbe[:, None], _SIGNS[0]
    # products planar (T, 1+R, Q) -- one numpy call per product over all vertex systems -- and
    # summed planar in the order numpy's reduce uses on the (Q, 1+R, T) array of row_terms
    tp_ = row_terms_planar(nrm.transpose(1, 0, 2), nb.T, sgn, rows.v, rows.A, rows.B, rows.c, u, au, rows.eps,
                           [rows.delta, rows.rho])
    vals, errs = rigorous_sum_planar(tp_, 3)  # (1+R, Q), numpy's summation order
    vals, errs = vals.T, errs.T  # (Q, 1+R)
    inexact = bool(np.any(rows.dv))
    if inexact:  # exact vertices off the float grid: add the representation error
        errs = errs + vertex_error_bound(nrm, rows.A[:, None], rows.dv[:, None])
    val, err = vals[:, 0], errs[:, 0]
    lower = np.nextafter(val - err, -np.inf)
    ok = (val - err > 0) & finite & rows.exact
    if R:
        ok &= np.all(vals[:, 1:] + errs[:, 1:] <= 0, axis=1)
    if not P_u.float_exact:
        ok &= False
    else:
        ok &= _in_P_u(P_u, u)
    return ok, lower


def _in_P_u(P_u: ControlSet, u: np.ndarray) -> np.ndarray:
    """Rigorous float check of ``H u - h <= 0`` per row of ``u`` (Q, m): the row sums
    ``sum_l H_il u_l + (-h_i)`` with the :func:`rigorous_sum` bound (T = m + 1, 2 factors).

    For ``m + 1 < 8`` numpy sums a contiguous axis of that length left to right (its pairwise
    sum is sequential below 8 terms), so the planar (rows, Q) form below, which adds the same
    products in the same order, gives the very values and bounds of
    ``rigorous_sum(concat(H u, -h))`` (tests/reach/test_kernels.py compares them bitwise);
    the bound is rigorous for any summation order in any case (Higham)."""
    H, h = P_u.H_float, P_u.h_float
    m = u.shape[1]
    T = m + 1
    if T >= 8:
        tp = np.concatenate([H[None] * u[:, None, :], np.broadcast_to(-h, (u.shape[0], h.shape[0]))[..., None]],
                            axis=-1)
        vp, ep = rigorous_sum(tp, 2)
        return np.all(vp + ep <= 0, axis=1)
    uT = u.T
    val = H[:, 0, None] * uT[0]  # (rows, Q)
    ab = np.abs(val)
    for l in range(1, m):
        p = H[:, l, None] * uT[l]
        val += p
        ab += np.abs(p)
    nh = -h[:, None]
    val += nh
    ab += np.abs(nh)
    err = 2.0 * gamma_bound(T + 2) * ab + T * _UNDERFLOW_PER_TERM
    return np.all(val + err <= 0, axis=0)


_SIGNS: dict[int, np.ndarray] = {0: np.array([[-1.0]])}


def _farkas_inputs(rows: VertexRows, sigma: tuple[int, ...] | None, W: np.ndarray, y: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(y, good, wt)`` of :func:`check_farkas_float`: the multipliers (Q, R) with non-finite
    entries zeroed, where they are admissible (finite, ``>= 0``, exact float data, and no B-term
    on a whole-``P_u`` piece), and the piece vertices times the orthant signs (the ``|u|`` of
    the B-term; zeros for ``sigma = None``)."""
    y = np.asarray(y, dtype=np.float64).reshape(rows.Q, rows.R)
    good = np.all(np.isfinite(y), axis=1) & np.all(y >= 0, axis=1) & rows.exact
    y = np.where(np.isfinite(y), y, 0.0)
    if sigma is None:
        return y, good & (rows.eps == 0), np.zeros_like(W)
    return y, good, W * np.asarray(sigma, dtype=np.float64)


def check_farkas_float(
    rows: VertexRows, sigma: tuple[int, ...] | None, W: np.ndarray, y: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Rigorously check the ABSENT bound of every vertex system on one piece.

    Parameters
    ----------
    rows : VertexRows
    sigma : sign tuple or None
        The orthant (None: all of ``P_u``, allowed only where ``eps == 0``).
    W : (Nw, m) float array
        Exact (float-representable) vertices of the piece.
    y : (Q, R) float array
        Multipliers.

    Returns
    -------
    ok : (Q,) bool
    upper : (Q,) float
        A rigorous upper bound of the strict expanded row over the piece (``<= 0`` when ok).
    """
    R = rows.R
    y, good, wt = _farkas_inputs(rows, sigma, W, y)
    # planar (T, Nw, Q) products (row_terms_planar), the strict row's T terms first and then each
    # non-strict row's T terms times -y_i, summed over the term axis in numpy's order
    ts = row_terms_planar(rows.ne[None], rows.nbe[None], 1.0, rows.v[None], rows.A[None], rows.B[None],
                          rows.c[None], W[:, None], wt[:, None], rows.eps[None], [rows.delta[None]])
    T = ts.shape[0]
    terms = np.empty(((1 + R) * T, *ts.shape[1:]))
    terms[:T] = ts
    for i in range(R):
        o = terms[(1 + i) * T:(2 + i) * T]
        row_terms_planar(rows.ns[None, :, i], rows.nbs[None, :, i], -1.0, rows.v[None], rows.A[None], rows.B[None],
                         rows.c[None], W[:, None], wt[:, None], rows.eps[None], [rows.delta[None]], out=o)
        np.multiply(y[:, i], o, out=o)
        np.negative(o, out=o)
    val, err = rigorous_sum_planar(terms, 4)  # (Nw, Q)
    val, err = val.T, err.T
    if np.any(rows.dv):  # exact vertices off the float grid: add the representation error
        ev = vertex_error_bound(rows.ne, rows.A, rows.dv)  # (Q,)
        if R:
            en = vertex_error_bound(rows.ns, rows.A[:, None], rows.dv[:, None])  # (Q, R)
            ev = ev + 2.0 * (y * en).sum(axis=1)
        err = err + ev[:, None]
    upper = np.nextafter(val + err, np.inf).max(axis=1)
    ok = good & np.all(val + err <= 0, axis=1)
    return ok, upper


# ----------------------------------------------------------------------------- exact path
def _frac_vec(x: np.ndarray) -> tuple[Fraction, ...]:
    return tuple(Fraction(float(a)) for a in np.asarray(x, dtype=np.float64).reshape(-1))


def verify_controls_exact(problem: EdgeProblem, controls: np.ndarray) -> bool:
    """Exact check of the CERTAIN certificate (see module docstring).

    Parameters
    ----------
    problem : EdgeProblem
        The edge's vertex conditions.
    controls : (M, m) array
        One control per vertex.
    """
    U = np.asarray(controls, dtype=np.float64)
    if U.shape != (problem.cell.M, problem.model.m) or not np.all(np.isfinite(U)):
        return False
    return all(vertex_control_exact(problem, j, U[j]) is not None for j in range(problem.cell.M))


def verify_farkas_exact(problem: EdgeProblem, vertex: int, pieces: tuple) -> bool:
    """Exact check of the ABSENT certificate at ``vertex`` (see module docstring).

    Parameters
    ----------
    problem : EdgeProblem
        The edge's vertex conditions.
    vertex : int
        The refuting vertex ``j``.
    pieces : tuple
        One ``(sigma, y)`` per piece of ``P_u``.
    """
    if not _covers(problem, pieces):
        return False
    return all(farkas_piece_exact(problem, vertex, sigma, y) for sigma, y in pieces)


def farkas_piece_exact(problem: EdgeProblem, vertex: int, sigma: tuple[int, ...] | None, y: object) -> bool:
    """Exact check that multipliers ``y`` refute the expanded strict row on one piece.

    Parameters
    ----------
    problem : EdgeProblem
        The edge's vertex conditions.
    vertex : int
        The refuting vertex ``j``.
    sigma : tuple of int or None
        The sign orthant of the piece of ``P_u`` (``None``: all of ``P_u``).
    y : array_like
        The multipliers.
    """
    if problem.P_u.piece_vertices(sigma) is None:
        return True  # an empty / lower-dimensional piece needs no multiplier
    bound = farkas_piece_bound_exact(problem, vertex, sigma, y)
    return bound is not None and bound <= 0


def farkas_piece_bound_exact(problem: EdgeProblem, vertex: int, sigma: tuple[int, ...] | None,
                             y: object) -> Fraction | None:
    """The exact ABSENT bound :math:`\\max_w (a - G^\\top y)^\\top w - y^\\top r_G + r` of
    multipliers ``y`` on one (full-dimensional) piece, or None where ``y`` is not admissible
    (wrong shape, negative, non-finite, a whole-``P_u`` piece with a B-term, an empty piece).

    Parameters
    ----------
    problem, vertex, sigma, y
        As in :func:`farkas_piece_exact`.
    """
    W = problem.P_u.piece_vertices(sigma)
    if W is None:
        return None
    if sigma is None and problem.eps_B > 0:
        return None
    ns = problem.nonstrict_facets(vertex)
    ya = np.asarray(y, dtype=np.float64).reshape(-1)
    if ya.shape != (len(ns),) or not np.all(np.isfinite(ya)) or np.any(ya < 0):
        return None
    yq = _frac_vec(ya)
    a, r = problem.row_affine_exact(vertex, problem.exit_facet, Side.EXPANDED, sigma)
    rows = [problem.row_affine_exact(vertex, i, Side.EXPANDED, sigma) for i in ns]
    coef = list(a)
    const = r
    for yi, (g, ri) in zip(yq, rows):
        coef = [ck - yi * gk for ck, gk in zip(coef, g)]
        const -= yi * ri
    return max(sum((ck * wk for ck, wk in zip(coef, w)), Fraction(0)) + const for w in W)


def vertex_control_exact(problem: EdgeProblem, j: int, u: object) -> Fraction | None:
    """Exact check of one vertex control: the exact strict-row value if all rows hold, else None.

    Parameters
    ----------
    problem : EdgeProblem
        The edge's vertex conditions.
    j : int
        The vertex.
    u : array_like
        Its control.
    """
    ua = np.asarray(u, dtype=np.float64).reshape(-1)
    if ua.shape != (problem.model.m,) or not np.all(np.isfinite(ua)):
        return None
    uq = _frac_vec(ua)
    if not problem.P_u.contains_exact(uq):
        return None
    val = problem.row_value_exact(j, problem.exit_facet, uq)
    if not val > 0:
        return None
    if any(not problem.row_value_exact(j, i, uq) <= 0 for i in problem.nonstrict_facets(j)):
        return None
    return val


def _covers(problem: EdgeProblem, pieces: tuple) -> bool:
    sigmas = [s for s, _ in pieces]
    if problem.eps_B > 0:
        need = {s for s in problem.P_u.signs if problem.P_u.piece_vertices(s) is not None}
        return None not in sigmas and need <= set(sigmas)
    return sigmas == [None] or (None not in sigmas and {
        s for s in problem.P_u.signs if problem.P_u.piece_vertices(s) is not None} <= set(sigmas))


# ----------------------------------------------------------------------------- certificate
@dataclass(frozen=True, eq=False)
class Certificate:
    """A witness that re-verifies a verdict from scratch.

    Attributes
    ----------
    kind : CertificateKind
    problem : EdgeProblem
        The conditions the witness refers to.
    controls : (M, m) array or None
        Vertex controls (``VERTEX_CONTROLS``).
    vertex : int or None
        The vertex at which the expanded system is infeasible (``FARKAS``).
    pieces : tuple of (sigma, y)
        Multipliers per orthant piece (``sigma=None``: all of ``P_u``) (``FARKAS``).
    """

    kind: CertificateKind
    problem: EdgeProblem
    controls: np.ndarray | None = None
    vertex: int | None = None
    pieces: tuple = ()

    def __post_init__(self) -> None:
        if self.kind is CertificateKind.VERTEX_CONTROLS:
            if self.controls is None:
                raise CertificateError("a vertex-controls certificate needs controls")
            U = np.array(self.controls, dtype=np.float64)
            if U.shape != (self.problem.cell.M, self.problem.model.m):
                raise CertificateError(
                    f"controls: expected shape ({self.problem.cell.M}, {self.problem.model.m}), got {U.shape}"
                )
            U.setflags(write=False)
            object.__setattr__(self, "controls", U)
        elif self.kind is CertificateKind.FARKAS:
            if self.vertex is None or not 0 <= self.vertex < self.problem.cell.M:
                raise CertificateError(f"a Farkas certificate needs a vertex in 0..{self.problem.cell.M - 1}")
        else:
            raise CertificateError(f"unknown certificate kind {self.kind!r}")

    def verify(self, *, exact: bool = True) -> bool:
        """Re-verify from the certificate alone: exactly in rationals (``exact=True``) or
        through the rigorous float path (which may only be more conservative; it adds the
        rounding error of inexact vertices to its bound and defers to the exact check when the
        normals or ``P_u`` are not exactly representable in floats)."""
        if exact:
            if self.kind is CertificateKind.VERTEX_CONTROLS:
                return verify_controls_exact(self.problem, self.controls)
            return verify_farkas_exact(self.problem, self.vertex, self.pieces)
        if not (self.problem.cell.normals_exact and self.problem.P_u.float_exact):
            # The float views differ from the exact data: only the exact check is rigorous.
            return self.verify(exact=True)
        blocks = flatten([self.problem])
        if self.kind is CertificateKind.VERTEX_CONTROLS:
            for rows in blocks.values():
                ok, _ = check_controls_float(rows, self.controls[rows.j], self.problem.P_u)
                if not ok.all():
                    return False
            return True
        if not _covers(self.problem, self.pieces):
            return False
        for rows in blocks.values():
            sel = rows.j == self.vertex
            if not sel.any():
                continue
            sub = rows.select(sel)
            for sigma, y in self.pieces:
                W = self.problem.P_u.piece_vertices(sigma)
                if W is None:
                    continue
                if not is_float_exact(W):
                    return verify_farkas_exact(self.problem, self.vertex, self.pieces)
                Wf = np.array([[float(x) for x in w] for w in W])
                ok, _ = check_farkas_float(sub, sigma, Wf, np.asarray(y, dtype=float).reshape(1, -1))
                if not ok.all():
                    return False
            return True
        return False
