"""Safe parsing of formula strings into sympy expressions -- no ``eval`` anywhere.

``sympy.parse_expr`` evaluates Python code, so a problem file could run
``__import__('os').system(...)``. Here a formula is parsed by Python's ``ast`` module and
the tree is walked: only numbers, the declared symbols, a few constants, arithmetic and a
whitelist of elementary functions are accepted; anything else is a
:class:`~prts_verify.errors.ProblemFileError` naming the offending piece.

Decimal literals are read as the exact decimal they spell (``0.02`` is ``1/50``), so the
symbolic Jacobians and the exact geometry see the numbers the author wrote.
"""

from __future__ import annotations

import ast
from collections.abc import Sequence

import sympy as sp

from prts_verify.errors import ProblemFileError

__all__ = ["parse_formula", "FUNCTIONS", "CONSTANTS"]

FUNCTIONS = {
    "sin": sp.sin,
    "cos": sp.cos,
    "tan": sp.tan,
    "exp": sp.exp,
    "log": sp.log,
    "sqrt": sp.sqrt,
    "tanh": sp.tanh,
    "sinh": sp.sinh,
    "cosh": sp.cosh,
    "atan": sp.atan,
}
CONSTANTS = {"pi": sp.pi, "E": sp.E}

_BINOPS = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.Pow: lambda a, b: a**b,
}


def parse_formula(text: object, symbols: Sequence[sp.Symbol], *, key: str) -> sp.Expr:
    """Parse ``text`` into a sympy expression over ``symbols`` only.

    Parameters
    ----------
    text : str or number
        The formula, e.g. ``"-0.5*sin(0.1*x1 - 0.2*x2) - 4.5"``; a bare number is allowed.
    symbols : sequence of sympy.Symbol
        The declared symbols; any other name is rejected.
    key : str
        Where the formula came from (``"system.f[0]"``), used in error messages.

    Raises
    ------
    ProblemFileError
        Not a formula, an unknown symbol or function, or a disallowed construct.
    """
    if isinstance(text, bool):
        raise ProblemFileError(f"{key}: expected a formula string or a number, got a bool")
    if isinstance(text, (int, float)):
        text = repr(text)
    if not isinstance(text, str):
        raise ProblemFileError(f"{key}: expected a formula string, got {type(text).__name__}")
    if not text.strip():
        raise ProblemFileError(f"{key}: the formula is empty")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as e:
        raise ProblemFileError(f"{key}: {text!r} is not a formula ({e.msg})") from e
    names = {s.name: s for s in symbols}
    return _build(tree.body, text.strip(), names, key)


def _build(node: ast.AST, src: str, names: dict[str, sp.Symbol], key: str) -> sp.Expr:
    if isinstance(node, ast.Constant):
        if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
            raise ProblemFileError(f"{key}: {node.value!r} is not a number")
        literal = ast.get_source_segment(src, node) or repr(node.value)
        return sp.Rational(literal.replace("_", ""))
    if isinstance(node, ast.Name):
        if node.id in names:
            return names[node.id]
        if node.id in CONSTANTS:
            return CONSTANTS[node.id]
        declared = ", ".join(names) or "none"
        raise ProblemFileError(f"{key}: unknown symbol {node.id!r} (declared symbols: {declared})")
    if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
        return _BINOPS[type(node.op)](_build(node.left, src, names, key), _build(node.right, src, names, key))
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.UAdd, ast.USub)):
        v = _build(node.operand, src, names, key)
        return -v if isinstance(node.op, ast.USub) else v
    if isinstance(node, ast.Call):
        if not isinstance(node.func, ast.Name) or node.func.id not in FUNCTIONS:
            what = ast.get_source_segment(src, node.func) or "?"
            allowed = ", ".join(sorted(FUNCTIONS))
            raise ProblemFileError(f"{key}: the function {what!r} is not allowed (allowed: {allowed})")
        if node.keywords or len(node.args) != 1:
            raise ProblemFileError(f"{key}: {node.func.id}() takes exactly one positional argument")
        return FUNCTIONS[node.func.id](_build(node.args[0], src, names, key))
    piece = ast.get_source_segment(src, node) or type(node).__name__
    raise ProblemFileError(f"{key}: {piece!r} is not allowed in a formula (only numbers, symbols, + - * / ** and elementary functions)")
