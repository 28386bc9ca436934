"""Feedback synthesis from certified vertex controls (paper eq. (controller);
docs/specification.md#erratum-8).

One affine law fitted to ``n + 1`` vertices of a non-simplex cell can leave ``P_u`` or break the
conditions at the other vertices (erratum 8). The sound construction used here is the
continuous piecewise-affine law on a triangulation without new vertices
(:meth:`Polytope.triangulate`): on every simplex, ``u(x) = F x + g`` interpolates the certified
vertex controls (eq. (controller)). Then

* ``u(x)`` is a convex combination of vertex controls, so ``u(x) in P_u`` (convexity of ``P_u``);
* the closed-loop velocity is affine on each simplex, so ``n_e^T xdot >= min_j`` (vertex slack)
  on the whole cell, and on a facet ``i != e`` it is a convex combination of the values at the
  simplex vertices *on that facet*, all ``<= 0`` -- the conditions hold on the whole cell;
* for a Prop. 1 certificate the same holds for the true source model, and at
  ``soundness="nonlinear"`` for the true nonlinear system (the ``rho`` tightening).

Evaluation is in floating point; the result is clipped to a box ``P_u`` only as a float-safety
measure (interpolation round-off of a few ulps), never to repair a law.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from prts_verify.errors import CertificateError, DimensionError
from prts_verify.reach.certificates import Certificate, CertificateKind
from prts_verify.reach.conditions import ControlSet

__all__ = ["AffineFeedback", "ApproachLaw", "FeedbackLaw", "approach_law", "synthesize_affine_feedback", "synthesize_feedback"]


@dataclass(frozen=True, eq=False)
class FeedbackLaw:
    """Continuous piecewise-affine feedback on a triangulated cell.

    Attributes
    ----------
    vertices : (M, n) array
    controls : (M, m) array
        Certified vertex controls ``u_j``.
    simplices : (S, n+1) int array
    F : (S, m, n) array, g : (S, m) array
        ``u = F[s] x + g[s]`` on simplex ``s`` (eq. (controller)).
    P_u : ControlSet
    """

    vertices: np.ndarray
    controls: np.ndarray
    simplices: np.ndarray
    F: np.ndarray
    g: np.ndarray
    P_u: ControlSet
    _Tinv: np.ndarray
    _base: np.ndarray

    @property
    def n(self) -> int:
        """State dimension."""
        return self.vertices.shape[1]

    @property
    def m(self) -> int:
        """Control dimension."""
        return self.controls.shape[1]

    def barycentric(self, x: np.ndarray) -> np.ndarray:
        """Barycentric coordinates of points (..., n) in every simplex: (..., S, n+1).

        Parameters
        ----------
        x : (..., n) array
            The points.
        """
        lam = np.einsum("sij,...sj->...si", self._Tinv, x[..., None, :] - self._base)
        lam0 = 1.0 - lam.sum(axis=-1, keepdims=True)
        return np.concatenate([lam0, lam], axis=-1)

    def __call__(self, x: object) -> np.ndarray:
        """Evaluate ``u(x)`` for points (..., n) (vectorized)."""
        xa = np.asarray(x, dtype=np.float64)
        if xa.ndim == 0 or xa.shape[-1] != self.n:
            raise DimensionError(f"FeedbackLaw: x must have shape (..., {self.n}), got {xa.shape}")
        box = self._box()
        if xa.ndim == 1:
            # One point (an integrator's right-hand side, thousands of calls a segment).
            lam = self._Tinv @ (xa - self._base)[:, :, None]  # (S, n, 1)
            lam_min = np.minimum(lam[:, :, 0].min(axis=1), 1.0 - lam[:, :, 0].sum(axis=1))
            s = int(np.argmax(lam_min))
            u = self.F[s] @ xa + self.g[s]
        else:
            lam = self.barycentric(xa)
            s = np.argmax(lam.min(axis=-1), axis=-1)  # the simplex that contains x (most robustly)
            u = np.einsum("...ij,...j->...i", self.F[s], xa) + self.g[s]
        return u if box is None else np.clip(u, box[0], box[1])

    def _box(self) -> tuple[np.ndarray, np.ndarray] | None:
        """``P_u``'s bounds as floats when it is a box (read once; the law is immutable)."""
        box = self.__dict__.get("_box_f", False)
        if box is False:
            box = None
            if self.P_u.is_box:
                box = (np.array([float(v) for v in self.P_u.lo]), np.array([float(v) for v in self.P_u.hi]))
            self.__dict__["_box_f"] = box
        return box


