"""Policy for the committed walkthroughs in ``notebooks/``.

Outputs: notebooks are committed **without outputs** -- no outputs, no execution counts, no
volatile metadata, canonical JSON (``python scripts/notebooks.py strip`` produces exactly that
form). Diffs stay small and reviewable, and no figure in the repository can be stale: the
figures are produced by running the notebook (``tests/test_notebooks.py`` does, on every run).

Thinness: a notebook is a walkthrough over the public API, not a place for library logic
(docs/ARCHITECTURE.md). Checked with ``ast`` over the code cells:

- imports come from public ``prts_verify`` / ``proofs_check`` modules (no ``_private`` module
  or name), the
  standard library, or a short list of third-party packages for plotting and testing; the
  heavy backends (cdd, cvxpy, clarabel, mujoco) are reached only through prts_verify;
- no private attribute access (``obj._x``) -- a notebook that needs one has found missing API;
- no classes, and no function longer than ``MAX_FUNCTION_LINES`` lines (a property under test
  or a little plotting glue, not an algorithm).
"""

from __future__ import annotations

import ast
import importlib.util
import json
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
NB_DIR = REPO / "notebooks"
NOTEBOOKS = sorted(NB_DIR.glob("*.ipynb"))
IDS = [p.stem for p in NOTEBOOKS]

MAX_FUNCTION_LINES = 12
FIRST_PARTY = {"prts_verify", "proofs_check"}
THIRD_PARTY = {"numpy", "matplotlib", "sympy", "scipy", "hypothesis", "IPython", "networkx"}
BACKENDS = {"cdd", "cvxpy", "clarabel", "mujoco"}


def _cells(path: Path) -> list[dict]:
    return json.loads(path.read_text(encoding="utf-8"))["cells"]


def _source(cell: dict) -> str:
    src = cell["source"]
    return "".join(src) if isinstance(src, list) else src


def _code(path: Path) -> list[tuple[int, ast.Module]]:
    """Parsed code cells; IPython magics and shell escapes are blanked first."""
    out = []
    for k, cell in enumerate(_cells(path)):
        if cell["cell_type"] != "code":
            continue
        lines = ["" if ln.lstrip().startswith(("%", "!")) else ln for ln in _source(cell).split("\n")]
        out.append((k, ast.parse("\n".join(lines), filename=f"{path.name}[cell {k}]")))
    return out


def test_notebooks_exist_and_are_numbered() -> None:
    assert NOTEBOOKS, "no notebooks"
    for p in NOTEBOOKS:
        assert p.stem[:2].isdigit() and p.stem[2] == "_", f"{p.name}: name it NN_topic.ipynb"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=IDS)
def test_committed_without_outputs(path: Path) -> None:
    nb = json.loads(path.read_text(encoding="utf-8"))
    for k, cell in enumerate(nb["cells"]):
        if cell["cell_type"] == "code":
            assert cell.get("outputs") == [], f"{path.name} cell {k} has outputs -- run scripts/notebooks.py strip"
            assert cell.get("execution_count") is None, f"{path.name} cell {k} has an execution count"
        assert not cell.get("attachments"), f"{path.name} cell {k} has attachments"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=IDS)
def test_canonical_form(path: Path) -> None:
    """Byte-for-byte what ``scripts/notebooks.py strip`` writes (so diffs are minimal)."""
    nbformat = pytest.importorskip("nbformat")
    spec = importlib.util.spec_from_file_location("prts_notebook_tool", REPO / "scripts" / "notebooks.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    text = path.read_text(encoding="utf-8")
    assert text == tool.dumps(tool.normalize(nbformat.reads(text, as_version=4))), (
        f"{path.name} is not in canonical form -- run: python scripts/notebooks.py strip {path.relative_to(REPO)}"
    )


@pytest.mark.parametrize("path", NOTEBOOKS, ids=IDS)
def test_starts_with_a_title(path: Path) -> None:
    first = _cells(path)[0]
    assert first["cell_type"] == "markdown" and _source(first).startswith("# "), f"{path.name}: start with a '# Title' cell"


def _allowed_module(name: str) -> str | None:
    """None if importing ``name`` is allowed, else the reason."""
    parts = name.split(".")
    top = parts[0]
    if top in FIRST_PARTY:
        if any(p.startswith("_") for p in parts[1:]):
            return f"private module {name}"
        return None
    if top in BACKENDS:
        return f"backend {name} (reach it through prts_verify)"
    if top in THIRD_PARTY or top in sys.stdlib_module_names:
        return None
    return f"unexpected dependency {name}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=IDS)
def test_thin_over_the_public_api(path: Path) -> None:
    problems = []
    for k, tree in _code(path):
        for node in ast.walk(tree):
            where = f"cell {k} line {getattr(node, 'lineno', '?')}"
            if isinstance(node, ast.Import):
                problems += [f"{where}: {why}" for a in node.names if (why := _allowed_module(a.name))]
            elif isinstance(node, ast.ImportFrom):
                mod = node.module or ""
                if node.level:
                    problems.append(f"{where}: relative import")
                elif why := _allowed_module(mod):
                    problems.append(f"{where}: {why}")
                elif mod.split(".")[0] in FIRST_PARTY:
                    problems += [f"{where}: private name {mod}.{a.name}" for a in node.names if a.name.startswith("_")]
            elif isinstance(node, ast.ClassDef):
                problems.append(f"{where}: class {node.name} -- library logic belongs in prts_verify")
            elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                length = node.end_lineno - node.lineno + 1
                if length > MAX_FUNCTION_LINES:
                    problems.append(f"{where}: function {node.name} has {length} lines (max {MAX_FUNCTION_LINES})")
            elif isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__"):
                problems.append(f"{where}: private attribute .{node.attr}")
    assert not problems, f"{path.name}:\n  " + "\n  ".join(problems)
