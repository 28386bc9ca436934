"""Reference implementations kept as test oracles for the production kernels of the reach layer.

They compute the same numbers a simpler way (row by row); the tests compare them bitwise with the
fused production paths. They are not shipped in the package: one production path, one oracle.
"""

from __future__ import annotations

import numpy as np

from prts_verify.reach.conditions import ControlSet
from prts_verify.reach.rigorous import rigorous_sum, vertex_error_bound
from prts_verify.reach.rows import VertexRows, row_terms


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