def synthesize_feedback(certificate: Certificate) -> FeedbackLaw:
    """Build the piecewise-affine law of a CERTAIN (vertex-controls) certificate.

    Raises
    ------
    CertificateError
        Not a vertex-controls certificate.

    Notes
    -----
    Paper: eq. (controller), per simplex of the triangulation (docs/specification.md#erratum-8).
    """
    if not isinstance(certificate, Certificate) or certificate.kind is not CertificateKind.VERTEX_CONTROLS:
        raise CertificateError("synthesize_feedback needs a vertex-controls (CERTAIN) certificate")
    prob = certificate.problem
    P = prob.cell.polytope
    V = prob.cell.vertices_float
    U = np.asarray(certificate.controls, dtype=float)
    simp = np.array(P.triangulate(), dtype=np.intp)
    n = P.n
    base = V[simp[:, 0]]  # (S, n)
    T = np.transpose(V[simp[:, 1:]] - base[:, None, :], (0, 2, 1))  # (S, n, n), columns v_k - v_0
    Tinv = np.linalg.inv(T)
    # [F | g] [v; 1] = u on the simplex vertices
    Vh = np.concatenate([V[simp], np.ones((*simp.shape, 1))], axis=-1)  # (S, n+1, n+1)
    Us = U[simp]  # (S, n+1, m)
    Fg = np.linalg.solve(Vh, Us)  # (S, n+1, m): rows are coefficients of [x; 1]
    F = np.transpose(Fg[:, :n, :], (0, 2, 1))
    g = Fg[:, n, :]
    return FeedbackLaw(V, U, simp, F, g, prob.P_u, Tinv, base)


@dataclass(frozen=True, eq=False)
class ApproachLaw:
    """Final-approach feedback toward a target state ``x*`` under an affine model (Problem 1).

    .. math::  u(x) = \\Pi_{P_u}\\bigl(B^{+}(k\\,(x^* - x) - (A x + c))\\bigr)

    so that, where the projection is inactive and ``B`` has full row rank, the model's
    closed loop is :math:`\\dot x = k (x^* - x)`. The projection onto a box ``P_u`` is
    coordinatewise clipping. This law carries no certificate: it is the best effort of the
    identified model inside the target cell, and the mission reports the distance reached
    (docs/specification.md#erratum-12).
    """

    A: np.ndarray
    B_pinv: np.ndarray
    c: np.ndarray
    x_star: np.ndarray
    gain: float
    lo: np.ndarray
    hi: np.ndarray

    def __call__(self, x: object) -> np.ndarray:
        xa = np.asarray(x, dtype=np.float64)
        want = self.gain * (self.x_star - xa) - (xa @ self.A.T + self.c)
        return np.clip(want @ self.B_pinv.T, self.lo, self.hi)


def approach_law(model, P_u: object, x_star: object, *, gain: float = 4.0) -> ApproachLaw:
    """Build the :class:`ApproachLaw` of ``model`` toward ``x_star`` with values in the box ``P_u``.

    Raises
    ------
    DimensionError
        ``x_star`` of the wrong shape, ``P_u`` not a box, or a non-positive gain.
    """
    U = ControlSet.parse(P_u)
    if not U.is_box:
        raise DimensionError("approach_law: P_u must be a box (clipping is the projection only there)")
    xs = np.asarray(x_star, dtype=np.float64).reshape(-1)
    if xs.shape != (model.n,):
        raise DimensionError(f"approach_law: x_star must have shape ({model.n},), got {xs.shape}")
    if not gain > 0:
        raise DimensionError(f"approach_law: gain must be positive, got {gain}")
    lo = np.array([float(v) for v in U.lo])
    hi = np.array([float(v) for v in U.hi])
    return ApproachLaw(np.asarray(model.A), np.linalg.pinv(np.asarray(model.B)), np.asarray(model.c), xs, float(gain), lo, hi)


