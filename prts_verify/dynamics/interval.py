"""A small vectorized interval evaluator over sympy expression trees, with outward rounding.

Evaluates an expression on many boxes at once: every symbol is bound to a pair of arrays
``(lo, hi)`` (one entry per box) and the result encloses the expression's range on each box.
Used by :func:`prts_verify.dynamics.lipschitz.rigorous_lipschitz`.

Soundness: after every floating-point operation the lower end is moved down and the upper
end up with ``np.nextafter``: one ulp after IEEE +, - and * (correctly rounded), :data:`_ULPS`
ulps after the library functions (``sin``, ``cos``, ``exp``, ``log``, ``pow`` of the platform's libm
are accurate to well within two ulps). Rational constants that are not floats become
two-float enclosures. Supported: numbers (integers, rationals, floats, pi, E), symbols,
``+``, ``*``, integer powers, powers with a non-integer exponent of non-negative bases, ``sin``,
``cos``, ``exp``, ``log``, ``sqrt``, ``Abs``, ``tanh``, ``atan``. Anything else raises
:class:`UnsupportedExpressionError` naming the function.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import sympy as sp

from prts_verify.errors import UnsupportedExpressionError
from prts_verify.numeric import PI_HALF_SHIFT_ROUND, TRIG_EXTREMUM_WIDEN

__all__ = ["UnsupportedExpressionError", "Interval", "evaluate_interval", "evaluate_intervals"]

_ULPS = 2


def _down(a: np.ndarray, ulps: int = _ULPS) -> np.ndarray:
    for _ in range(ulps):
        a = np.nextafter(a, -np.inf)
    return a


def _up(a: np.ndarray, ulps: int = _ULPS) -> np.ndarray:
    for _ in range(ulps):
        a = np.nextafter(a, np.inf)
    return a


class Interval:
    """Arrays of closed intervals ``[lo, hi]`` (elementwise, same shape)."""

    __slots__ = ("hi", "lo")

    def __init__(self, lo: np.ndarray | float, hi: np.ndarray | float) -> None:
        self.lo = np.asarray(lo, dtype=np.float64)
        self.hi = np.asarray(hi, dtype=np.float64)

    @classmethod
    def point(cls, value: float) -> Interval:
        """The degenerate interval ``[value, value]``."""
        return cls(value, value)

    def magnitude(self) -> np.ndarray:
        """:math:`\\max(|lo|, |hi|)`, an upper bound on ``|x|`` over the interval."""
        return np.maximum(np.abs(self.lo), np.abs(self.hi))

    def __add__(self, other: Interval) -> Interval:
        # IEEE addition is correctly rounded: one ulp outward suffices
        with np.errstate(all="ignore"):
            return Interval(_down(self.lo + other.lo, 1), _up(self.hi + other.hi, 1))

    def __mul__(self, other: Interval) -> Interval:
        if other.lo.ndim == 0 and other.lo == other.hi and np.isfinite(other.lo):
            return self._scale(float(other.lo))
        if self.lo.ndim == 0 and self.lo == self.hi and np.isfinite(self.lo):
            return other._scale(float(self.lo))
        with np.errstate(all="ignore"):
            prods = np.stack(
                np.broadcast_arrays(
                    self.lo * other.lo, self.lo * other.hi, self.hi * other.lo, self.hi * other.hi
                )
            )
            # 0 * inf gives NaN; treat it as 0 only if it came from an exact zero end.
            prods = np.where(np.isnan(prods), 0.0, prods)
        # IEEE multiplication is correctly rounded: one ulp outward suffices
        return Interval(_down(prods.min(axis=0), 1), _up(prods.max(axis=0), 1))

    def _scale(self, k: float) -> Interval:
        # multiplication by a finite float constant: monotone, two correctly rounded products
        if k == 0.0:
            return Interval(np.zeros_like(self.lo), np.zeros_like(self.hi))
        with np.errstate(all="ignore"):
            a, b = self.lo * k, self.hi * k
            lo, hi = (a, b) if k > 0 else (b, a)
            lo = np.where(np.isnan(lo), -np.inf, lo)
            hi = np.where(np.isnan(hi), np.inf, hi)
        return Interval(_down(lo, 1), _up(hi, 1))

    def __neg__(self) -> Interval:
        return Interval(-self.hi, -self.lo)


_CONSTS: dict[sp.Expr, Interval] = {}


def _const(expr: sp.Expr) -> Interval:
    """Enclosure of a real constant (cached: sympy's numerics are slow and constants recur)."""
    hit = _CONSTS.get(expr)
    if hit is None:
        if len(_CONSTS) > 10_000:
            _CONSTS.clear()
        hit = _CONSTS[expr] = _const_uncached(expr)
    return hit


def _const_uncached(expr: sp.Expr) -> Interval:
    if expr.is_Integer or expr.is_Float:
        val = float(expr)
        if float(sp.Rational(val)) == val and sp.Rational(val) == sp.Rational(expr):
            return Interval.point(val)
        return Interval(_down(np.float64(val), 1), _up(np.float64(val), 1))
    val = float(sp.N(expr, 30))
    return Interval(_down(np.float64(val), 1), _up(np.float64(val), 1))


def _sin(x: Interval, *, shift: float = 0.0) -> Interval:
    """Interval sine of ``x + shift`` (``shift = pi/2`` gives the cosine)."""
    lo, hi = x.lo + shift, x.hi + shift
    with np.errstate(all="ignore"):
        s_lo, s_hi = np.sin(lo), np.sin(hi)
    lo_v = np.minimum(s_lo, s_hi)
    hi_v = np.maximum(s_lo, s_hi)
    two_pi = 2.0 * np.pi
    # widen a little so that a maximum/minimum point within rounding of an end is counted
    w = TRIG_EXTREMUM_WIDEN * (1.0 + np.maximum(np.abs(lo), np.abs(hi)))
    a, b = lo - w, hi + w
    has_max = np.floor((b - np.pi / 2) / two_pi) >= np.ceil((a - np.pi / 2) / two_pi)
    has_min = np.floor((b + np.pi / 2) / two_pi) >= np.ceil((a + np.pi / 2) / two_pi)
    wide = ~np.isfinite(lo) | ~np.isfinite(hi) | (hi - lo >= two_pi)
    out_lo = np.where(has_min | wide, -1.0, np.maximum(_down(lo_v), -1.0))
    out_hi = np.where(has_max | wide, 1.0, np.minimum(_up(hi_v), 1.0))
    return Interval(out_lo, out_hi)


def _cos(x: Interval) -> Interval:
    # cos t = sin(t + pi/2); the float addition of pi/2 is covered by evaluating on a slightly
    # widened argument interval
    eps = PI_HALF_SHIFT_ROUND * (1.0 + np.maximum(np.abs(x.lo), np.abs(x.hi)))
    return _sin(Interval(x.lo - eps, x.hi + eps), shift=np.pi / 2)


def _monotone(x: Interval, fn: np.ufunc) -> Interval:
    with np.errstate(all="ignore"):
        return Interval(_down(fn(x.lo)), _up(fn(x.hi)))


def _pow(base: Interval, exp: sp.Expr, where: sp.Expr) -> Interval:
    if exp.is_Integer:
        k = int(exp)
        if k == 0:
            return Interval.point(1.0)
        if k < 0:
            if np.any((base.lo <= 0) & (base.hi >= 0)):
                raise UnsupportedExpressionError(f"interval: {where} divides by an interval containing 0")
            inv = Interval(_down(1.0 / base.hi), _up(1.0 / base.lo))
            return _pow(inv, sp.Integer(-k), where)
        with np.errstate(all="ignore"):
            plo, phi = base.lo**k, base.hi**k
        if k % 2 == 1:
            return Interval(_down(plo), _up(phi))
        straddle = (base.lo <= 0) & (base.hi >= 0)
        lo = np.where(straddle, 0.0, np.minimum(plo, phi))
        hi = np.maximum(plo, phi)
        return Interval(np.where(straddle, 0.0, _down(lo)), _up(hi))
    if exp.is_number and exp.is_real:
        if np.any(base.lo < 0):
            raise UnsupportedExpressionError(
                f"interval: {where} raises a possibly negative base to the non-integer power {exp}"
            )
        e_iv = _const(exp)
        e_lo, e_hi = float(e_iv.lo), float(e_iv.hi)
        with np.errstate(all="ignore"):
            cands = np.stack([base.lo**e_lo, base.lo**e_hi, base.hi**e_lo, base.hi**e_hi])
        cands = np.where(np.isnan(cands), 0.0, cands)
        return Interval(np.maximum(_down(cands.min(axis=0)), 0.0), _up(cands.max(axis=0)))
    raise UnsupportedExpressionError(f"interval: unsupported power {where} (exponent must be a number)")


def evaluate_interval(expr: sp.Expr, env: Mapping[sp.Symbol, Interval]) -> Interval:
    """Enclose the range of ``expr`` over the boxes given by ``env``.

    Parameters
    ----------
    expr : sympy expression
    env : mapping Symbol -> Interval
        The box of every free symbol (arrays of the same shape, one entry per box).

    Returns
    -------
    Interval
        ``lo <= expr(x) <= hi`` for every ``x`` in each box (outwardly rounded).

    Raises
    ------
    UnsupportedExpressionError
        A function without an interval extension here, or one undefined on the box.
    """
    return evaluate_intervals([expr], env)[0]


def evaluate_intervals(exprs: Sequence[sp.Expr], env: Mapping[sp.Symbol, Interval]) -> list[Interval]:
    """:func:`evaluate_interval` of several expressions on the same boxes, with common
    subexpressions evaluated once (a Jacobian shares most of its tree with ``f``).

    Parameters
    ----------
    exprs : sequence of sympy expressions
        The expressions.
    env : mapping Symbol -> Interval
        The interval value of every free symbol.
    """
    cache: dict[sp.Expr, Interval] = {}

    def ev(e: sp.Expr) -> Interval:
        hit = cache.get(e)
        if hit is not None:
            return hit
        if e.is_Symbol:
            if e not in env:
                raise UnsupportedExpressionError(f"interval: no box given for the symbol {e}")
            out = env[e]
        elif e.is_number:
            if not e.is_real:
                raise UnsupportedExpressionError(f"interval: non-real constant {e}")
            out = _const(e)
        elif e.is_Add:
            args = [ev(a) for a in e.args]
            out = args[0]
            for a in args[1:]:
                out = out + a
        elif e.is_Mul:
            args = [ev(a) for a in e.args]
            out = args[0]
            for a in args[1:]:
                out = out * a
        elif e.is_Pow:
            if e.exp == sp.Rational(1, 2):
                b = ev(e.base)
                if np.any(b.lo < 0):
                    raise UnsupportedExpressionError(f"interval: sqrt of a possibly negative value in {e}")
                out = _monotone(Interval(np.maximum(b.lo, 0.0), b.hi), np.sqrt)
                out = Interval(np.maximum(out.lo, 0.0), out.hi)
            else:
                out = _pow(ev(e.base), e.exp, e)
        elif isinstance(e, sp.sin):
            out = _sin(ev(e.args[0]))
        elif isinstance(e, sp.cos):
            out = _cos(ev(e.args[0]))
        elif isinstance(e, sp.exp):
            x = ev(e.args[0])
            out = _monotone(x, np.exp)
            out = Interval(np.maximum(out.lo, 0.0), out.hi)
        elif isinstance(e, sp.log):
            x = ev(e.args[0])
            if np.any(x.lo <= 0):
                raise UnsupportedExpressionError(f"interval: log of a possibly non-positive value in {e}")
            out = _monotone(x, np.log)
        elif isinstance(e, sp.tanh):
            x = ev(e.args[0])
            out = _monotone(x, np.tanh)
            out = Interval(np.maximum(out.lo, -1.0), np.minimum(out.hi, 1.0))
        elif isinstance(e, sp.atan):
            out = _monotone(ev(e.args[0]), np.arctan)
        elif isinstance(e, sp.Abs):
            x = ev(e.args[0])
            straddle = (x.lo <= 0) & (x.hi >= 0)
            lo = np.where(straddle, 0.0, np.minimum(np.abs(x.lo), np.abs(x.hi)))
            out = Interval(lo, x.magnitude())
        else:
            raise UnsupportedExpressionError(
                f"interval: the function {type(e).__name__} (in {e}) has no interval extension; "
                "supported: + * pow sin cos exp log sqrt Abs tanh atan"
            )
        cache[e] = out
        return out

    return [ev(sp.sympify(e)) for e in exprs]
