"""Number types, exact <-> float conversion, and every named floating-point tolerance.

Geometry and certificates are exact (``fractions.Fraction``); evaluation, LP proposals,
simulation and plotting are float. Conversions between the two happen here only.
``Fraction(float)`` is lossless, so an exact check sees the very numbers the solver saw.

The number rule (:func:`to_fraction`): exact numbers -- every ``numbers.Rational``
(``int``, ``Fraction``, numpy integers, ``sympy.Integer``/``Rational``, ``gmpy2.mpz``/``mpq``),
``decimal.Decimal`` and exact strings -- convert exactly, through numerator and
denominator. Floating-point numbers -- ``float`` (so ``numpy.float64``, a float subclass),
every numpy float, ``sympy.Float``, ``mpmath.mpf``, ``gmpy2.mpfr`` -- are inexact data: the
exact constructors refuse them (:class:`~prts_verify.errors.InexactInputError`), the explicit
float entries (``from_float_*``, :func:`from_float_exact`, membership queries) take their
exact binary value. No value is ever passed through ``float()`` on its way to a Fraction.

Every float comparison elsewhere takes a ``tol=`` keyword whose default is one of the
constants below; a bare ``1e-9`` elsewhere in the package is a smell.

Why one module of about 620 lines: it is the single home of the number rule and of every named
tolerance, so that no tolerance is defined twice.
"""

from __future__ import annotations

import decimal
import math
import numbers
from collections.abc import Iterable, Sequence
from fractions import Fraction

import numpy as np

from prts_verify.errors import DimensionError, InexactInputError, NonFiniteError

__all__ = [
    "GEOM_TOL",
    "LINPROG_ACCEPT_TOL",
    "LP_CLEAR_OPT_TOL",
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
    "to_exact_fraction",
    "to_fraction",
    "to_fraction_matrix",
    "to_fraction_vector",
]

Rational = Fraction

#: Unit roundoff of IEEE binary64 (``2**-53``); used in rigorous error bounds.
UNIT_ROUNDOFF: float = 2.0**-53

#: Primal feasibility tolerance asked of float LP solvers (a proposal, never a proof).
LP_FEAS_TOL: float = 1e-9

#: Relative margin by which a basis of the enumeration backend's box kernel must be optimal
#: (multipliers, reduced costs, slacks of the other rows and bounds) to be taken without the
#: full enumeration: far above LP_FEAS_TOL and the rounding of the small solves, so that the
#: enumeration could not pick another vertex (a proposal shortcut, never a proof).
LP_CLEAR_OPT_TOL: float = 1e-6

#: A float LP margin within this distance of zero is undecided (UNCERTAIN) unless an
#: exact certificate settles it.
LP_MARGIN_TOL: float = 1e-7

#: Largest row violation at which ``scipy.optimize.linprog`` still accepts a solution HiGHS
#: calls optimal (``_check_result``: ``10 * sqrt(tol)`` with its default ``tol = 1e-9``); the
#: campaign's direct HiGHS oracle accepts exactly what linprog accepts, so its answers are
#: linprog's.
LINPROG_ACCEPT_TOL: float = 10.0 * math.sqrt(1e-9)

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


def _binary_ratio(value: object, name: str) -> Fraction:
    """The exact value of a binary floating-point number (``as_integer_ratio`` or mpmath's
    ``_mpf_ = (sign, mantissa, exponent, bitcount)``), NaN and infinities refused."""
    mpf = getattr(value, "_mpf_", None)
    if mpf is not None:  # sympy.Float, mpmath.mpf: arbitrary-precision binary values
        sign, man, exp, bc = mpf
        if man == 0 and (exp, bc) != (0, 0):  # mpmath encodes inf and nan as zero mantissas
            raise NonFiniteError(f"{name}: expected a finite number, got {value!r}")
        q = Fraction(int(man)) * (Fraction(2) ** int(exp))
        return -q if sign else q
    try:
        p, q = value.as_integer_ratio()  # type: ignore[attr-defined]
    except (OverflowError, ValueError) as e:
        raise NonFiniteError(f"{name}: expected a finite number, got {value!r}") from e
    return Fraction(int(p), int(q))


