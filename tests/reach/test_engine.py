"""Unit tests of the reach engine: backends, certificates, fault injection, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from prts_verify.dynamics.affine import AffineModel
from prts_verify.errors import (
    CertificateError,
    DimensionError,
    EmptyPolytopeError,
    OptionError,
    PartitionError,
    UnboundedError,
)
from prts_verify.geometry import Polytope
from prts_verify.graph import EdgeClass
from prts_verify.partition import GridPartition
from prts_verify.reach.certificates import Certificate, CertificateKind
from prts_verify.reach.conditions import ControlSet, edge_problem
from prts_verify.reach.decide import classify_edge, classify_edges
from prts_verify.reach.engine import decide
from prts_verify.reach.feedback import synthesize_feedback
from prts_verify.reach.lp import (
    ClarabelBackend,
    EnumerationBackend,
    LPBatch,
    LPResult,
    LPStatus,
)
from prts_verify.reach.timing import time_bound

U = ControlSet.box([-2, -1], [3, 1])


def _random_problems(rng, count, eps=0.0):
    probs = []
    for _ in range(count):
        lo = rng.uniform(-3, 3, 2).round(2)
        P = Polytope.from_float_vrep if False else None  # noqa: F841 (boxes are enough here)
        cell = Polytope.box([float(lo[0]).__round__(2).__str__(), str(round(lo[1], 2))],
                            [str(round(lo[0] + 1, 2)), str(round(lo[1] + 1.5, 2))])
        model = AffineModel(rng.normal(0, 0.5, (2, 2)), rng.normal(0, 1, (2, 2)) + np.eye(2), rng.normal(0, 2, 2))
        delta = rng.uniform(0, 0.3, 4) if eps else None
        probs.append(edge_problem(cell, int(rng.integers(4)), model, U, eps_B=eps, delta=delta))
    return probs


def test_enumeration_matches_clarabel_on_random_lps():
    rng = np.random.default_rng(0)
    L, R, p = 40, 7, 2
    G = rng.normal(size=(L, R, p))
    G[:, :4] = np.array([[1, 0], [-1, 0], [0, 1], [0, -1]])  # a box keeps every LP bounded
    h = np.concatenate([np.full((L, 4), 2.0), rng.normal(0, 1, (L, R - 4))], axis=1)
    c = rng.normal(size=(L, p))
    a = EnumerationBackend().solve(LPBatch(c, G, h))
    b = ClarabelBackend().solve(LPBatch(c, G, h))
    both = (a.status == LPStatus.OPTIMAL) & (b.status == LPStatus.OPTIMAL)
    assert both.sum() > 10
    assert np.allclose(a.value[both], b.value[both], atol=1e-6)
    # infeasible ones agree too
    assert np.array_equal(a.status == LPStatus.INFEASIBLE, b.status == LPStatus.INFEASIBLE)


def test_backends_decide_alike():
    rng = np.random.default_rng(1)
    probs = _random_problems(rng, 12)
    fast = [d.edge_class for d in decide(probs)]
    slow = [d.edge_class for d in decide(probs, backend="cvxpy")]
    assert fast == slow
    assert len(set(fast)) > 1  # both classes occur: the comparison can fail


def test_t_form_equals_orthant_union():
    rng = np.random.default_rng(2)
    probs = _random_problems(rng, 30, eps=0.05)
    a = decide(probs, formulation="orthant")
    b = decide(probs, formulation="t")
    for x, y in zip(a, b):
        assert x.edge_class is y.edge_class
        assert np.allclose(x.vertex_margins, y.vertex_margins, atol=1e-6)


def test_certificates_reverify_and_tampering_fails():
    rng = np.random.default_rng(3)
    decs = decide(_random_problems(rng, 20, eps=0.02))
    kinds = set()
    for d in decs:
        if d.certificate is None:
            continue
        kinds.add(d.edge_class)
        c = d.certificate
        assert c.verify(exact=True) and c.verify(exact=False)
        if c.kind is CertificateKind.VERTEX_CONTROLS:
            bad = np.array(c.controls)
            bad[0] = -bad[0] * 3.0  # reverse and leave P_u
            t = Certificate(c.kind, c.problem, controls=bad)
        else:
            t = Certificate(c.kind, c.problem, vertex=c.vertex, pieces=tuple((s, -np.asarray(y) - 1) for s, y in c.pieces))
        assert not t.verify(exact=True) and not t.verify(exact=False)
    assert kinds == {EdgeClass.CERTAIN, EdgeClass.ABSENT}


class _Faulty:
    name = "faulty"

    def __init__(self, mode, rng):
        self.mode, self.rng = mode, rng
        self.inner = EnumerationBackend()

    def solve(self, batch):
        res = self.inner.solve(batch)
        L = batch.L
        if self.mode in (LPStatus.INACCURATE, LPStatus.ERROR):
            st = np.full(L, int(self.mode), dtype=np.int8)
            return LPResult(st, res.x, res.value)
        x = res.x + self.rng.normal(0, 1.0, res.x.shape)  # wrong answers claimed optimal
        return LPResult(np.zeros(L, dtype=np.int8), x, np.einsum("lp,lp->l", batch.c, x))


@pytest.mark.parametrize("mode", [LPStatus.INACCURATE, LPStatus.ERROR, "wrong"])
def test_fault_injection_only_uncertain_or_true(mode):
    rng = np.random.default_rng(4)
    probs = _random_problems(rng, 15, eps=0.02)
    truth = [d.edge_class for d in decide(probs)]
    got = decide(probs, backend=_Faulty(mode, rng))
    for d, t in zip(got, truth):
        if mode != "wrong":
            assert d.edge_class is EdgeClass.UNCERTAIN
        else:
            assert d.edge_class in (EdgeClass.UNCERTAIN, t)
            if d.certificate is not None:
                assert d.certificate.verify(exact=True)


def test_feedback_and_time_bound():
    model = AffineModel(np.zeros((2, 2)), np.eye(2), np.array([0.2, 0.0]))
    v = classify_edge(Polytope.box([0, 0], [1, 1]), 1, model, U)
    law = synthesize_feedback(v.certificate)
    X = np.random.default_rng(5).uniform(0, 1, (50, 2))
    u = law(X)
    assert np.all(u <= [3, 1]) and np.all(u >= [-2, -1])
    assert np.allclose(law(v.certificate.problem.cell.vertices_float), v.certificate.controls)
    T0 = time_bound(v)
    assert 0 < T0 <= 1.0 / v.slack_lower * (1 + 1e-12)
    with pytest.raises(CertificateError):
        synthesize_feedback(Certificate(CertificateKind.FARKAS, v.certificate.problem, vertex=0))


def test_bad_input_typed_errors():
    G = GridPartition([0, 0], [2, 2], [2, 2])
    models = {c: AffineModel(np.zeros((2, 2)), np.eye(2), np.zeros(2)) for c in G.cells}
    with pytest.raises(PartitionError, match="not adjacent"):
        classify_edges(G, models, U, edges=[((0, 0), (1, 1))])
    with pytest.raises(PartitionError, match="out of range"):
        classify_edge(G.cell((0, 0)), 7, models[(0, 0)], U)
    with pytest.raises(DimensionError, match="state dimension"):
        classify_edge(G.cell((0, 0)), 1, AffineModel(np.zeros((3, 3)), np.eye(3)[:, :2], np.zeros(3)), U)
    with pytest.raises(DimensionError, match="inputs"):
        classify_edge(G.cell((0, 0)), 1, AffineModel(np.zeros((2, 2)), np.ones((2, 3)), np.zeros(2)), U)
    with pytest.raises(EmptyPolytopeError, match="empty"):
        ControlSet.box([1, 0], [0, 1])
    with pytest.raises(UnboundedError, match="bounded"):
        ControlSet.box([-np.inf, 0], [1, 1])
    with pytest.raises(OptionError, match="soundness"):
        classify_edge(G.cell((0, 0)), 1, models[(0, 0)], U, soundness="exact")
    with pytest.raises(DimensionError, match="Lipschitz"):
        classify_edge(G.cell((0, 0)), 1, models[(0, 0)], U, soundness="nonlinear")


def test_general_polytope_control_set_agrees_with_box():
    rng = np.random.default_rng(6)
    probs = _random_problems(rng, 10, eps=0.02)
    Pg = ControlSet(Polytope.from_vrep([[-2, -1], [3, -1], [3, 1], [-2, 1]]))  # box, but not flagged
    assert not Pg.is_box
    probs2 = [edge_problem(p.cell, p.exit_facet, p.model, Pg, eps_B=p.eps_B, delta=p.delta) for p in probs]
    a = [d.edge_class for d in decide(probs)]
    b = [d.edge_class for d in decide(probs2)]
    assert a == b


def test_every_uncertain_reason_has_its_own_text():
    from prts_verify.reach.outcome import UncertainReason

    texts = [r.text for r in UncertainReason]
    assert len(set(texts)) == len(texts) == 5 and all(texts)
    assert UncertainReason.OVERFLOW.text.startswith("overflow")


def test_a_near_tie_is_called_a_tie():
    # no drift and u1 <= 1e-12 on P_u: the best velocity through +x1 is 1e-12 at every vertex,
    # positive but below what the tightened proposal LP can certify, and positive, so no Farkas
    # certificate exists either; an own model's UNCERTAIN then says "tie" in words. (An exact
    # zero is ABSENT: the strict condition cannot hold.)
    from fractions import Fraction

    from prts_verify.reach.outcome import UncertainReason

    cell = Polytope.box([0, 0], [1, 1])
    model = AffineModel(np.zeros((2, 2)), np.eye(2), np.zeros(2))
    plus_x1 = 1  # box facet order: -x1, +x1, -x2, +x2
    U_tie = ControlSet.box([-1, -1], [Fraction(1, 10**12), 1])
    (d,) = decide([edge_problem(cell, plus_x1, model, U_tie)])
    assert d.edge_class is EdgeClass.UNCERTAIN and d.reason == UncertainReason.TIE.text and "tie" in d.reason
    (z,) = decide([edge_problem(cell, plus_x1, model, ControlSet.box([-1, -1], [0, 1]))])
    assert z.edge_class is EdgeClass.ABSENT
    # with a perturbation (Prop. 1-2 from a reference) the general wording stays
    (p,) = decide([edge_problem(cell, plus_x1, model, U_tie, delta=[Fraction(1, 100)] * 4)])
    assert p.edge_class is EdgeClass.UNCERTAIN and "tie" not in p.reason
