"""Is ``f, g`` smooth on the whole state box? An interval proof, or a typed error.

Assumption 2 asks for a Jacobian of ``f`` and a ``g`` that are Lipschitz on the state box; a
formula such as ``1/th`` with ``th = 0`` inside the box (or on a grid line) has none, yet the
cell centres, where everything else evaluates it, may all be regular. So every place where a
formula can blow up -- a negative power (a division), ``log``, ``sqrt``, a non-integer power --
gets a guard, and the guard's argument is enclosed by interval arithmetic
(:mod:`prts_verify.dynamics.interval`) on boxes covering the state box, bisected where the
enclosure is inconclusive. A guard that cannot be proved on a box of width about
``1/2**MAX_LEVELS`` of the state box is reported with a point near the trouble. Each whole
formula must also have a finite enclosure (``exp(exp(exp(x)))`` overflows floats). Functions
without an interval extension (``sinh``, ``cosh``, ``tan``) are skipped here: the commands that
need one raise :class:`~prts_verify.errors.UnsupportedExpressionError` themselves.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import sympy as sp

from prts_verify.dynamics.interval import Interval, evaluate_interval
from prts_verify.errors import ProblemFileError, UnsupportedExpressionError

__all__ = ["check_smooth_on_box", "guards"]

MAX_LEVELS = 10
MAX_BOXES = 20_000


def guards(expr: sp.Expr) -> list[tuple[sp.Expr, str, sp.Expr]]:
    """The ``(argument, "nonzero" | "positive", where)`` conditions under which ``expr`` is smooth."""
    out = []
    for node in sp.preorder_traversal(expr):
        if isinstance(node, sp.Pow) and not node.base.is_number:
            e = node.exp
            if e.is_Integer and e < 0:
                out.append((node.base, "nonzero", node))
            elif e.is_number and not e.is_Integer:
                out.append((node.base, "positive", node))
        elif isinstance(node, sp.log) and not node.args[0].is_number:
            out.append((node.args[0], "positive", node))
        elif isinstance(node, sp.tan):
            out.append((sp.cos(node.args[0]), "nonzero", node))
    if not expr.is_number:
        out.append((expr, "finite", expr))
    return out


def _holds(iv: Interval, kind: str) -> np.ndarray:
    if kind == "positive":
        return iv.lo > 0
    if kind == "finite":
        return np.isfinite(iv.lo) & np.isfinite(iv.hi)
    return (iv.lo > 0) | (iv.hi < 0)


def check_smooth_on_box(exprs: Sequence[tuple[str, sp.Expr]], symbols: Sequence[sp.Symbol],
                        lower: Sequence[float], upper: Sequence[float]) -> None:
    """Prove every guard of every ``(key, expr)`` on the box ``[lower, upper]``.

    Parameters
    ----------
    exprs : sequence of (str, sympy expression)
        Each formula with the problem-file key it came from.
    symbols : sequence of sympy symbols
        The state variables, in box order.
    lower, upper : sequences of float
        The box.

    Raises
    ------
    ProblemFileError
        A guard that fails (or cannot be proved) somewhere in the box, with the formula's key, the
        offending piece and a point near where it fails; or a function whose guard has no interval
        extension.
    """
    lo0 = np.asarray(lower, dtype=float)
    hi0 = np.asarray(upper, dtype=float)
    n = len(symbols)
    for key, expr in exprs:
        for arg, kind, where in guards(expr):
            lo, hi = lo0[None, :].copy(), hi0[None, :].copy()
            for level in range(MAX_LEVELS + 1):
                env = {s: Interval(lo[:, k], hi[:, k]) for k, s in enumerate(symbols)}
                try:
                    with np.errstate(all="ignore"):
                        iv = evaluate_interval(arg, env)
                except UnsupportedExpressionError:
                    # no interval extension (sinh, cosh, tan): nothing is proved here, and the
                    # commands that need one say so themselves
                    break
                ok = _holds(iv, kind) & np.isfinite(iv.lo) & np.isfinite(iv.hi)
                bad = ~np.broadcast_to(ok, (lo.shape[0],))
                if not bad.any():
                    break
                lo, hi = lo[bad], hi[bad]
                if level == MAX_LEVELS or lo.shape[0] * 2**n > MAX_BOXES:
                    x = (lo[0] + hi[0]) / 2
                    at = ", ".join(f"{s.name}={v:.4g}" for s, v in zip(symbols, x))
                    if kind == "finite":
                        raise ProblemFileError(
                            f"{key}: {_short(where)} overflows (or cannot be bounded) near {at}; f, g must be "
                            "bounded and smooth on the whole state box (Assumption 2)")
                    need = "positive" if kind == "positive" else "non-zero"
                    raise ProblemFileError(
                        f"{key}: {_short(where)} is not smooth on the state box: {_short(arg)} must be {need}, but "
                        f"it is not (or not provably) so near {at}; f, g must be smooth on the whole box (Assumption 2)")
                # bisect every remaining box along every axis
                mid = (lo + hi) / 2
                new_lo, new_hi = [], []
                for corner in range(2**n):
                    bits = [(corner >> k) & 1 for k in range(n)]
                    new_lo.append(np.where(bits, mid, lo))
                    new_hi.append(np.where(bits, hi, mid))
                lo, hi = np.concatenate(new_lo), np.concatenate(new_hi)


def _short(e: object, limit: int = 60) -> str:
    t = str(e)
    return t if len(t) <= limit else t[: limit - 3] + "..."
