"""Readable objects in Jupyter: short reprs and HTML views of the main results."""

from __future__ import annotations

import pytest

from prts_verify.problems import builtin_problem
from prts_verify.reach import ControlSet, ground_truth, predict_all


@pytest.fixture(scope="module")
def paper():
    p = builtin_problem("paper")
    S = p.system()
    U = ControlSet.from_polytope(p.P_u)
    gt = ground_truth(p.partition, S, U, name="paper")
    return p, S, U, gt


def test_ground_truth_repr_is_short_and_html_has_the_counts(paper):
    _p, _S, _U, gt = paper
    r = repr(gt)
    assert len(r) < 200 and "1041 exist" in r and "479 absent" in r
    html = gt._repr_html_()
    assert "<table>" in html and "1041" in html and "479" in html


def test_prediction_report_and_system_views(paper):
    p, S, U, gt = paper
    rep = predict_all(p.partition, S, U, float(p.L_df), float(p.L_g), bounds="tight", truth=gt)
    assert "823 certain" in repr(rep) and len(repr(rep)) < 300
    assert "<table>" in rep._repr_html_() and "75.7%" in rep._repr_html_()
    html = S._repr_html_()
    assert "ControlAffineSystem" in html and "\\sin" in html


def test_mission_result_html_is_a_small_table_of_the_ending_and_the_counts():
    from prts_verify.graph import PredictiveGraph
    from prts_verify.planning.algorithm1 import MissionResult, MissionStatus
    from prts_verify.planning.log import MissionLog

    log = MissionLog("corridor", "", "ode", {}, [0.0, 0.0], [1.0, 1.0], status="no_path", cells=[(3, 0), (3, 1), (3, 0)],
                     unintended_transitions=2, sink_entries=1, final_distance=4.25, sim_time=7.04, wall_time=0.61,
                     planner="paper", ending={"status": "no_path", "reason": "no path: goal < unreachable"})
    res = MissionResult(MissionStatus.NO_PATH, log, PredictiveGraph([], {(3, 0): (0.0, 0.0)}, cell_width=1.0))
    html = res._repr_html_()
    assert html.count("<tr>") == 11 and "<table>" in html
    for text in ("no_path", "goal &lt; unreachable", "3 (2 distinct)", "<td style='text-align:left'>2</td>",
                 "4.25", "7.0 s", "0.6 s", "paper"):
        assert text in html, text
    log.sink_entries = None  # a world without a ground truth
    assert "not known" in res._repr_html_()
