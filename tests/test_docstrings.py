"""Every public function, class and method of the package has a docstring, and every one of
their parameters is mentioned in it (issue 16; python-control's parameter check).

Public: a name without a leading underscore, in a module without one, at module or class
level. ``UNDOCUMENTED`` lists what is known to lack one; the test fails on any other
undocumented name AND on a listed name that has gained its docstring (so the list only shrinks).

A parameter is documented when its name appears as a word in the docstring -- a numpydoc
``Parameters`` entry (``a, b : int``) or the prose (``seed`` seeds ...); ``self``, ``cls``
and underscore names are exempt, and the parameters of a class's ``__init__`` belong in the
class docstring (or ``__init__``'s). ``UNDOCUMENTED_PARAMETERS`` lists the known gaps, as
``"module.qualname:parameter"``, under the same only-shrinks rule.
"""

from __future__ import annotations

import ast
import re
from collections.abc import Iterator
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "prts_verify"

#: Known gaps, to be documented (remove a line when its docstring is written).
UNDOCUMENTED: frozenset[str] = frozenset()

#: Known parameter gaps (issue 16: 316 at the start, in 57 modules; all documented since). Keep
#: it empty: a new public parameter needs its docstring entry.
UNDOCUMENTED_PARAMETERS: frozenset[str] = frozenset()


def _parameters(fn: ast.FunctionDef | ast.AsyncFunctionDef) -> list[str]:
    a = fn.args
    names = [x.arg for x in (*a.posonlyargs, *a.args, *a.kwonlyargs)]
    names += [x.arg for x in (a.vararg, a.kwarg) if x is not None]
    return [p for p in names if p not in ("self", "cls") and not p.startswith("_")]


def _mentions(doc: str, name: str) -> bool:
    # a word of its own: ``x`` must not count as mentioned by ``x_e`` or ``max``
    return re.search(rf"(?<![A-Za-z0-9_]){re.escape(name)}(?![A-Za-z0-9_])", doc) is not None


def _undocumented_parameters() -> tuple[set[str], int]:
    """``"module.qualname:parameter"`` of every public parameter its docstring never names,
    and how many public parameters there are."""
    out: set[str] = set()
    total = 0

    def visit(node: ast.AST, prefix: str, cls: ast.ClassDef | None) -> None:
        nonlocal total
        for ch in ast.iter_child_nodes(node):
            if isinstance(ch, ast.ClassDef) and not ch.name.startswith("_"):
                visit(ch, f"{prefix}{ch.name}.", ch)
            elif isinstance(ch, (ast.FunctionDef, ast.AsyncFunctionDef)):
                if ch.name == "__init__" and cls is not None:
                    where, doc = prefix[:-1], f"{ast.get_docstring(cls) or ''}\n{ast.get_docstring(ch) or ''}"
                elif not ch.name.startswith("_"):
                    where, doc = f"{prefix}{ch.name}", ast.get_docstring(ch) or ""
                else:
                    continue
                for p in _parameters(ch):
                    total += 1
                    if not _mentions(doc, p):
                        out.add(f"{where}:{p}")

    for mod, tree in _modules():
        visit(tree, f"{mod}.", None)
    return out, total


def _modules() -> Iterator[tuple[str, ast.Module]]:
    for path in sorted(PACKAGE.rglob("*.py")):
        if path.name.startswith("_") and path.name != "__init__.py":
            continue
        yield ".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts), ast.parse(path.read_text())


def _public_definitions() -> dict[str, bool]:
    out: dict[str, bool] = {}
    for mod, tree in _modules():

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


def test_every_public_parameter_is_documented():
    missing, total = _undocumented_parameters()
    assert total > 800, "the scan found too few parameters: is the package path right?"
    new = sorted(missing - UNDOCUMENTED_PARAMETERS)
    assert not new, f"parameters their docstring does not mention (numpydoc Parameters or prose): {new}"
    fixed = sorted(UNDOCUMENTED_PARAMETERS - missing)
    assert not fixed, f"documented now (or gone), remove from UNDOCUMENTED_PARAMETERS: {fixed}"


def test_parameter_check_can_fail():
    # the matcher itself: a parameter named only inside a longer word is not documented
    tree = ast.parse('''def f(x, seed, *args, _private=1, **kw):\n    """Use ``x_e``, max and seed; kw."""\n''')
    fn = tree.body[0]
    doc = ast.get_docstring(fn)
    assert _parameters(fn) == ["x", "seed", "args", "kw"]
    assert [p for p in _parameters(fn) if not _mentions(doc, p)] == ["x", "args"]
