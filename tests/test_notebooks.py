"""Execute every walkthrough in ``notebooks/`` top to bottom on a fresh kernel.

One test per notebook, parametrized over the glob, so a new notebook is picked up without
touching this file. A notebook fails the test when any cell raises; its wall time is printed
(``pytest -s`` or ``-rA``) and must stay within the budget of the project (two minutes, or
``PRTS_NOTEBOOK_BUDGET`` seconds).

The kernel is a private kernelspec that runs *this* interpreter (``sys.executable``), with the
repository on ``PYTHONPATH`` and the repository root as working directory, so the notebooks
import the working tree's ``prts_verify`` whether or not an installed ``python3`` kernelspec
points at another Python.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

REPO = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((REPO / "notebooks").glob("*.ipynb"))
CELL_TIMEOUT = 180
BUDGET = float(os.environ.get("PRTS_NOTEBOOK_BUDGET", "120"))
KERNEL = "prts-verify-test"


@pytest.fixture(scope="session")
def kernel_name(tmp_path_factory: pytest.TempPathFactory) -> str:
    """Install a throw-away kernelspec for this interpreter and put it first on JUPYTER_PATH."""
    root = tmp_path_factory.mktemp("jupyter")
    spec_dir = root / "kernels" / KERNEL
    spec_dir.mkdir(parents=True)
    pythonpath = os.pathsep.join(p for p in (str(REPO), os.environ.get("PYTHONPATH", "")) if p)
    spec = {
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": f"prts_verify tests ({sys.executable})",
        "language": "python",
        # Headless: figures render with the inline backend, never a window.
        "env": {"PYTHONPATH": pythonpath, "MPLBACKEND": "module://matplotlib_inline.backend_inline"},
    }
    (spec_dir / "kernel.json").write_text(json.dumps(spec))
    old = os.environ.get("JUPYTER_PATH")
    os.environ["JUPYTER_PATH"] = os.pathsep.join(p for p in (str(root), old) if p)
    yield KERNEL
    if old is None:
        os.environ.pop("JUPYTER_PATH", None)
    else:
        os.environ["JUPYTER_PATH"] = old


def test_there_are_notebooks() -> None:
    assert NOTEBOOKS, "notebooks/ holds no .ipynb walkthroughs"


@pytest.mark.notebook
@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(path: Path, kernel_name: str) -> None:
    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(
        nb,
        kernel_name=kernel_name,
        timeout=CELL_TIMEOUT,
        allow_errors=False,
        resources={"metadata": {"path": str(REPO)}},
    )
    t0 = time.perf_counter()
    try:
        client.execute()
    except nbclient.exceptions.CellExecutionError as e:
        pytest.fail(f"{path.name}: a cell raised\n{e}", pytrace=False)
    elapsed = time.perf_counter() - t0
    print(f"{path.name}: {elapsed:.1f} s")
    assert elapsed < BUDGET, f"{path.name} took {elapsed:.0f} s, the budget is {BUDGET:.0f} s per notebook"