def _is_binary_float(value: object) -> bool:
    return isinstance(value, (float, np.floating))


def to_fraction(value: object, *, name: str = "value", allow_inexact: bool = True, hint: str = "") -> Fraction:
    """Convert a real scalar to a Fraction without rounding, or refuse it with a typed error.

    The rule, by kind of number:

    - **exact numbers** are converted exactly: ``int`` and every ``numbers.Integral``
      (numpy integers, ``sympy.Integer``, ``gmpy2.mpz``); ``Fraction`` and every
      ``numbers.Rational`` (``sympy.Rational``, ``gmpy2.mpq``) through numerator and
      denominator; ``decimal.Decimal``; strings, parsed exactly (``"1/3"``, ``"0.1"``).
    - **binary floating-point numbers** (``float``, numpy floats of every width, and the
      arbitrary-precision ``sympy.Float``, ``mpmath.mpf``, ``gmpy2.mpfr``) are inexact
      *data*: with ``allow_inexact`` (the default of this function; the ``from_float_*``
      entries) they become their exact binary value -- ``Fraction(0.1)`` is
      ``3602879701896397/36028797018963968``, not ``1/10`` -- which is lossless, so an exact
      check sees the very number a float solver saw. Without ``allow_inexact`` (the exact
      constructors) they raise :class:`InexactInputError` naming the type.
    - anything else (``bool``, complex, ``None``, sympy expressions such as ``pi``) is a
      :class:`DimensionError`; NaN and infinities are a :class:`NonFiniteError`.

    Nothing is ever sent through ``float()``: that would round ``sympy.Rational(1, 3)`` or a
    200-bit ``mpfr`` silently.

    Parameters
    ----------
    value : object
        The scalar.
    name : str
        What to call it in error messages (``"A[2][0]"``).
    allow_inexact : bool
        Whether floating-point numbers are accepted (at their exact binary value).
    hint : str
        Appended to the :class:`InexactInputError` message (where the float entry is).

    Raises
    ------
    InexactInputError
        A floating-point number and ``allow_inexact`` is false.
    NonFiniteError
        NaN or an infinity.
    DimensionError
        Not a real number, or a string that does not spell one.

    Examples
    --------
    >>> import decimal
    >>> to_fraction(decimal.Decimal("0.1")), to_fraction("1/3")
    (Fraction(1, 10), Fraction(1, 3))
    >>> to_fraction(0.5, allow_inexact=False)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    prts_verify.errors.InexactInputError: value: got the float 0.5, an inexact ...
    """
    if isinstance(value, Fraction):
        return value
    if isinstance(value, bool):
        raise DimensionError(f"{name}: expected a number, got a bool ({value!r})")
    if isinstance(value, numbers.Integral):
        return Fraction(int(value))
    if isinstance(value, numbers.Rational):
        try:
            return Fraction(int(value.numerator), int(value.denominator))
        except (TypeError, ValueError, ZeroDivisionError) as e:
            raise DimensionError(f"{name}: {type(value).__name__} {value!r} is not a finite rational") from e
    if isinstance(value, decimal.Decimal):
        if not value.is_finite():
            raise NonFiniteError(f"{name}: expected a finite number, got {value!r}")
        return Fraction(value)
    if isinstance(value, str):
        try:
            return Fraction(value.strip())
        except (ValueError, ZeroDivisionError) as e:
            raise DimensionError(f"{name}: {value!r} is not an exact number") from e
    inexact = _is_binary_float(value) or (
        isinstance(value, numbers.Real) and (hasattr(value, "_mpf_") or hasattr(value, "as_integer_ratio"))
    )
    if inexact:
        if not allow_inexact:
            # Non-finite values are refused as floats first: the exact entry takes no float at all.
            raise InexactInputError(
                f"{name}: got the {type(value).__name__} {value!r}, an inexact (floating-point) number; "
                "exact data takes int, Fraction, numbers.Rational (sympy.Rational, gmpy2.mpq), "
                "decimal.Decimal or exact strings" + (f" -- {hint}" if hint else "")
            )
        return _binary_ratio(value, name)
    if isinstance(value, numbers.Real):
        # A real type with no exact value to read off: converting it through float() could
        # round it, so it is refused rather than guessed at.
        raise InexactInputError(
            f"{name}: {type(value).__name__} {value!r} has no lossless conversion to a Fraction; "
            "convert it explicitly (Fraction, or float() if the nearest binary64 is meant)"
        )
    if getattr(value, "is_number", False) is True:  # a sympy number that is not Integer/Rational/Float
        if value.is_finite is not True:  # type: ignore[attr-defined]
            raise NonFiniteError(f"{name}: expected a finite number, got {value!r}")
        raise DimensionError(f"{name}: {value!r} is not a rational number, so no Fraction holds it exactly")
    raise DimensionError(f"{name}: expected a real number, got {type(value).__name__} ({value!r})")


