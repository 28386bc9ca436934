"""Hand-computed known answers of the vertex conditions, and why Prop. 2 needs per-vertex orthants."""

from __future__ import annotations

import itertools

import cvxpy as cp
import numpy as np

from prts_verify.dynamics.affine import AffineModel
from prts_verify.geometry import Polytope
from prts_verify.graph import EdgeClass
from prts_verify.reach.conditions import ControlSet
from prts_verify.reach.decide import classify_edge

SQUARE = Polytope.box([0, 0], [1, 1])
U1 = ControlSet.box([-1, -1], [1, 1])


def test_single_integrator_every_facet_certain():
    # xdot = u on the unit square, |u_k| <= 1: u = +-e_k exits through every facet.
    model = AffineModel(np.zeros((2, 2)), np.eye(2), np.zeros(2))
    for e in range(4):
        v = classify_edge(SQUARE, e, model, U1)
        assert v.edge_class is EdgeClass.CERTAIN, (e, v)
        assert v.certificate.verify(exact=True)
        assert v.margin > 0.99  # the exit row reaches |u| = 1 at every vertex


def test_strong_drift_absent_against_it_certain_with_it():
    # xdot = u + (-10, 0): no |u_1| <= 1 beats the drift towards -x1.
    model = AffineModel(np.zeros((2, 2)), np.eye(2), np.array([-10.0, 0.0]))
    against = classify_edge(SQUARE, 1, model, U1)  # facet 1 = +x1
    assert against.edge_class is EdgeClass.ABSENT
    assert against.certificate.verify(exact=True)
    with_drift = classify_edge(SQUARE, 0, model, U1)  # facet 0 = -x1
    assert with_drift.edge_class is EdgeClass.CERTAIN
    # sideways exits: the drift pushes through -x1 at the vertices of the -x1 facet
    assert classify_edge(SQUARE, 3, model, U1).edge_class is EdgeClass.ABSENT


def test_shared_orthant_reading_of_prop2_is_unsound():
    """Documented counterexample: xdot2 = (x2 - 1/2) + u2, xdot1 = u1, exit +x1.

    Vertex (0,0) needs u2 >= 1/2 (stay above x2 = 0), vertex (0,1) needs u2 <= -1/2: the edge
    exists (CERTAIN, verified), yet every sign orthant *shared by all vertices* is infeasible,
    so the single-orthant reading of Prop. 2 would declare it ABSENT
    (docs/specification.md#erratum-5)."""
    A = np.array([[0.0, 0.0], [0.0, 1.0]])
    model = AffineModel(A, np.eye(2), np.array([0.0, -0.5]))
    v = classify_edge(SQUARE, 1, model, U1)
    assert v.edge_class is EdgeClass.CERTAIN and v.certificate.verify(exact=True)
    U = v.certificate.controls
    assert U[0, 1] > 0 > U[1, 1]  # vertices (0,0), (0,1): opposite signs of u2

    V = SQUARE.vertices_float
    N = SQUARE.A_float
    feasible_shared = []
    for sigma in itertools.product((1, -1), repeat=2):
        u = cp.Variable((4, 2))
        s = cp.Variable()
        cons = [s <= 1, u <= 1, u >= -1]
        for j in range(4):
            xdot = A @ V[j] + u[j] + model.c
            cons += [N[1] @ xdot >= s]
            cons += [N[i] @ xdot <= 0 for i in SQUARE.W[j] if i != 1]
            cons += [sigma[k] * u[j, k] >= 0 for k in range(2)]
        prob = cp.Problem(cp.Maximize(s), cons)
        prob.solve(solver=cp.CLARABEL)
        feasible_shared.append(prob.status == cp.OPTIMAL and s.value > 1e-6)
    assert not any(feasible_shared)
