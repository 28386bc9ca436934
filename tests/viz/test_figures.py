"""Figures speak the problem's language: state names on the axes, one colour per role."""

from __future__ import annotations

import types

import matplotlib.colors as mcolors
import matplotlib.pyplot as plt
import sympy as sp

from prts_verify.partition import GridPartition
from prts_verify.viz.figures import COLORS, _axis_names, draw_partition


def _names(*names):
    return types.SimpleNamespace(state_symbols=[sp.Symbol(n) for n in names])


def test_axis_names_follow_the_problem():
    assert _axis_names(_names("x1", "x2")) == ("$x_{1}$", "$x_{2}$")
    assert _axis_names(_names("theta", "omega")) == ("$\\theta$", "$\\omega$")
    assert _axis_names(_names("pos", "vel")) == ("pos", "vel")
    fig, ax = plt.subplots()
    draw_partition(ax, GridPartition([0, 0], [1, 1], [2, 2]), axis_names=_axis_names(_names("th", "om")))
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("th", "om")
    plt.close(fig)


def test_start_and_target_cells_share_the_hue_of_their_markers():
    def hue(c):
        import colorsys

        return colorsys.rgb_to_hsv(*mcolors.to_rgb(c))[0]

    for role in ("start", "target"):
        assert abs(hue(COLORS[role]) - hue(COLORS[f"{role}_marker"])) < 0.03, role


def _record(index, cell, nxt, path):
    from prts_verify.planning.log import IterationRecord

    return IterationRecord(index, cell, path, nxt, nxt, "CERTAIN", True, 1.0, "exited", {}, {}, {})


def test_fatal_move_is_the_planned_sink_entry_and_the_figure_draws_it():
    from prts_verify.planning.log import MissionLog
    from prts_verify.viz.compare import fatal_move, figure_planners

    grid = GridPartition([0, 0], [3, 1], [3, 1])
    problem = types.SimpleNamespace(partition=grid)
    base = dict(problem_name="t", problem_toml="", env="ode", config={}, start=[2.5, 0.5], target=[0.5, 0.5])
    trapped = MissionLog(**base, cells=[(2, 0), (1, 0)], sink_entries=2,
                         iterations=[_record(0, (2, 0), (1, 0), [(2, 0), (1, 0), (0, 0)]), _record(1, (1, 0), (0, 0), None)],
                         # an unplanned entry first: the fatal move is the first *planned* one
                         sink_entry_records=[{"from": [2, 0], "to": [1, 0], "planned": False, "iteration": 0},
                                             {"from": [2, 0], "to": [1, 0], "planned": True, "iteration": 1}])
    fine = MissionLog(**base, cells=[(2, 0)], sink_entries=0)
    assert fatal_move(trapped) is trapped.iterations[1] and fatal_move(fine) is None
    fig = figure_planners({"paper": trapped, "cautious": fine}, problem=problem)
    assert len(fig.axes) == 3 and "iteration 1" in fig.axes[0].get_title()
    plt.close(fig)
    fig = figure_planners({"cautious": fine}, problem=problem)
    assert len(fig.axes) == 1
    plt.close(fig)
