"""Two planners on one problem, side by side: the graph before the fatal move, the trajectories.

- :func:`fatal_move` -- the iteration record of a log's first *planned* sink entry (the move
  from a cell that reaches the goal in the ground truth into one that does not).
- :func:`figure_planners` -- the predictive graph the trapped planner saw when it chose that
  move (left), then one trajectory panel per log.

Colours are those of :mod:`prts_verify.viz.figures`; the fatal move is drawn in orange.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from prts_verify.cells import cell_from_json
from prts_verify.planning.log import IterationRecord, MissionLog
from prts_verify.viz.figures import (
    COLORS,
    _axis_names,
    _trajectory,
    draw_edges,
    draw_partition,
    parse_snapshot,
)

__all__ = ["fatal_move", "figure_planners"]

_FATAL = "#ff7f0e"


def fatal_move(log: MissionLog) -> IterationRecord | None:
    """The iteration record whose planned move made the log's first planned sink entry.

    Parameters
    ----------
    log : MissionLog
        A mission log with a ground truth (``log.sink_entry_records`` is filled only then).

    Returns
    -------
    IterationRecord or None
        The record of the iteration that planned the move (its ``snapshot`` is the graph the
        planner chose it on: the graph changes only when a cell is identified, before the
        move), or ``None`` when no planned move entered a sink.
    """
    for rec in log.sink_entry_records:
        if not rec.get("planned"):
            continue
        for it in log.iterations:
            if it.index == rec["iteration"]:
                return it
    return None


def figure_planners(logs: Mapping[str, MissionLog], *, trapped: str | None = None, problem: Any = None):
    """The trapped planner's graph before its fatal move, then every log's trajectory.

    Parameters
    ----------
    logs : Mapping[str, MissionLog]
        Missions of one problem, start and target, keyed by a panel title (e.g. the planner).
    trapped : str, optional
        The key of the log whose fatal move is drawn; default: the first log that has one.
        Without any, the left panel is left out.
    problem : Problem, optional
        Defaults to the first log's saved copy.

    Returns
    -------
    matplotlib.figure.Figure
        ``1 + len(logs)`` panels (or ``len(logs)`` when no log has a fatal move).

    Notes
    -----
    The left panel shows the snapshot of the iteration that planned the move (certain edges
    blue, absent red, uncertain none), the path the planner returned (dashed), the cells
    visited up to then, and the move itself in orange. The trajectory panels mark every sink
    entry (planned or not) with an orange cross at the cell entered.
    """
    first = next(iter(logs.values()))
    problem = problem or first.problem()
    part = problem.partition
    names = _axis_names(problem)
    start_cell, target_cell = part.locate(first.start), part.locate(first.target)
    if trapped is None:
        trapped = next((k for k, lg in logs.items() if fatal_move(lg) is not None), None)
    fatal = fatal_move(logs[trapped]) if trapped is not None else None
    n = len(logs) + (fatal is not None)
    fig, axes = plt.subplots(1, n, figsize=(3.9 * n, 4.4), constrained_layout=True, squeeze=False)
    axes = list(axes[0])
    if fatal is not None:
        ax = axes.pop(0)
        draw_partition(ax, part, start_cell=start_cell, target_cell=target_cell, axis_names=names)
        snap = parse_snapshot(fatal.snapshot)
        n_c = draw_edges(ax, part, [e for e, c in snap.items() if c == "CERTAIN"], color=COLORS["certain"])
        n_a = draw_edges(ax, part, [e for e, c in snap.items() if c == "ABSENT"], color=COLORS["absent"])
        if fatal.path:
            P = np.array([part.center_float(c) for c in fatal.path])
            ax.plot(*P.T, "--", color=COLORS["path"], lw=1.2, zorder=3)
        k = logs[trapped].iterations.index(fatal)
        seen = np.array([part.center_float(r.cell) for r in logs[trapped].iterations[: k + 1]])
        ax.plot(*seen.T, "o", color="k", ms=3, zorder=4)
        # centre to centre and on top: a facet arrow would hide under the certain edge it is
        a, b = part.center_float(fatal.cell), part.center_float(fatal.next_cell)
        ax.annotate("", xy=b, xytext=a, zorder=6, arrowprops={"arrowstyle": "-|>", "color": _FATAL, "lw": 2.2})
        ax.set_title(f"{trapped}: graph at iteration {fatal.index},\nbefore the move {fatal.cell} -> {fatal.next_cell}",
                     fontsize=9)
        ax.legend(
            handles=[
                Line2D([], [], color=COLORS["certain"], marker=">", lw=1, label=f"certain ({n_c})"),
                Line2D([], [], color=COLORS["absent"], marker=">", lw=1, label=f"absent ({n_a})"),
                Patch(facecolor="white", edgecolor="#9a9a9a", label="uncertain: no arrow"),
                Line2D([], [], color=COLORS["path"], ls="--", label="planned path"),
                Line2D([], [], color=_FATAL, marker=">", lw=2, label="the fatal move"),
            ],
            loc="upper center", bbox_to_anchor=(0.5, -0.15), ncol=2, fontsize=7, frameon=False,
        )
    for ax, (title, lg) in zip(axes, logs.items()):
        draw_partition(ax, part, start_cell=start_cell, target_cell=target_cell, axis_names=names)
        _trajectory(ax, lg)
        for rec in lg.sink_entry_records:
            ax.plot(*part.center_float(cell_from_json(rec["to"])), "x", color=_FATAL, ms=9, mew=2, zorder=5)
        sinks = "" if lg.sink_entries is None else f", {lg.sink_entries} sink entr{'y' if lg.sink_entries == 1 else 'ies'}"
        ax.set_title(f"{title}: {lg.status}\n{len(lg.cells)} cells{sinks}", fontsize=9)
    return fig
