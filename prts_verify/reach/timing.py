"""Upper bound of the time to reach the exit facet (paper Sec. IV-B;
docs/specification.md#erratum-9).

Under the piecewise-affine law of :mod:`prts_verify.reach.feedback`,
:math:`\\tfrac{d}{dt} n_e^\\top x \\ge c_1` on the whole cell, with :math:`c_1` the rigorous lower
bound of the (narrowed) strict-row slack over *all* ``M`` vertices, so

.. math::  T_0 \\le \\frac{\\beta - \\alpha}{c_1},\\qquad \\beta = \\max_{j \\le M} n_e^\\top v_j,\\quad
           \\alpha = n_e^\\top x_0

(before entering the cell, as an edge weight: :math:`\\alpha = \\min_j n_e^\\top v_j`). For a
predicted edge :math:`c_1` is the narrowed slack, which bounds the *true* source model, not the
reference's.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np

from prts_verify.errors import DimensionError
from prts_verify.reach.rigorous import float_up
from prts_verify.verdict import EdgeClass, EdgeVerdict

__all__ = ["time_bound"]


def time_bound(verdict: EdgeVerdict, x0: object = None) -> float:
    """Rigorous upper bound :math:`T_0` of the exit time of a CERTAIN edge.

    Parameters
    ----------
    verdict : EdgeVerdict
        A CERTAIN verdict (its certificate fixes the cell and facet, ``slack_lower`` is ``c1``).
    x0 : (n,) array, optional
        Start state; default: the worst entry point (``alpha = min_j n_e^T v_j``).

    Returns
    -------
    float
        ``(beta - alpha) / c1`` rounded up.

    Raises
    ------
    DimensionError
        Not a CERTAIN verdict, or ``x0`` of the wrong shape.
    """
    if verdict.edge_class is not EdgeClass.CERTAIN or verdict.certificate is None:
        raise DimensionError("time_bound needs a CERTAIN verdict")
    c1 = verdict.slack_lower
    if not c1 > 0:
        raise DimensionError(f"time_bound: the slack lower bound must be positive, got {c1}")
    prob = verdict.certificate.problem
    ne = prob.cell.normals[prob.exit_facet]
    vals = [sum((a * b for a, b in zip(ne, v)), Fraction(0)) for v in prob.cell.vertices]
    beta = max(vals)
    if x0 is None:
        alpha = min(vals)
    else:
        xa = np.asarray(x0, dtype=float).reshape(-1)
        if xa.shape != (prob.cell.n,):
            raise DimensionError(f"time_bound: x0 must have shape ({prob.cell.n},), got {xa.shape}")
        alpha = sum((a * Fraction(float(b)) for a, b in zip(ne, xa)), Fraction(0))
    num = max(beta - alpha, Fraction(0))
    t = float_up(num / Fraction(c1))
    return t if math.isfinite(t) else math.inf