def to_exact_fraction(value: object, *, name: str = "value", hint: str = "") -> Fraction:
    """:func:`to_fraction` for exact data: floating-point numbers raise InexactInputError.

    Parameters
    ----------
    value : exact number
        The scalar.
    name : str
        What to call it in error messages.
    hint : str
        Appended to the InexactInputError message (where the float entry is).
    """
    return to_fraction(value, name=name, allow_inexact=False, hint=hint)


def from_float_exact(value: object, *, name: str = "value") -> Fraction:
    """Lossless float -> Fraction conversion (the explicit entry for float data).

    Accepts every binary floating-point type at its exact value (``numpy.longdouble``,
    ``sympy.Float`` and ``gmpy2.mpfr`` included, without a detour through binary64), and
    exact numbers as they are.

    Parameters
    ----------
    value : float or exact number
        The scalar.
    name : str
        What to call it in error messages.
    """
    return to_fraction(value, name=name, allow_inexact=True)


def to_fraction_vector(
    values: object, *, name: str = "vector", length: int | None = None, allow_inexact: bool = True
) -> tuple[Fraction, ...]:
    """Convert a 1-D sequence (or 1-D array) to a tuple of Fractions, checking its length
    (entries by the rule of :func:`to_fraction`).

    Parameters
    ----------
    values : 1-D sequence or array
        The vector.
    name : str
        What to call it in error messages.
    length : int, optional
        Required length.
    allow_inexact : bool
        Whether floating-point entries are accepted (at their exact binary value).
    """
    if isinstance(values, np.ndarray):
        if values.ndim != 1:
            raise DimensionError(f"{name}: expected a 1-D array, got shape {values.shape}")
        items: Iterable[object] = values.tolist()
    elif isinstance(values, (str, bytes)) or not isinstance(values, Iterable):
        raise DimensionError(f"{name}: expected a sequence of numbers, got {type(values).__name__}")
    else:
        items = values
    out = tuple(to_fraction(v, name=f"{name}[{k}]", allow_inexact=allow_inexact) for k, v in enumerate(items))
    if length is not None and len(out) != length:
        raise DimensionError(f"{name}: expected length {length}, got {len(out)}")
    return out