# ----------------------------------------------------------------------------- single affine law
@dataclass(frozen=True, eq=False)
class AffineFeedback:
    """One affine law :math:`u = F x + g` on the whole cell (the LP in ``(F, g)`` of
    docs/specification.md#erratum-8).

    Its vertex controls :math:`u_j = F v_j + g` were checked exactly (rationals) against the
    (narrowed) vertex conditions and ``P_u``; since ``u`` and the closed-loop model velocity are
    affine in ``x``, the conditions then hold on the whole cell and ``u(x) in P_u`` there.

    Attributes
    ----------
    F : (m, n) array, g : (m,) array
    problem : EdgeProblem
    slack_lower : float
        Exact minimum over vertices of the exit row at ``u_j``, rounded down (the ``c1`` of
        :func:`~prts_verify.reach.timing.time_bound`).
    """

    F: np.ndarray
    g: np.ndarray
    problem: object
    slack_lower: float

    @property
    def controls(self) -> np.ndarray:
        """Float vertex controls ``F v_j + g`` (M, m)."""
        return self.problem.cell.vertices_float @ self.F.T + self.g

    def __call__(self, x: object) -> np.ndarray:
        xa = np.asarray(x, dtype=np.float64)
        if xa.ndim == 0 or xa.shape[-1] != self.F.shape[1]:
            raise DimensionError(f"AffineFeedback: x must have shape (..., {self.F.shape[1]}), got {xa.shape}")
        u = xa @ self.F.T + self.g
        U = self.problem.P_u
        if U.is_box:  # float-safety only (round-off of a few ulps), never a repair
            u = np.clip(u, [float(v) for v in U.lo], [float(v) for v in U.hi])
        return u


