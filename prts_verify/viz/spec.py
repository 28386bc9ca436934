"""Figures of specification missions: the labelled cells and the trajectory with its automaton state.

Labels the formula must avoid (those under a ``G !`` in the formula) are hatched, the others
filled in colour; a legend names every label. The trajectory is coloured by the automaton
state of the trace at each sample (the state after the cell the sample lies in was entered).
"""

from __future__ import annotations

import re
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.collections import PolyCollection
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from prts_verify.planning.log import MissionLog
from prts_verify.viz.figures import _polygons

__all__ = ["avoided_labels", "draw_labels", "figure_spec"]

_COLOURS = ["tab:blue", "tab:orange", "tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan"]


def avoided_labels(formula: str) -> set[str]:
    """Labels the formula keeps the trace out of (``G !name``), drawn hatched."""
    return set(re.findall(r"G\s*\(?\s*!\s*\(?\s*([a-z][a-z0-9_]*)", formula))


def draw_labels(ax, spec, partition) -> list[Any]:
    """Draw every labelled cell (avoided labels hatched, goals coloured); return the legend handles.

    Parameters
    ----------
    ax : matplotlib Axes
        Where to draw.
    spec : Specification
        The labelling of the cells.
    partition : Partition
        The cells.
    """
    cells, polys = _polygons(partition)
    poly_of = dict(zip(cells, polys))
    avoid = avoided_labels(spec.formula)
    handles: list[Any] = []
    for k, (name, cs) in enumerate(sorted(spec.labelling.cells.items())):
        P = [poly_of[c] for c in sorted(cs, key=str)]
        if name in avoid:
            coll = PolyCollection(P, facecolors="none", edgecolors="black", hatch="///", linewidths=0.6, zorder=1)
            handles.append(Patch(facecolor="none", edgecolor="black", hatch="///", label=f"{name} (avoided)"))
        else:
            colour = "tab:green" if name == "target" else _COLOURS[k % len(_COLOURS)]
            coll = PolyCollection(P, facecolors=colour, alpha=0.45, edgecolors=colour, linewidths=0.6, zorder=1)
            handles.append(Patch(facecolor=colour, alpha=0.45, label=name))
        ax.add_collection(coll)
    outline = PolyCollection(polys, facecolors="none", edgecolors="0.8", linewidths=0.3, zorder=0)
    ax.add_collection(outline)
    V = np.vstack(polys)
    ax.set_xlim(V[:, 0].min(), V[:, 0].max())
    ax.set_ylim(V[:, 1].min(), V[:, 1].max())
    ax.set_aspect("equal")
    return handles


def figure_spec(log: MissionLog, problem: Any = None):
    """Labelled cells, the trajectory coloured by automaton state, and that state over time.

    Parameters
    ----------
    log : MissionLog
    problem : Problem, optional
        Default: reparsed from the log's copy of the problem file (it must have labels).
    """
    problem = problem if problem is not None else log.problem()
    spec = problem.specification
    part = problem.partition
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 5), gridspec_kw={"width_ratios": [1.3, 1]})
    handles = draw_labels(ax, spec, part) if spec is not None else []
    # the legend of each automaton state: accepting, how many cells still to enter, or none left
    if spec is not None:
        from prts_verify.specs import SpecGoal

        state_text = SpecGoal(spec, part.cells).state_text
    else:
        def state_text(q: int) -> str:
            return f"q{q}"
    qs_by_cell = spec.automaton.run(spec.labelling.trace(log.cells))[1:] if spec is not None else [0] * len(log.cells)
    # Sample k is in the cell entered last before it: locate each sample, walk the trace along.
    x = np.asarray(log.x)
    q_of_sample = np.zeros(len(x), dtype=int)
    j = 0
    lo, hi = part.domain.box_float
    cells = list(log.cells)
    for k, xk in enumerate(x):
        c = part.locate(np.clip(xk, lo, hi))
        if c != cells[j]:
            # the next visit of this cell along the trace: a cell crossed between two recorded
            # samples has none of its own, and waiting for it left the plot behind for good
            nxt = next((i for i in range(j + 1, len(cells)) if cells[i] == c), None)
            if nxt is not None:
                j = nxt
        q_of_sample[k] = qs_by_cell[j]
    states = sorted(set(q_of_sample.tolist()))
    cmap = plt.get_cmap("viridis", max(len(states), 2))
    for i, q in enumerate(states):
        m = q_of_sample == q
        ax.plot(np.where(m, x[:, 0], np.nan), np.where(m, x[:, 1], np.nan), color=cmap(i), lw=1.6, zorder=3)
        handles.append(Line2D([], [], color=cmap(i), lw=1.6, label=f"trajectory in {state_text(q)}"))
    ax.plot(*log.start[:2], "o", color="gold", mec="k", zorder=4)
    ax.plot(*log.target[:2], "*", color="red", ms=12, mec="k", zorder=4)
    ax.set_title(f"{problem.name}: {spec.formula if spec else 'F target'}\nstatus {log.status}, "
                 f"{log.safety_violations} safety violations")
    ax.legend(handles=handles, loc="lower right", fontsize=7, framealpha=0.9)
    t = np.asarray(log.t)
    ax2.step(t, q_of_sample, where="post", color="k")
    ax2.set_yticks(states, [state_text(q) for q in states])
    ax2.set_xlabel("simulated time (s)")
    ax2.set_title("automaton state of the trace")
    fig.tight_layout()
    return fig