def to_fraction_matrix(
    rows: object, *, name: str = "matrix", ncols: int | None = None, allow_inexact: bool = True
) -> tuple[tuple[Fraction, ...], ...]:
    """Convert a 2-D sequence (or 2-D array) to a tuple of Fraction rows of equal length.

    Parameters
    ----------
    rows : 2-D sequence or array
        The matrix.
    ncols : int, optional
        Required number of columns.
    name, allow_inexact
        As in :func:`to_fraction_vector`.
    """
    if isinstance(rows, np.ndarray):
        if rows.ndim != 2:
            raise DimensionError(f"{name}: expected a 2-D array, got shape {rows.shape}")
        rows = rows.tolist()
    if isinstance(rows, (str, bytes)) or not isinstance(rows, Sequence):
        raise DimensionError(f"{name}: expected a sequence of rows, got {type(rows).__name__}")
    out = tuple(to_fraction_vector(r, name=f"{name}[{i}]", allow_inexact=allow_inexact) for i, r in enumerate(rows))
    widths = {len(r) for r in out}
    if len(widths) > 1:
        raise DimensionError(f"{name}: rows have different lengths {sorted(widths)}")
    if ncols is not None and out and len(out[0]) != ncols:
        raise DimensionError(f"{name}: expected {ncols} columns, got {len(out[0])}")
    return out


def nonnegative_constant(value: object, name: str) -> float:
    """A finite real ``>= 0`` (a Lipschitz constant, a norm) as a float, else a typed error.

    Parameters
    ----------
    value : real
        The constant.
    name : str
        What to call it in error messages.
    """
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
    """Round nested Fractions to a read-only float64 array (nearest float per entry).

    Parameters
    ----------
    values : nested sequences of Fraction
        The exact values.
    """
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

#: Relative tolerance for deciding that a duration is a whole number of physics steps
#: (``0.1 / 0.002`` is 50.000000000000004 in binary floating point); the rollout loop, the
#: terrain world and the MJCF world all use it.
STEP_RTOL: float = 1e-9

#: Default agreement of two affine models (:meth:`AffineModel.allclose`): the same model
#: reached by different float routes (a linearization, an exact fit) agrees far better.
MODEL_RTOL: float = 1e-9
MODEL_ATOL: float = 1e-12

#: Slack when flooring a float that should be a whole number: ``4096 ** (1 / 3)`` is
#: 15.999999999999998, whose floor would lose a division.
FLOOR_SLACK: float = 1e-9

#: Interval sine: an extremum within this distance (times ``1 + |end|``) of an interval end
#: counts as inside, so rounding of the end points can only widen the enclosure (sound).
TRIG_EXTREMUM_WIDEN: float = 1e-9
#: Interval cosine as ``sin(t + pi/2)``: the float ``pi/2`` and the float addition are off by
#: less than 2 u (times ``1 + |t|``); the argument interval is widened by this (about 3.6 u).
PI_HALF_SHIFT_ROUND: float = 4e-16

#: Directed rounding of the rigorous Lipschitz lower bound (``lipschitz._proved_lower``): the
#: relative error allowed per summand of a float sum (about 9 u; a sum of ``c`` terms is off
#: by at most ``(c - 1) u`` times the sum of magnitudes) ...
ROUND_PER_TERM: float = 1e-15
#: ... and per short chain of float operations (a norm of a few entries, a quotient; about 90 u).
ROUND_CHAIN_REL: float = 1e-14

#: The campaign's independent LP oracle calls a vertex system clearly feasible above this
#: margin (relative to the row size); between 0 and it the oracle is inconclusive (never a
#: violation, counted).
ORACLE_MARGIN_TOL: float = 1e-7
#: Relative slack on ``T0`` for the integrator's event location in the campaign's closed loops
#: (SIM_RTOL-level errors, with a wide margin) ...
T0_REL_TOL: float = 1e-6
#: ... and absolute slack in seconds (a ``T0`` of 0 still allows the exit step itself).
T0_ABS_TOL: float = 1e-9

__all__ += ["FLOOR_SLACK", "MODEL_ATOL", "MODEL_RTOL", "ORACLE_MARGIN_TOL", "PI_HALF_SHIFT_ROUND", "ROUND_CHAIN_REL",
            "ROUND_PER_TERM", "STEP_RTOL", "T0_ABS_TOL", "T0_REL_TOL", "TRIG_EXTREMUM_WIDEN"]

