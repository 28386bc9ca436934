"""The text and JSON of ``prts-verify spec FILE``: labelled cells, the automaton, a structural run."""

from __future__ import annotations

from typing import Any

from prts_verify.cells import cell_from_json, cell_to_json
from prts_verify.specs.labels import Specification
from prts_verify.specs.product import accepting_run

__all__ = ["spec_report", "format_spec_report"]


def spec_report(spec: Specification, partition: Any, start: Any = None) -> dict[str, Any]:
    """What ``prts-verify spec`` prints, as plain data.

    Parameters
    ----------
    spec : Specification
    partition : Partition
        Its candidate edges are the cell graph of the structural check (every facet crossing
        allowed: whether *some* dynamics could meet the formula from the start cell).
    start : cell id, optional
        The mission's start cell.
    """
    A = spec.automaton
    out: dict[str, Any] = {
        "formula": spec.formula,
        "explicit": spec.explicit,
        "normalized": A.formula,
        "labels": {name: sorted(cell_to_json(c) for c in cells) for name, cells in sorted(spec.labelling.cells.items())},
        "automaton": {
            "atoms": list(A.atoms),
            "states": A.num_states,
            "initial": A.initial,
            "accepting": sorted(A.accepting),
            "transitions": A.transitions_text(),
        },
        "ends_in_target": spec.ends_in_target,
    }
    if start is not None:
        run = accepting_run(spec, start, partition.candidate_edges())
        out["start_cell"] = cell_to_json(start)
        out["structural_run"] = None if run is None else {
            "cells": [cell_to_json(c) for c in run.cells], "states": list(run.states), "moves": len(run.cells) - 1}
    return out


def format_spec_report(rep: dict[str, Any]) -> str:
    """Readable lines of :func:`spec_report`.

    Parameters
    ----------
    rep : dict
        A report of :func:`spec_report`.
    """
    a = rep["automaton"]
    lines = [f"formula   {rep['formula']}" + ("" if rep["explicit"] else "   (default: no [specification])"),
             f"  as read {rep['normalized']}", "labels"]
    for name, cells in rep["labels"].items():
        shown = ", ".join(str(cell_from_json(c)) for c in cells[:12])
        more = f", ... ({len(cells)} cells)" if len(cells) > 12 else f"  ({len(cells)} cell{'s' if len(cells) != 1 else ''})"
        lines.append(f"  {name:<12} {shown}{more}")
    lines.append(f"automaton {a['states']} states over {{{', '.join(a['atoms'])}}}, initial q{a['initial']}, "
                 f"accepting {{{', '.join(f'q{q}' for q in a['accepting'])}}}")
    lines += [f"  {t}" for t in a["transitions"]]
    if "structural_run" in rep:
        run = rep["structural_run"]
        start = cell_from_json(rep["start_cell"])
        if run is None:
            lines.append(f"no accepting run from the start cell {start} even with every facet crossing allowed")
        else:
            lines.append(f"shortest accepting run from {start} with every facet crossing allowed: {run['moves']} moves "
                         f"(automaton states {' '.join(f'q{q}' for q in dict.fromkeys(run['states']))})")
    return "\n".join(lines)
