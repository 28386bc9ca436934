"""Number types, exact <-> float conversion, and every named floating-point tolerance.

Geometry and certificates are exact (``fractions.Fraction``); evaluation, LP proposals,
simulation and plotting are float. Conversions between the two happen here only.
``Fraction(float)`` is lossless, so an exact check sees the very numbers the solver saw.

Every float comparison elsewhere takes a ``tol=`` keyword whose default is one of the
constants below; a bare ``1e-9`` elsewhere in the package is a smell.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable, Sequence
from fractions import Fraction

import numpy as np

from prts_verify.errors import DimensionError, NonFiniteError

__all__ = [
    "GEOM_TOL",
    "LP_FEAS_TOL",
    "LP_MARGIN_TOL",
    "LP_TIGHTEN",
    "SIM_ATOL",
    "SIM_RTOL",
    "SYSID_RANK_TOL",
    "UNIT_ROUNDOFF",
    "Rational",
    "fractions_to_float",
    "nonnegative_constant",
    "from_float_exact",
    "gamma_bound",
    "readonly",
    "to_fraction",
    "to_fraction_matrix",
    "to_fraction_vector",
]

Rational = Fraction

#: Unit roundoff of IEEE binary64 (``2**-53``); used in rigorous error bounds.
UNIT_ROUNDOFF: float = 2.0**-53

#: Primal feasibility tolerance asked of float LP solvers (a proposal, never a proof).
LP_FEAS_TOL: float = 1e-9

#: A float LP margin within this distance of zero is undecided (UNCERTAIN) unless an
#: exact certificate settles it.
LP_MARGIN_TOL: float = 1e-7

#: Non-strict rows are tightened by this much (relative to the row norm) in the float LP
#: so that its proposal satisfies them exactly, not just to solver tolerance.
LP_TIGHTEN: float = 1e-7

#: Tolerance for float views of geometry (plots, locating float points); exact
#: predicates never use it.
GEOM_TOL: float = 1e-12

#: Relative singular-value threshold below which identification data is rank deficient.
SYSID_RANK_TOL: float = 1e-10

#: Integrator tolerances of the ODE world (scipy ``solve_ivp``).
SIM_RTOL: float = 1e-10
SIM_ATOL: float = 1e-12


def to_fraction(value: object, *, name: str = "value") -> Fraction:
    """Convert an exact scalar (int, Fraction, decimal string, or float) to a Fraction.

    Floats are converted losslessly (``Fraction(0.1)`` is the binary value of ``0.1``);
    NaN and infinities raise :class:`NonFiniteError`. Strings are parsed exactly
    (``"1/3"``, ``"0.1"``).
    """
    if isinstance(value, Fraction):
        return value
    if isinstance(value, bool):
        raise DimensionError(f"{name}: expected a number, got a bool ({value!r})")
    if isinstance(value, numbers.Integral):
        return Fraction(int(value))
    if isinstance(value, str):
        try:
            return Fraction(value.strip())
        except (ValueError, ZeroDivisionError) as e:
            raise DimensionError(f"{name}: {value!r} is not an exact number") from e
    if isinstance(value, numbers.Real):
        f = float(value)
        if not math.isfinite(f):
            raise NonFiniteError(f"{name}: expected a finite number, got {f!r}")
        return Fraction(f)
    raise DimensionError(f"{name}: expected a real number, got {type(value).__name__} ({value!r})")


def from_float_exact(value: float, *, name: str = "value") -> Fraction:
    """Lossless float -> Fraction conversion (the explicit entry for float data)."""
    return to_fraction(float(value), name=name)


def to_fraction_vector(values: object, *, name: str = "vector", length: int | None = None) -> tuple[Fraction, ...]:
    """Convert a 1-D sequence (or 1-D array) to a tuple of Fractions, checking its length."""
    if isinstance(values, np.ndarray):
        if values.ndim != 1:
            raise DimensionError(f"{name}: expected a 1-D array, got shape {values.shape}")
        items: Iterable[object] = values.tolist()
    elif isinstance(values, (str, bytes)) or not isinstance(values, Iterable):
        raise DimensionError(f"{name}: expected a sequence of numbers, got {type(values).__name__}")
    else:
        items = values
    out = tuple(to_fraction(v, name=f"{name}[{k}]") for k, v in enumerate(items))
    if length is not None and len(out) != length:
        raise DimensionError(f"{name}: expected length {length}, got {len(out)}")
    return out


def to_fraction_matrix(rows: object, *, name: str = "matrix", ncols: int | None = None) -> tuple[tuple[Fraction, ...], ...]:
    """Convert a 2-D sequence (or 2-D array) to a tuple of Fraction rows of equal length."""
    if isinstance(rows, np.ndarray):
        if rows.ndim != 2:
            raise DimensionError(f"{name}: expected a 2-D array, got shape {rows.shape}")
        rows = rows.tolist()
    if isinstance(rows, (str, bytes)) or not isinstance(rows, Sequence):
        raise DimensionError(f"{name}: expected a sequence of rows, got {type(rows).__name__}")
    out = tuple(to_fraction_vector(r, name=f"{name}[{i}]") for i, r in enumerate(rows))
    widths = {len(r) for r in out}
    if len(widths) > 1:
        raise DimensionError(f"{name}: rows have different lengths {sorted(widths)}")
    if ncols is not None and out and len(out[0]) != ncols:
        raise DimensionError(f"{name}: expected {ncols} columns, got {len(out[0])}")
    return out


def nonnegative_constant(value: object, name: str) -> float:
    """A finite real ``>= 0`` (a Lipschitz constant, a norm) as a float, else a typed error."""
    try:
        val = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as e:
        raise DimensionError(f"{name} must be a real number, got {value!r}") from e
    if not math.isfinite(val):
        raise NonFiniteError(f"{name} must be finite, got {val!r}")
    if val < 0:
        raise NonFiniteError(f"{name} must be non-negative (a Lipschitz constant or a norm), got {val!r}")
    return val


def fractions_to_float(values: object) -> np.ndarray:
    """Round nested Fractions to a read-only float64 array (nearest float per entry)."""
    arr = np.array(values, dtype=object)
    out = np.vectorize(float, otypes=[np.float64])(arr) if arr.size else np.zeros(arr.shape)
    return readonly(out)


def readonly(arr: np.ndarray) -> np.ndarray:
    """Return ``arr`` marked read-only (cached float views must not be mutated)."""
    arr = np.asarray(arr)
    arr.setflags(write=False)
    return arr


def gamma_bound(k: int) -> float:
    """Higham's :math:`\\gamma_k = k u / (1 - k u)`, the relative error bound of a k-term
    float dot product or sum evaluated in any order (u = unit roundoff)."""
    ku = k * UNIT_ROUNDOFF
    if ku >= 1:
        raise ValueError(f"gamma_bound: k={k} too large for a meaningful bound")
    return ku / (1.0 - ku)


# --- rigorous rounding of bound values (dynamics, bounds; appended by the dynamics layer) ---

#: Relative amount by which every returned rigorous float bound (``eps_A, eps_B, eps_c``,
#: ``delta(v)``, margins, Lipschitz bounds) is rounded up: a bound assembled from ``k <= 16``
#: correctly rounded operations on non-negative numbers has relative error at most
#: ``gamma_16 < 16 u (1 + 1e-14)``, so ``(1 + 16 u)`` (then a few ulps) covers it.
BOUND_ROUND_REL: float = 16 * UNIT_ROUNDOFF

#: Absolute amount added when rounding a bound up; covers underflow of products of tiny
#: non-negative terms (each loses at most ``2**-1074``), far below any meaningful margin.
BOUND_ROUND_ABS: float = 2.0**-1000

#: Relative inflation of a matrix 2-norm computed by an SVD (LAPACK: the computed largest
#: singular value is within ``p(n) u ||A||`` of the true one, ``p(n)`` modest for small n).
NORM_ROUND_REL: float = 1e-12


def round_up(value: float | np.ndarray, *, terms: int = 16) -> float | np.ndarray:
    """Round a non-negative bound (scalar or array) up by :data:`BOUND_ROUND_REL` and
    :data:`BOUND_ROUND_ABS`, then one more ulp, so that the float returned is no smaller than
    the exact value of the formula it was computed from.

    ``terms``: the number of correctly rounded operations on non-negative numbers the value
    went through (a norm or dot product of length ``n`` takes about ``2 n``); above 16 the
    relative round-up grows to :math:`\\gamma_{terms}` so that it still covers them."""
    arr = np.asarray(value, dtype=np.float64)
    rel = BOUND_ROUND_REL if terms <= 16 else 2.0 * gamma_bound(int(terms))
    out = np.nextafter(arr * (1.0 + rel) + BOUND_ROUND_ABS, np.inf)
    return float(out) if out.ndim == 0 else out


__all__ += ["BOUND_ROUND_ABS", "BOUND_ROUND_REL", "NORM_ROUND_REL", "round_up"]

#: A state the ODE world locates by event detection (the exit point of a closed-loop run)
#: lies on the crossed facet up to this distance, relative to the row norm: the dense-output
#: error at SIM_RTOL/SIM_ATOL over states of size ~10, with a wide margin.
SIM_EVENT_TOL: float = 1e-8

__all__ += ["SIM_EVENT_TOL"]

#: Relative slack when comparing a stated Lipschitz constant with a sampled lower estimate
#: (the estimate is a float ratio of float differences, accurate to far better than this).
LIPSCHITZ_SAMPLE_RTOL: float = 1e-9

__all__ += ["LIPSCHITZ_SAMPLE_RTOL"]

#: Relative slack of randomized checks (``proofs_check``, property tests) for the float
#: evaluation of the *exact* side of a bound (differences of float Jacobians cancel).
CHECK_EVAL_RTOL: float = 1e-9

__all__ += ["CHECK_EVAL_RTOL"]

#: Absolute slack of randomized checks, relative to the magnitude of the terms whose float
#: difference forms the exact side (a few ulps of cancellation error per operation).
CHECK_CANCEL_TOL: float = 64 * UNIT_ROUNDOFF

__all__ += ["CHECK_CANCEL_TOL"]

#: Largest magnitude of a vertex-row coefficient or margin the batched engine decides: beyond
#: it sums of a few products (the rows, their rigorous error bounds, the LP tightening) can
#: overflow float64 (max ~1.8e308). Such vertex systems are UNCERTAIN ("overflow"), never an
#: error and never a verdict.
ROW_OVERFLOW_LIMIT: float = 1e300

__all__ += ["ROW_OVERFLOW_LIMIT"]