#: Relative slack when comparing a stated Lipschitz constant with a sampled lower estimate
#: (the estimate is a float ratio of float differences, accurate to far better than this).
LIPSCHITZ_SAMPLE_RTOL: float = 1e-9

__all__ += ["LIPSCHITZ_SAMPLE_RTOL"]

#: Slack (relative to the largest measured speed) before an identification's samples are said to
#: refute a world's velocity error bound: the lower bound is a float LP answer, and a bound the
#: data exceed only by solver noise is not refuted.
VELOCITY_REFUTE_RTOL: float = 1e-6
__all__ += ["VELOCITY_REFUTE_RTOL"]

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

# --- tolerances of the reach layer's float proposals (lp, engine, socp, decide) ---

#: Floor of a row scale (a row's largest absolute entry) before it divides or multiplies:
#: an all-zero row then scales to a finite number instead of 0/0. Only rows whose largest
#: entry lies below it (in practice all-zero rows) are affected, and its reciprocal (1e300)
#: stays finite.
SCALE_FLOOR: float = 1e-300

#: Relative singularity threshold of the tiny batched solves of the enumeration backend and
#: the KKT multipliers: ``M`` (p x p) counts as singular when ``|det M| <= 1e-13 * prod_i
#: max_j |M_ij|`` (by Hadamard's bound the ratio is at most ``p^(p/2)``). About 900 u: well
#: above the rounding of a determinant of the ``p <= 4`` rows used here, so a singular subset
#: that rounding made nonzero is not taken for a vertex (a proposal test only; certificates
#: decide).
LP_SINGULAR_REL: float = 1e-13

#: The phase-1 optimum ``t*`` (rows scaled to max-abs 1) must exceed this for its KKT
#: multipliers to be proposed as Farkas multipliers: at the enumeration's feasibility tolerance
#: (LP_FEAS_TOL) a smaller ``t*`` is indistinguishable from a feasible non-strict part.
PHASE1_POSITIVE_TOL: float = 1e-9

#: A KKT multiplier no more negative than this (relative to ``1 + max |lambda|``; the phase-1
#: multipliers sum to 1) is rounding noise of the small solve and is clipped to 0; a more
#: negative one means the vertex is not dual feasible and the dual LP is asked instead.
KKT_SIGN_TOL: float = 1e-12

#: Relative margin (times ``1 + |r|``) by which the scaled phase-1 multipliers overshoot the
#: strict row's maximum: room for the rounding that the rigorous float Farkas check charges,
#: so a clear refutation is not lost to it (the check still decides).
PHASE1_FARKAS_MARGIN: float = 1e-6

#: Relative round-up of a float Euclidean vector norm that enters a rigorous bound (the
#: enclosure's ``||x_err||`` in rho): ``numpy.linalg.norm`` of the few state entries is off by
#: a few ulps, far below this.
VECTOR_NORM_ROUND_REL: float = 1e-12

#: Relative tightenings of the non-strict and ``P_u`` rows of the SOCP proposal, tried in
#: turn when the exact check rejects the answer: first at the LP proposals' level
#: (LP_FEAS_TOL), then above Clarabel's default accuracy (1e-8), so that an interior-point
#: answer lands strictly inside the rows rather than on them to solver accuracy.
SOCP_TIGHTEN: tuple[float, ...] = (1e-9, 1e-6)

__all__ += ["KKT_SIGN_TOL", "LP_SINGULAR_REL", "PHASE1_FARKAS_MARGIN", "PHASE1_POSITIVE_TOL", "SCALE_FLOOR",
            "SOCP_TIGHTEN", "VECTOR_NORM_ROUND_REL"]


def float_down(q: Fraction) -> float:
    """The largest float ``<= q`` (a certified lower bound of an exact value, e.g. a radius).

    ``q`` must lie within the float range (``|q| < 2**1024``).
    """
    f = float(q)  # correctly rounded: at most one float step above q
    if Fraction(f) > q:
        f = math.nextafter(f, -math.inf)
    return f


