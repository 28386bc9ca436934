"""Reference implementations kept as test oracles for the production kernels of the reach layer.

They compute the same numbers a simpler way (row by row); the tests compare them bitwise with the
fused production paths. They are not shipped in the package: one production path, one oracle.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from prts_verify.reach.certificates import _farkas_inputs
from prts_verify.reach.conditions import ControlSet
from prts_verify.reach.rigorous import rigorous_sum, vertex_error_bound
from prts_verify.reach.rows import VertexRows


def row_terms(
    nrm: np.ndarray,
    nb: np.ndarray,
    sgn: float,
    v: np.ndarray,
    A: np.ndarray,
    B: np.ndarray,
    c: np.ndarray,
    u: np.ndarray,
    wt: np.ndarray,
    eps: np.ndarray,
    extras: Sequence[np.ndarray],
) -> np.ndarray:
    """The row-by-row form of :func:`prts_verify.reach.rows.row_terms_planar` (term axis last):
    products whose sum is the row value
    :math:`n^\\top A v + n^\\top c + n^\\top B u + s\\,(\\|n\\|\\varepsilon_B \\sum_k wt_k + \\sum \\|n\\| \\cdot extra)`.

    Leading axes broadcast; returns (..., T) with ``T = n^2 + n + n m + m + len(extras)``,
    every product of at most 3 exact float factors (the sign is exact).
    """
    n = nrm.shape[-1]
    m = u.shape[-1]
    t1 = (nrm[..., :, None] * A) * v[..., None, :]
    t2 = nrm * c
    t3 = (nrm[..., :, None] * B) * u[..., None, :]
    t4 = sgn * ((nb * eps)[..., None] * wt)
    lead = np.broadcast_shapes(t1.shape[:-2], t2.shape[:-1], t3.shape[:-2], t4.shape[:-1])
    pieces = [
        np.broadcast_to(t1, (*lead, n, n)).reshape(*lead, n * n),
        np.broadcast_to(t2, (*lead, n)),
        np.broadcast_to(t3, (*lead, n, m)).reshape(*lead, n * m),
        np.broadcast_to(t4, (*lead, m)),
    ]
    for x in extras:
        pieces.append(np.broadcast_to((sgn * (nb * x))[..., None], (*lead, 1)))
    return np.concatenate(pieces, axis=-1)



def check_controls_float_reference(rows: VertexRows, u: np.ndarray, P_u: ControlSet
                                   ) -> tuple[np.ndarray, np.ndarray]:
    """The row-by-row form of :func:`prts_verify.reach.certificates.check_controls_float`."""
    u = np.asarray(u, dtype=np.float64)
    finite = np.all(np.isfinite(u), axis=-1)
    u = np.where(finite[:, None], u, 0.0)
    au = np.abs(u)
    extras = [rows.delta, rows.rho]
    t = row_terms(rows.ne, rows.nbe, -1.0, rows.v, rows.A, rows.B, rows.c, u, au, rows.eps, extras)
    val, err = rigorous_sum(t, 3)
    inexact = bool(np.any(rows.dv))
    if inexact:
        err = err + vertex_error_bound(rows.ne, rows.A, rows.dv)
    lower = np.nextafter(val - err, -np.inf)
    ok = (val - err > 0) & finite & rows.exact
    if rows.R:
        tn = row_terms(
            rows.ns, rows.nbs, 1.0, rows.v[:, None], rows.A[:, None], rows.B[:, None], rows.c[:, None],
            u[:, None], au[:, None], rows.eps[:, None], [rows.delta[:, None], rows.rho[:, None]],
        )
        vn, en = rigorous_sum(tn, 3)
        if inexact:
            en = en + vertex_error_bound(rows.ns, rows.A[:, None], rows.dv[:, None])
        ok &= np.all(vn + en <= 0, axis=1)
    if not P_u.float_exact:
        ok &= False
    else:
        H, h = P_u.H_float, P_u.h_float
        tp = np.concatenate([H[None] * u[:, None, :], np.broadcast_to(-h, (u.shape[0], h.shape[0]))[..., None]], axis=-1)
        vp, ep = rigorous_sum(tp, 2)
        ok &= np.all(vp + ep <= 0, axis=1)
    return ok, lower




def check_farkas_float_reference(rows: VertexRows, sigma: tuple[int, ...] | None, W: np.ndarray, y: np.ndarray
                                 ) -> tuple[np.ndarray, np.ndarray]:
    """The row-by-row form of :func:`prts_verify.reach.certificates.check_farkas_float`."""
    Q, R = rows.Q, rows.R
    y, good, wt = _farkas_inputs(rows, sigma, W, y)  # the admissibility rules are not what is compared
    ts = row_terms(
        rows.ne[:, None], rows.nbe[:, None], 1.0, rows.v[:, None], rows.A[:, None], rows.B[:, None],
        rows.c[:, None], W[None], wt[None], rows.eps[:, None], [rows.delta[:, None]],
    )  # (Q, Nw, T)
    parts = [ts]
    if R:
        tn = row_terms(
            rows.ns[:, None], rows.nbs[:, None], -1.0, rows.v[:, None, None], rows.A[:, None, None],
            rows.B[:, None, None], rows.c[:, None, None], W[None, :, None], wt[None, :, None],
            rows.eps[:, None, None], [rows.delta[:, None, None]],
        )  # (Q, Nw, R, T)
        tn = -(y[:, None, :, None] * tn)
        parts.append(tn.reshape(Q, W.shape[0], -1))
    t = np.concatenate(parts, axis=-1)
    val, err = rigorous_sum(t, 4)
    if np.any(rows.dv):
        ev = vertex_error_bound(rows.ne, rows.A, rows.dv)
        if R:
            en = vertex_error_bound(rows.ns, rows.A[:, None], rows.dv[:, None])
            ev = ev + 2.0 * (y * en).sum(axis=1)
        err = err + ev[:, None]
    upper = np.nextafter(val + err, np.inf).max(axis=1)
    ok = good & np.all(val + err <= 0, axis=1)
    return ok, upper
