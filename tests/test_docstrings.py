"""Every public function, class and method of the package has a docstring (issue 16).

Public: a name without a leading underscore, in a module without one, at module or class
level. ``UNDOCUMENTED`` lists what is known to lack one; the test fails on any other
undocumented name AND on a listed name that has gained its docstring (so the list only shrinks).
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "prts_verify"

#: Known gaps, to be documented (remove a line when its docstring is written).
UNDOCUMENTED: frozenset[str] = frozenset()


def _public_definitions() -> dict[str, bool]:
    out: dict[str, bool] = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        if path.name.startswith("_") and path.name != "__init__.py":
            continue
        mod = ".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        tree = ast.parse(path.read_text())

        def visit(node: ast.AST, prefix: str) -> None:
            for ch in ast.iter_child_nodes(node):
                if isinstance(ch, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                    if ch.name.startswith("_"):
                        continue
                    out[f"{prefix}{ch.name}"] = bool(ast.get_docstring(ch))
                    if isinstance(ch, ast.ClassDef):
                        visit(ch, f"{prefix}{ch.name}.")

        visit(tree, f"{mod}.")
    return out


def test_every_public_definition_has_a_docstring():
    defs = _public_definitions()
    assert len(defs) > 500, "the scan found too few definitions: is the package path right?"
    missing = {name for name, has in defs.items() if not has}
    new = sorted(missing - UNDOCUMENTED)
    assert not new, f"public definitions without a docstring: {new}"
    fixed = sorted(UNDOCUMENTED - missing)
    assert not fixed, f"documented now, remove from UNDOCUMENTED: {fixed}"
