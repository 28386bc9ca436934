"""Rigorous arithmetic helpers of the reach layer: rational upper bounds of norms, upward
rounding of Fractions to floats, and Higham-style error bounds of float sums of products.

The float path of the certificate checks (:mod:`prts_verify.reach.certificates`) evaluates
every row as a sum of ``T`` products of at most ``F`` float factors, each factor exactly the
number the exact check sees (``Fraction(float)`` is lossless). With ``u`` the unit roundoff
the computed sum :math:`\\hat s` satisfies (Higham, *Accuracy and Stability*, eqs. (3.4),
(3.5)):

.. math::  |\\hat s - s| \\le \\gamma_{T + F - 2} \\sum_t |p_t|

We use :math:`2\\,\\gamma_{T+F}` times the *computed* absolute sum, plus an absolute term for
underflow, which covers the rounding of the bound itself with room to spare.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from fractions import Fraction

import numpy as np

from prts_verify.numeric import gamma_bound

__all__ = [
    "float_up",
    "is_float_exact",
    "norm_upper",
    "rigorous_sum",
    "rigorous_sum_planar",
    "sqrt_upper",
    "vertex_error_bound",
]

# Each product of floats can lose at most one subnormal ulp (2**-1074) per multiplication
# to underflow; 2**-1060 per term covers F <= 16 factors with room to spare.
_UNDERFLOW_PER_TERM = 2.0**-1060


def sqrt_upper(q: Fraction) -> Fraction:
    """Return a rational ``r >= sqrt(q)`` within a few ulps of it (exact when ``q`` is a
    perfect square of a float). ``q`` must be non-negative."""
    if q < 0:
        raise ValueError(f"sqrt_upper: negative argument {q}")
    if q == 0:
        return Fraction(0)
    r = Fraction(math.sqrt(float(q)))
    # float(q) and sqrt are each correctly rounded: a handful of ulps above suffices.
    while r * r < q:
        r = Fraction(math.nextafter(float(r), math.inf))
    return r


def float_up(q: Fraction) -> float:
    """Return the smallest float ``>= q`` (``q`` a Fraction of moderate size)."""
    f = float(q)
    if Fraction(f) < q:
        f = math.nextafter(f, math.inf)
    return f


def norm_upper(vec: Sequence[Fraction]) -> float:
    """Return a float that is a rigorous upper bound of the Euclidean norm of an exact vector
    (exact for axis-aligned vectors, e.g. grid facet normals).

    Parameters
    ----------
    vec : sequence of Fraction
        The vector.
    """
    s = sum((x * x for x in vec), Fraction(0))
    return float_up(sqrt_upper(s))


def is_float_exact(values: object) -> bool:
    """Whether every Fraction in a nested sequence is exactly a float (so the float path
    sees the very numbers of the exact check).

    Parameters
    ----------
    values : nested sequences of Fraction
        The exact values.
    """
    if isinstance(values, Fraction):
        return Fraction(float(values)) == values
    return all(is_float_exact(v) for v in values)  # type: ignore[union-attr]


def rigorous_sum(terms: np.ndarray, factors: int) -> tuple[np.ndarray, np.ndarray]:
    """Sum ``terms`` over the last axis and bound the error against the exact sum.

    Parameters
    ----------
    terms : (..., T) float array
        Computed products, each of at most ``factors`` exact float factors.
    factors : int
        Largest number of factors in one product.

    Returns
    -------
    value, err : (...) float arrays
        ``|value - exact| <= err`` where ``exact`` is the sum of the exact products.
    """
    T = terms.shape[-1]
    value = terms.sum(axis=-1)
    err = 2.0 * gamma_bound(T + factors) * np.abs(terms).sum(axis=-1) + T * _UNDERFLOW_PER_TERM
    return value, err


def _pairwise_planar(P: np.ndarray) -> np.ndarray:
    """Sum over the first axis (length ``T <= 128``) in the order of numpy's pairwise sum of a
    contiguous axis: sequential below 8 terms, else 8 running partial sums combined as
    ``((r0+r1)+(r2+r3))+((r4+r5)+(r6+r7))`` and the tail added in order."""
    T = P.shape[0]
    if T < 8:
        acc = P[0].copy()
        for i in range(1, T):
            acc += P[i]
        return acc
    r = [P[j].copy() for j in range(8)]
    i = 8
    while i < T - T % 8:
        for j in range(8):
            r[j] += P[i + j]
        i += 8
    acc = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
    while i < T:
        acc += P[i]
        i += 1
    return acc


def rigorous_sum_planar(terms: np.ndarray, factors: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`rigorous_sum` with the term axis FIRST: ``terms`` (T, ...) -> ``(value, err)`` (...).

    The same bound (``2 gamma_{T+F}`` times the computed absolute sum plus the underflow term),
    which is rigorous for any summation order (Higham, eqs. (3.4)-(3.5)); the sums are taken in
    numpy's own order for a contiguous axis, so the results equal
    ``rigorous_sum(np.moveaxis(terms, 0, -1).copy(), factors)`` bit for bit (tests compare them);
    each addition is one numpy call over all rows instead of a reduce over a tiny axis.
    """
    T = terms.shape[0]
    if T > 128:  # numpy recurses above its pairwise block size: use its reduce
        return rigorous_sum(np.ascontiguousarray(np.moveaxis(terms, 0, -1)), factors)
    value = _pairwise_planar(terms)
    err = 2.0 * gamma_bound(T + factors) * _pairwise_planar(np.abs(terms)) + T * _UNDERFLOW_PER_TERM
    return value, err


def vertex_error_bound(nrm: np.ndarray, A: np.ndarray, dv: np.ndarray) -> np.ndarray:
    """Rigorous upper bound of :math:`|\\sum_{k,l} n_k A_{kl} (v_l - \\hat v_l)|` given
    :math:`|v_l - \\hat v_l| \\le dv_l`: the part of a row that changes when the exact vertex
    ``v`` (e.g. on a grid line ``i/5``) is replaced by its float ``\\hat v``.

    .. math::  \\sum_l \\Bigl(\\sum_k |n_k|\\,|A_{kl}|\\Bigr) dv_l

    All terms are non-negative, so the computed sum is below the exact one by a relative
    :math:`\\gamma_{n^2+2}` at most; doubling it (plus an underflow term per product) makes it
    an upper bound. Leading axes of ``nrm`` (..., n), ``A`` (..., n, n), ``dv`` (..., n)
    broadcast.
    """
    n = nrm.shape[-1]
    w = np.einsum("...k,...kl->...l", np.abs(nrm), np.abs(A))
    return 2.0 * np.einsum("...l,...l->...", w, dv) + (n * n + n) * _UNDERFLOW_PER_TERM