def sqrt_upper_bound(q: Fraction) -> Fraction:
    """A rational ``r >= sqrt(q)`` within a few ulps of it, for ``q`` in ``[2**-1000, 2**1000]``
    or zero (Euclidean norms of exact vectors, for certified distances)."""
    if q < 0:
        raise ValueError(f"sqrt_upper_bound: negative argument {q}")
    if q == 0:
        return Fraction(0)
    r = Fraction(math.sqrt(float(q)))
    while r * r < q:  # float(q) and sqrt are each correctly rounded: a few steps at most
        r = Fraction(math.nextafter(float(r), math.inf))
    return r


__all__ += ["float_down", "sqrt_upper_bound"]

#: Exact values with more decimal digits than this (numerator or denominator) are displayed
#: rounded, with their digit counts: a volume of cddlib's samplelp3 has thousands of digits,
#: beyond Python's int-to-str limit (4300 digits, a ValueError) and any reader's patience.
DISPLAY_MAX_DIGITS: int = 40

__all__ += ["DISPLAY_MAX_DIGITS", "decimal_digits", "format_exact", "format_fraction"]


def decimal_digits(k: int) -> int:
    """Number of decimal digits of ``|k|`` (1 for 0), without converting it to a string."""
    k = abs(k)
    if k == 0:
        return 1
    d = int(k.bit_length() * math.log10(2)) + 1  # within one of the true count
    if 10 ** (d - 1) > k:
        d -= 1
    elif 10**d <= k:
        d += 1
    return d


def format_exact(q: Fraction) -> str:
    """An exact number as a reader writes it: ``8.5`` when a short decimal is exact, else
    :func:`format_fraction` (``1/3``). For displays only.

    Parameters
    ----------
    q : Fraction
        The number.

    Examples
    --------
    >>> format_exact(Fraction(-17, 2)), format_exact(Fraction(1, 3)), format_exact(Fraction(4))
    ('-8.5', '1/3', '4')
    """
    q = Fraction(q)
    if q.denominator == 1:
        return str(q.numerator)
    r = repr(float(q))
    if len(r) <= 18 and Fraction(r) == q:
        return r
    return format_fraction(q)


def format_fraction(q: Fraction, *, max_digits: int = DISPLAY_MAX_DIGITS, sig: int = 6) -> str:
    """``str(q)`` when it is short; otherwise ``q`` rounded to ``sig`` significant digits with
    the digit counts of its numerator and denominator (for displays, never for data).

    Parameters
    ----------
    q : Fraction
        The number.
    max_digits : int
        Longest ``str(q)`` shown as it is.
    sig : int
        Significant digits otherwise.

    Examples
    --------
    >>> format_fraction(Fraction(1, 3))
    '1/3'
    >>> format_fraction(Fraction(10**50 + 1, 3))
    '3.33333e+49 (exact: 51-digit numerator / 1-digit denominator)'
    """
    q = Fraction(q)
    dn, dd = decimal_digits(q.numerator), decimal_digits(q.denominator)
    if dn <= max_digits and dd <= max_digits:
        return str(q)
    a = abs(q)
    # decimal exponent from logs of the (arbitrarily large) ints, then fixed exactly
    e = math.floor(math.log10(a.numerator) - math.log10(a.denominator))
    m = a / Fraction(10) ** e
    while m >= 10:
        m, e = m / 10, e + 1
    while m < 1:
        m, e = m * 10, e - 1
    N = round(m * 10 ** (sig - 1))  # exact, half to even (no double rounding through a float)
    if N == 10**sig:  # 9.999996 rounded up to 10.00000
        N, e = N // 10, e + 1
    mant = f"{N // 10 ** (sig - 1)}.{N % 10 ** (sig - 1):0{sig - 1}d}" if sig > 1 else str(N)
    sign = "-" if q < 0 else ""
    return f"{sign}{mant}e{e:+d} (exact: {dn}-digit numerator / {dd}-digit denominator)"
