"""One canonical battery for the reach layer: problems x backends x paths x formulations.

Every combination must agree with the reference (enumeration backend, batched path, orthant
formulation): never CERTAIN where the reference says ABSENT or the other way round, the same
class on (almost) every edge -- an LP solver may answer "inaccurate" and leave an edge UNCERTAIN,
never decide it differently -- and every certificate must re-verify exactly.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import sympy as sp

from prts_verify.dynamics.random_systems import random_system
from prts_verify.dynamics.system import ControlAffineSystem
from prts_verify.geometry import Polytope
from prts_verify.graph import EdgeClass
from prts_verify.partition import GridPartition
from prts_verify.reach import ControlSet, decide, edge_problem, ground_truth, predict_edges

x1, x2, u1, u2 = sp.symbols("x1 x2 u1 u2")


def _paper():
    S = ControlAffineSystem(
        [x1, x2], [u1, u2],
        [-sp.Rational(1, 2) * sp.sin(x1 / 10 - x2 / 5) - sp.Rational(9, 2),
         -sp.Rational(1, 5) * sp.sin(3 * x1 / 10 - x2 / 10) - sp.Rational(9, 2)],
        [[1 + x1 / 50, x2 / 50], [-x1 / 50, 1 - x2 / 50]])
    return S, GridPartition([-10, -10], [10, 10], [6, 6]), ControlSet.box([-5, -5], [5, 5]), 0.03, 0.03


def _tie():
    u = sp.Symbol("u")
    S = ControlAffineSystem([x1, x2], [u], [-x1 / 10 + x2 / 10 - sp.Rational(6, 10), sp.Integer(0)], [[0], [1]])
    return S, GridPartition([1, 8], [5, 12], [4, 4]), ControlSet.box([-1], [1]), 0.0, 0.0


def _random3d():
    S, L_df, L_g = random_system(np.random.default_rng(7), 3, 2)
    return S, GridPartition([-2, -2, -2], [2, 2, 2], [3, 3, 3]), ControlSet.box([-3, -3], [3, 3]), L_df, L_g


def _polytope_u():
    S, L_df, L_g = random_system(np.random.default_rng(11), 2, 2)
    hexagon = Polytope.from_vrep([[2, 0], [1, 2], [-1, 2], [-2, 0], [-1, -2], [1, -2]])
    return S, GridPartition([-3, -3], [3, 3], [4, 4]), ControlSet.from_polytope(hexagon), L_df, L_g


PROBLEMS = {"paper6x6": _paper, "exact_tie": _tie, "random3d": _random3d, "hexagon_P_u": _polytope_u}


@pytest.fixture(scope="module", params=sorted(PROBLEMS))
def setting(request):
    S, G, U, L_df, L_g = PROBLEMS[request.param]()
    gt = ground_truth(G, S, U)
    pairs = [(r, s) for r in G.cells[:4] for _i, s in sorted(G.neighbors(r).items())]
    ref_pred = predict_edges(G, pairs, gt.models, U, L_df=L_df, L_g=L_g, bounds="tight")
    return request.param, S, G, U, L_df, L_g, gt, pairs, ref_pred


def _compare(ref: dict, got: dict, name: str, min_agree: float = 0.97) -> None:
    assert set(ref) == set(got)
    contra = [k for k in ref if {ref[k].edge_class, got[k].edge_class} == {EdgeClass.CERTAIN, EdgeClass.ABSENT}]
    assert not contra, f"{name}: contradictory classes on {contra[:5]}"
    same = sum(ref[k].edge_class is got[k].edge_class for k in ref)
    assert same >= min_agree * len(ref), f"{name}: only {same} of {len(ref)} classes agree"
    for v in itertools.islice((v for v in got.values() if v.certificate is not None), 40):
        assert v.certificate.verify(exact=True), f"{name}: a certificate does not verify"


@pytest.mark.parametrize("backend", ["enumeration", "clarabel"])
def test_ground_truth_batched_vs_per_problem(setting, backend):
    name, S, G, U, *_rest, gt, _pairs, _pred = setting
    batched = ground_truth(G, S, U, backend=backend)
    _compare(gt.verdicts, batched.verdicts, f"{name}/{backend}/batched")
    # the per-problem path: one EdgeProblem per edge through decide (flattened rows)
    todo = list(G.candidate_edges())
    probs = [edge_problem(G.cell(s), i, gt.models[s], U) for s, _t, i in todo]
    decs = decide(probs, backend=backend)
    for (s, t, _i), d in zip(todo, decs):
        ref = gt.verdicts[(s, t)].edge_class
        assert {ref, d.edge_class} != {EdgeClass.CERTAIN, EdgeClass.ABSENT}, (name, backend, s, t)
        if backend == "enumeration":
            assert d.edge_class is ref, (name, s, t)


@pytest.mark.parametrize(("backend", "formulation"), [("enumeration", "orthant"), ("enumeration", "t"),
                                                      ("clarabel", "orthant"), ("clarabel", "t")])
def test_propositions_across_backends_and_formulations(setting, backend, formulation):
    name, _S, G, U, L_df, L_g, gt, pairs, ref = setting
    got = predict_edges(G, pairs, gt.models, U, L_df=L_df, L_g=L_g, bounds="tight", backend=backend,
                        formulation=formulation)
    _compare(ref, got, f"{name}/{backend}/{formulation}", min_agree=0.95 if backend == "clarabel" else 1.0)