def synthesize_affine_feedback(certificate_or_problem: object, *, backend: object = "clarabel",
                               tighten: float | None = None) -> AffineFeedback | None:
    """Find one affine law ``u = F x + g`` satisfying the vertex conditions by an LP in ``(F, g)``.

    .. math::  \\max_{F, g, t, s}\\ s \\quad\\text{s.t.}\\quad u_j = F v_j + g,\\
               \\ell_e(u_j) \\ge s,\\ \\ell_i(u_j) \\le -\\tau\\ (i \\in W_j\\setminus\\{e\\}),\\
               u_j \\in P_u,\\ t_j \\ge |u_j|

    with the narrowed rows of the problem (``|u|`` replaced by ``t``, Prop. 1 as one LP,
    docs/specification.md#erratum-5). The answer is checked exactly at every vertex with the exact ``|u_j|``.

    Parameters
    ----------
    certificate_or_problem : Certificate or EdgeProblem
    backend : LP backend name or object (the LP has ``m (n + 1 + M) + 1`` variables)
    tighten : float, optional
        Margin ``tau`` of the non-strict rows (default :data:`~prts_verify.numeric.LP_TIGHTEN`).

    Returns
    -------
    AffineFeedback, or None when the LP finds no law with positive slack or the exact check
    fails (a single affine law is a stronger requirement than vertex controls: erratum 8).
    """
    from fractions import Fraction

    from prts_verify.numeric import LP_TIGHTEN
    from prts_verify.reach.conditions import EdgeProblem, Side
    from prts_verify.reach.lp import LPBatch, LPStatus, get_backend
    from prts_verify.reach.rows import flatten

    prob = certificate_or_problem.problem if isinstance(certificate_or_problem, Certificate) else certificate_or_problem
    if not isinstance(prob, EdgeProblem):
        raise CertificateError("synthesize_affine_feedback needs a Certificate or an EdgeProblem")
    tau = LP_TIGHTEN if tighten is None else tighten
    n, m, M = prob.cell.n, prob.model.m, prob.cell.M
    nv = m * n + m + M * m + 1  # vec(F) row-major, g, t_j, s
    iS = nv - 1
    V = prob.cell.vertices_float

    def K(j: int) -> np.ndarray:  # u_j = K(j) @ x
        Kj = np.zeros((m, nv))
        for k in range(m):
            Kj[k, k * n : (k + 1) * n] = V[j]
            Kj[k, m * n + k] = 1.0
        return Kj

    def T(j: int) -> np.ndarray:  # t_j = T(j) @ x
        Tj = np.zeros((m, nv))
        Tj[:, m * n + m + j * m : m * n + m + (j + 1) * m] = np.eye(m)
        return Tj

    Gr: list[np.ndarray] = []
    hr: list[float] = []
    H, h = prob.P_u.H_float, prob.P_u.h_float
    for rows in flatten([prob]).values():
        a, r, g, rg = rows.coefficients(Side.NARROWED, None)
        for q in range(rows.Q):
            j = int(rows.j[q])
            Kj, Tj = K(j), T(j)
            kap_e = rows.nbe[q] * rows.eps[q]
            row = -(a[q] @ Kj) + kap_e * Tj.sum(axis=0)
            row[iS] += 1.0
            Gr.append(row)
            hr.append(float(r[q]))
            for i in range(rows.R):
                kap = rows.nbs[q, i] * rows.eps[q]
                Gr.append(g[q, i] @ Kj + kap * Tj.sum(axis=0))
                hr.append(float(-rg[q, i] - tau * (1.0 + np.abs(g[q, i]).sum() + abs(rg[q, i]))))
    for j in range(M):
        Kj, Tj = K(j), T(j)
        for row_h, hh in zip(H, h):
            Gr.append(row_h @ Kj)
            hr.append(float(hh - tau * (1.0 + np.abs(row_h).sum() + abs(hh))))
        Gr.extend(list(Kj - Tj))
        hr.extend([0.0] * m)
        Gr.extend(list(-Kj - Tj))
        hr.extend([0.0] * m)
    cap = np.zeros(nv)
    cap[iS] = 1.0
    Gr.append(cap)
    hr.append(1e6)
    c = np.zeros((1, nv))
    c[0, iS] = 1.0
    res = get_backend(backend).solve(LPBatch(c, np.array(Gr)[None], np.array(hr)[None]))
    if res.status[0] != int(LPStatus.OPTIMAL) or not res.x[0, iS] > 0:
        return None
    F = np.array(res.x[0, : m * n]).reshape(m, n)
    g0 = np.array(res.x[0, m * n : m * n + m])
    # exact check at every vertex: u_j = F v_j + g in rationals
    Fq = [[Fraction(float(x)) for x in row] for row in F]
    gq = [Fraction(float(x)) for x in g0]
    vals = []
    for j in range(M):
        v = prob.cell.vertices[j]
        u = tuple(sum((Fq[k][l] * v[l] for l in range(n)), Fraction(0)) + gq[k] for k in range(m))
        if not prob.P_u.contains_exact(u):
            return None
        val = prob.row_value_exact(j, prob.exit_facet, u)
        if not val > 0 or any(not prob.row_value_exact(j, i, u) <= 0 for i in prob.nonstrict_facets(j)):
            return None
        vals.append(val)
    c1 = min(vals)
    c1_f = float(c1)
    if Fraction(c1_f) > c1:
        c1_f = float(np.nextafter(c1_f, 0.0))
    Fr = F.copy()
    gr = g0.copy()
    Fr.setflags(write=False)
    gr.setflags(write=False)
    return AffineFeedback(Fr, gr, prob, c1_f)
