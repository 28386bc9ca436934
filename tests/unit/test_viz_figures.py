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
