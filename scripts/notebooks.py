#!/usr/bin/env python3
"""Build, normalize, check and time the walkthroughs in ``notebooks/``.

The committed ``notebooks/*.ipynb`` are the source of truth, stored *without outputs*
(``tests/test_notebook_policy.py`` enforces it): small diffs, no stale figures. This script
converts them to and from a plain-text "percent" form for review and editing, strips them
after an edit in Jupyter, and runs them with timings.

Commands (run from the repository root)::

    python scripts/notebooks.py strip [NB ...]          # clear outputs, counts, volatile metadata
    python scripts/notebooks.py check [NB ...]          # exit 1 unless every notebook is stripped
    python scripts/notebooks.py to-py NB.ipynb [OUT.py] # percent text (stdout without OUT)
    python scripts/notebooks.py from-py SRC.py OUT.ipynb
    python scripts/notebooks.py run [--keep DIR] [NB ...] # execute on a fresh kernel, print seconds

The percent form: a line ``# %%`` starts a code cell, ``# %% [markdown]`` a markdown cell
whose lines carry a leading ``# `` (so the file stays valid Python). ``to-py`` and ``from-py``
are inverse to each other on stripped notebooks.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import nbformat

REPO = Path(__file__).resolve().parents[1]
NB_DIR = REPO / "notebooks"
KERNELSPEC = {"display_name": "Python 3 (ipykernel)", "language": "python", "name": "python3"}
LANGUAGE_INFO = {"name": "python"}
MD, CODE = "# %% [markdown]", "# %%"


def _all(paths: list[str]) -> list[Path]:
    return [Path(p) for p in paths] if paths else sorted(NB_DIR.glob("*.ipynb"))


def normalize(nb: nbformat.NotebookNode) -> nbformat.NotebookNode:
    """Return ``nb`` without outputs, execution counts and volatile metadata; stable cell ids."""
    nb.metadata = nbformat.from_dict({"kernelspec": KERNELSPEC, "language_info": LANGUAGE_INFO})
    nb.nbformat, nb.nbformat_minor = 4, 5
    for k, cell in enumerate(nb.cells):
        cell.id = f"c{k:02d}"
        cell.metadata = nbformat.from_dict({})
        if cell.cell_type == "code":
            cell.outputs = []
            cell.execution_count = None
        cell.pop("attachments", None)
        cell.source = cell.source.strip("\n")
    return nb


def dumps(nb: nbformat.NotebookNode) -> str:
    """The canonical text of a notebook file (what ``strip`` writes)."""
    return json.dumps(nb, indent=1, sort_keys=True, ensure_ascii=False) + "\n"


def is_stripped(path: Path) -> list[str]:
    """Reasons why ``path`` is not in its committed (stripped, canonical) form; empty if it is."""
    text = path.read_text(encoding="utf-8")
    nb = nbformat.reads(text, as_version=4)
    problems = []
    for k, cell in enumerate(nb.cells):
        if cell.cell_type == "code" and cell.get("outputs"):
            problems.append(f"cell {k} has outputs")
        if cell.cell_type == "code" and cell.get("execution_count") is not None:
            problems.append(f"cell {k} has an execution count")
    if not problems and text != dumps(normalize(nbformat.reads(text, as_version=4))):
        problems.append("not in canonical form (metadata, cell ids or formatting)")
    return problems


def to_py(nb: nbformat.NotebookNode) -> str:
    chunks = []
    for cell in nb.cells:
        if cell.cell_type == "markdown":
            body = "\n".join(("# " + line) if line else "#" for line in cell.source.split("\n"))
            chunks.append(f"{MD}\n{body}")
        else:
            chunks.append(f"{CODE}\n{cell.source}")
    return "\n\n".join(chunks) + "\n"


def from_py(text: str) -> nbformat.NotebookNode:
    cells: list[tuple[str, list[str]]] = []
    for line in text.split("\n"):
        if line == MD:
            cells.append(("markdown", []))
        elif line == CODE:
            cells.append(("code", []))
        elif cells:
            cells[-1][1].append(line)
        elif line.strip():
            raise SystemExit(f"text before the first '{CODE}' marker: {line!r}")
    nb = nbformat.v4.new_notebook()
    for kind, lines in cells:
        if kind == "markdown":
            src = "\n".join(ln[2:] if ln.startswith("# ") else ln[1:] if ln.startswith("#") else ln for ln in lines)
            nb.cells.append(nbformat.v4.new_markdown_cell(src.strip("\n")))
        else:
            nb.cells.append(nbformat.v4.new_code_cell("\n".join(lines).strip("\n")))
    return normalize(nb)


@contextlib.contextmanager
def private_kernel(name: str = "prts-verify-nb"):
    """A throw-away kernelspec running *this* interpreter with the repository on PYTHONPATH.

    An installed ``python3`` kernelspec may start another Python (its ``argv[0]`` is often a
    bare ``python``); this one always runs ``sys.executable``, headless (inline figures).
    """
    with tempfile.TemporaryDirectory() as root:
        spec_dir = Path(root) / "kernels" / name
        spec_dir.mkdir(parents=True)
        pythonpath = os.pathsep.join(p for p in (str(REPO), os.environ.get("PYTHONPATH", "")) if p)
        spec = {
            "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
            "display_name": f"prts_verify ({sys.executable})",
            "language": "python",
            "env": {"PYTHONPATH": pythonpath, "MPLBACKEND": "module://matplotlib_inline.backend_inline"},
        }
        (spec_dir / "kernel.json").write_text(json.dumps(spec))
        old = os.environ.get("JUPYTER_PATH")
        os.environ["JUPYTER_PATH"] = os.pathsep.join(p for p in (root, old) if p)
        try:
            yield name
        finally:
            if old is None:
                os.environ.pop("JUPYTER_PATH", None)
            else:
                os.environ["JUPYTER_PATH"] = old


def run(path: Path, *, kernel_name: str, timeout: int = 180, keep: Path | None = None) -> float:
    """Execute ``path`` on a fresh kernel with the repository as working directory; seconds.

    ``keep``: also write the executed notebook (with outputs) there, e.g. to look at figures.
    """
    import nbclient

    nb = nbformat.read(path, as_version=4)
    t0 = time.perf_counter()
    nbclient.NotebookClient(
        nb, kernel_name=kernel_name, timeout=timeout, resources={"metadata": {"path": str(REPO)}}
    ).execute()
    secs = time.perf_counter() - t0
    if keep is not None:
        nbformat.write(nb, keep)
    return secs


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    for name in ("strip", "check", "run"):
        p = sub.add_parser(name)
        p.add_argument("notebooks", nargs="*")
    p = sub.add_parser("to-py")
    p.add_argument("notebook")
    p.add_argument("out", nargs="?")
    p = sub.add_parser("from-py")
    p.add_argument("source")
    p.add_argument("out")
    p = sub.choices["run"]
    p.add_argument("--kernel", help="an installed kernelspec (default: a private one for this Python)")
    p.add_argument("--keep", type=Path, help="directory for the executed copies (with outputs)")
    args = ap.parse_args(argv)

    if args.cmd == "strip":
        for path in _all(args.notebooks):
            path.write_text(dumps(normalize(nbformat.read(path, as_version=4))), encoding="utf-8")
        return 0
    if args.cmd == "check":
        bad = {p: r for p in _all(args.notebooks) if (r := is_stripped(p))}
        for p, reasons in bad.items():
            print(f"{p}: {'; '.join(reasons)} -- run: python scripts/notebooks.py strip {p}", file=sys.stderr)
        return 1 if bad else 0
    if args.cmd == "to-py":
        text = to_py(nbformat.read(args.notebook, as_version=4))
        if args.out:
            Path(args.out).write_text(text, encoding="utf-8")
        else:
            sys.stdout.write(text)
        return 0
    if args.cmd == "from-py":
        Path(args.out).write_text(dumps(from_py(Path(args.source).read_text(encoding="utf-8"))), encoding="utf-8")
        return 0
    total = 0.0
    if args.keep:
        args.keep.mkdir(parents=True, exist_ok=True)
    with contextlib.ExitStack() as stack:
        kernel = args.kernel or stack.enter_context(private_kernel())
        for path in _all(args.notebooks):
            secs = run(path, kernel_name=kernel, keep=args.keep / path.name if args.keep else None)
            total += secs
            print(f"{path.name:48s} {secs:6.1f} s", flush=True)
    print(f"{'total':48s} {total:6.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
