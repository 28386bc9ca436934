"""Prop. 1-2 for one edge (``predict_edge``) and the one problem it shares with the SOCP form
(``prediction_problem``): the per-edge path agrees with the batch, bad bounds give typed errors."""

from __future__ import annotations

import types

import numpy as np
import pytest

from prts_verify.bounds import difference_bound
from prts_verify.errors import DimensionError, NonFiniteError
from prts_verify.problems import builtin_problem
from prts_verify.reach import ControlSet, ground_truth, predict_edge, predict_edge_socp, predict_edges
from prts_verify.reach.predict import prediction_problem


@pytest.fixture(scope="module")
def paper():
    p = builtin_problem("paper")
    G, U = p.partition, ControlSet.from_polytope(p.P_u)
    return p, G, U, ground_truth(G, p.system(), U)


def _bound(p, G, m, s):
    return difference_bound(m.x_e, G.center_float(s), m.A, p.L_df, p.L_g, bounds="tight")


def test_predict_edge_agrees_with_the_batch(paper):
    p, G, U, gt = paper
    pairs = [(r, s) for r in G.cells for _i, s in sorted(G.neighbors(r).items())][::37]
    batch = predict_edges(G, pairs, gt.models, U, L_df=p.L_df, L_g=p.L_g, bounds="tight")
    seen = set()
    for r, s in pairs:
        m = gt.models[r]
        bd = _bound(p, G, m, s)
        for i, t in sorted(G.neighbors(s).items()):
            v = predict_edge(G.cell(s), i, m, bd, U)
            assert v.edge_class is batch[(r, s, t)].edge_class, (r, s, t)
            assert v.facet == i and v.source is None and (v.certificate is None) == (v.edge_class.name == "UNCERTAIN")
            seen.add(v.edge_class)
    assert len(seen) == 3  # the sample exercises all three classes


def test_prediction_problem_carries_the_bound(paper):
    p, G, U, gt = paper
    r = next(iter(G.cells))
    s = G.neighbors(r)[min(G.neighbors(r))]
    m = gt.models[r]
    bd = _bound(p, G, m, s)
    prob = prediction_problem(G.cell(s), 0, m, bd, U, rho=0.5)
    assert prob.eps_B == float(bd.eps_B) and prob.rho == 0.5 and prob.exit_facet == 0
    # delta covers the bound at the vertices (plus the reference model's enclosure radius)
    assert np.all(prob.delta >= bd.delta(prob.cell.vertices_float))


@pytest.mark.parametrize("predict", [predict_edge, predict_edge_socp])
def test_bad_bounds_raise_the_same_typed_errors(paper, predict):
    _p, G, U, gt = paper
    r = next(iter(G.cells))
    s = G.neighbors(r)[min(G.neighbors(r))]
    cell, m = G.cell(s), gt.models[r]
    with pytest.raises(DimensionError, match="eps_B and delta"):
        predict(cell, 0, m, object(), U)
    with pytest.raises(DimensionError, match="delta"):
        predict(cell, 0, m, types.SimpleNamespace(eps_B=0.1, delta=lambda V: np.zeros(3)), U)
    with pytest.raises(NonFiniteError, match="eps_B"):
        predict(cell, 0, m, types.SimpleNamespace(eps_B=-1.0, delta=lambda V: np.zeros(4)), U)
