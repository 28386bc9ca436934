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
