"""Balanced vertex controls: a certificate that keeps every row away from its bound.

The classification LP maximizes the exit-facet velocity, so its optimum puts the invariance
rows ``n_i^T xdot <= 0`` *at equality* (up to the tiny tightening of
:data:`~prts_verify.numeric.LP_TIGHTEN`). Any certificate proves the edge, but a law built
from such controls sends the true system out through a side facet at the first model error
(docs/specification.md#erratum-11). For *synthesis* we therefore re-solve, per vertex,

.. math::

    \\max_{u, s}\\ s \\quad\\text{s.t.}\\quad
    n_e^\\top(A v_j + B u + c) - \\rho\\|n_e\\| \\ge s\\,\\|n_e\\|,\\qquad
    n_i^\\top(A v_j + B u + c) + \\rho\\|n_i\\| \\le -s\\,\\|n_i\\|\\ (i \\in W_j\\setminus\\{e\\}),\\qquad
    u \\in P_u,

the control that maximizes the *smallest* normalized margin of all rows at the vertex (a
Chebyshev-style centring). A positive optimum at every vertex gives new vertex controls
that satisfy the same conditions with margin on both sides. The new certificate is verified
exactly like any other; when it does not verify (or the problem has a Prop. 1 perturbation,
where the sign orthants matter), the original certificate is kept. Classification is never
affected: only which certified controls the feedback interpolates.
"""

from __future__ import annotations

from dataclasses import replace
from fractions import Fraction

import numpy as np

from prts_verify.numeric import LP_TIGHTEN
from prts_verify.reach.certificates import Certificate, CertificateKind, vertex_control_exact
from prts_verify.reach.conditions import Side
from prts_verify.reach.lp import EnumerationBackend, LPBackend, LPBatch, LPStatus
from prts_verify.reach.rows import flatten
from prts_verify.verdict import EdgeClass, EdgeVerdict

__all__ = ["balanced_certificate", "balanced_verdict"]

# Upper cap of the centring slack: keeps every LP bounded for the enumeration backend.
_S_CAP = 1e6


def balanced_certificate(certificate: Certificate, *, backend: LPBackend | None = None) -> tuple[Certificate, Fraction]:
    """Re-centre the vertex controls of a CERTAIN own-model certificate (see module doc).

    Parameters
    ----------
    backend : LPBackend, optional
        The LP backend of the re-centring LP (default: exact vertex enumeration,
        ``EnumerationBackend``).

    Returns
    -------
    (Certificate, Fraction)
        The verified certificate used (balanced, or the original) and ``c1``, the exact
        minimum over vertices of the exit-facet row at its controls (> 0).
    """
    prob = certificate.problem
    if certificate.kind is not CertificateKind.VERTEX_CONTROLS:
        raise ValueError("balanced_certificate needs a vertex-controls (CERTAIN) certificate")
    orig_c1 = _c1(certificate)
    if prob.eps_B > 0 or not prob.P_u.is_box or orig_c1 is None:
        return certificate, orig_c1 if orig_c1 is not None else Fraction(0)
    be = backend or EnumerationBackend()
    dom = prob.P_u.tightened_rows(LP_TIGHTEN)  # a box: [I; -I] rows, sides moved inward
    m = prob.model.m
    if dom is None:
        return certificate, orig_c1
    U = np.array(certificate.controls, dtype=float)
    for rows in flatten([prob]).values():
        a, r, g, rg = rows.coefficients(Side.NARROWED, None)
        Q, R = rows.Q, rows.R
        # variables (u, s): rows G [u; s] <= h
        Gs = np.zeros((Q, 1 + R + 2 * m + 2, m + 1))
        hs = np.zeros((Q, 1 + R + 2 * m + 2))
        Gs[:, 0, :m] = -a
        Gs[:, 0, m] = rows.nbe
        hs[:, 0] = r
        Gs[:, 1 : 1 + R, :m] = g
        Gs[:, 1 : 1 + R, m] = rows.nbs
        hs[:, 1 : 1 + R] = -rg
        k = 1 + R
        D, d = dom
        Gs[:, k : k + 2 * m, :m] = D
        hs[:, k : k + 2 * m] = d
        Gs[:, -2, m] = 1.0
        hs[:, -2] = _S_CAP
        Gs[:, -1, m] = -1.0
        hs[:, -1] = _S_CAP
        c = np.zeros((Q, m + 1))
        c[:, m] = 1.0
        res = be.solve(LPBatch(c, Gs, hs))
        ok = (res.status == int(LPStatus.OPTIMAL)) & (res.x[:, m] > 0)
        U[rows.j[ok]] = res.x[ok, :m]
    cand = Certificate(CertificateKind.VERTEX_CONTROLS, prob, controls=U)
    c1 = _c1(cand)
    if c1 is None:
        return certificate, orig_c1
    return cand, c1


def _c1(cert: Certificate) -> Fraction | None:
    vals = [vertex_control_exact(cert.problem, j, cert.controls[j]) for j in range(cert.problem.cell.M)]
    if any(v is None for v in vals):
        return None
    return min(vals)


def balanced_verdict(verdict: EdgeVerdict, *, backend: LPBackend | None = None) -> EdgeVerdict:
    """The same CERTAIN verdict with balanced (re-centred, exactly verified) vertex controls;
    its ``slack_lower`` is the exact ``c1`` of the new controls (for the time bound).

    Parameters
    ----------
    verdict : EdgeVerdict
        A CERTAIN verdict.
    backend : LPBackend, optional
        The LP backend of the re-centring LP (default: exact vertex enumeration,
        ``EnumerationBackend``).
    """
    if verdict.edge_class is not EdgeClass.CERTAIN or verdict.certificate is None:
        return verdict
    cert, c1 = balanced_certificate(verdict.certificate, backend=backend)
    if cert is verdict.certificate:
        return verdict
    # Round c1 *down* to a float so the time bound stays an upper bound.
    c1_f = float(c1)
    if Fraction(c1_f) > c1:
        c1_f = float(np.nextafter(c1_f, 0.0))
    return replace(verdict, certificate=cert, slack_lower=c1_f, reason=verdict.reason + ", balanced controls")


