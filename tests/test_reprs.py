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


def test_control_sets_missions_verdicts_and_specifications_read_plainly(paper):
    p, _S, U, gt = paper
    assert repr(U) == "ControlSet(box [-5, 5] x [-5, 5])"
    assert "<table>" in U._repr_html_() and "lower" in U._repr_html_()
    tri = ControlSet.from_polytope(__import__("prts_verify.geometry", fromlist=["Polytope"]).Polytope.from_vrep(
        [[0, 0], [1, 0], [0, 1]]))
    assert "3 vertices" in repr(tri) and tri._repr_html_().count("<tr>") == 3
    # exact coordinates shown as a reader writes them, not as Fraction(17, 2)
    r = repr(p.mission)
    assert r.startswith("MissionSpec(start=(8.5, -8.5), target=(-8.5, 8.5)") and "Fraction" not in r
    assert "None" not in r and "<table>" in p.mission._repr_html_()
    v = next(iter(gt.verdicts.values()))
    h = v._repr_html_()
    assert "<b>EdgeVerdict</b>" in h and v.edge_class.value in h and "reason" in h
    spec = builtin_problem("paper_reach_avoid").specification
    assert "obstacle" in repr(spec) and "automaton states" in repr(spec)
    hs = spec._repr_html_()
    assert "<b>Specification</b>" in hs and "accepting: q" in hs and "--[" in hs
    assert "q0 initial" in spec.automaton._repr_html_()
