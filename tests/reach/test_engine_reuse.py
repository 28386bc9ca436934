"""Own-model ABSENT side with the narrowed LP reused (eps_B = delta = rho = 0): the same classes
and CERTAIN verdicts as with the expanded primal LP solved, and every ABSENT certificate verifies
exactly -- also where the reused proposal fails and the old path takes over (large tightening,
a non-box P_u)."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from prts_verify.dynamics.affine import AffineModel
from prts_verify.dynamics.system import ControlAffineSystem
from prts_verify.geometry import Polytope
from prts_verify.graph import EdgeClass
from prts_verify.partition import GridPartition
from prts_verify.reach import absent, engine
from prts_verify.reach.conditions import ControlSet, edge_problem
from prts_verify.reach.decide import ground_truth

U = ControlSet.box([-2, -1], [3, 1])
UH = ControlSet(Polytope.from_vrep([[-2, -1], [3, -1], [3, 1], [-2, 1]]))


def _problems(rng, count, P_u):
    probs = []
    for _ in range(count):
        lo = rng.uniform(-3, 3, 2).round(2)
        cell = Polytope.box([str(round(lo[0], 2)), str(round(lo[1], 2))],
                            [str(round(lo[0] + 1, 2)), str(round(lo[1] + 1.5, 2))])
        model = AffineModel(rng.normal(0, 0.5, (2, 2)), rng.normal(0, 1, (2, 2)) + np.eye(2), rng.normal(0, 2, 2))
        probs.append(edge_problem(cell, int(rng.integers(4)), model, P_u))
    return probs


def _decide(monkeypatch, reuse, probs, **kw):
    monkeypatch.setattr(engine, "_REUSE_NARROWED", reuse)
    calls = []
    orig = absent._refute_reused

    def spy(*a, **k):
        calls.append(a[0].Q)
        return orig(*a, **k)

    monkeypatch.setattr(absent, "_refute_reused", spy)
    return engine.decide(probs, **kw), calls


def _same(a, b):
    for x, y in zip(a, b, strict=True):
        assert x.edge_class is y.edge_class
        if x.edge_class is EdgeClass.CERTAIN:
            assert x.margin == y.margin and x.slack_lower == y.slack_lower and x.reason == y.reason
            assert np.array_equal(x.certificate.controls, y.certificate.controls)
        if y.edge_class is EdgeClass.ABSENT:
            assert y.margin <= 0
            assert y.certificate.verify(exact=True)


@pytest.mark.parametrize("P_u", [U, UH], ids=["box", "hrep"])
@pytest.mark.parametrize("tighten", [1e-7, 3e-2])
def test_reuse_keeps_classes_and_certificates(monkeypatch, P_u, tighten):
    probs = _problems(np.random.default_rng(11), 60, P_u)
    old, c0 = _decide(monkeypatch, False, probs, tighten=tighten)
    assert not c0
    new, c1 = _decide(monkeypatch, True, probs, tighten=tighten)
    assert c1  # the reuse path ran
    assert sum(d.edge_class is EdgeClass.ABSENT for d in new) > 5
    _same(old, new)


def test_reuse_on_paper_ground_truth(monkeypatch):
    x1, x2, u1, u2 = sp.symbols("x1 x2 u1 u2")
    system = ControlAffineSystem(
        [x1, x2], [u1, u2],
        [-0.5 * sp.sin(0.1 * x1 - 0.2 * x2) - 4.5, -0.2 * sp.sin(0.3 * x1 - 0.1 * x2) - 4.5],
        [[1 + 0.02 * x1, 0.02 * x2], [-0.02 * x1, 1 - 0.02 * x2]],
    )
    G = GridPartition([-10, -10], [10, 10], [10, 10])
    Ub = ControlSet.box([-5, -5], [5, 5])
    monkeypatch.setattr(engine, "_REUSE_NARROWED", False)
    old = ground_truth(G, system, Ub).verdicts
    monkeypatch.setattr(engine, "_REUSE_NARROWED", True)
    new = ground_truth(G, system, Ub).verdicts
    assert old.keys() == new.keys()
    _same([old[k] for k in old], [new[k] for k in old])
