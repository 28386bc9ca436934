"""The batched fast path (cell tables, deferred certificates, KKT multipliers) decides exactly as
the per-edge reference path on the paper's grid, and its certificates verify exactly."""

from __future__ import annotations

import dataclasses
from fractions import Fraction

import numpy as np
import pytest
import sympy as sp

from prts_verify.bounds import difference_bound
from prts_verify.dynamics.system import ControlAffineSystem
from prts_verify.graph import EdgeClass
from prts_verify.partition import GridPartition
from prts_verify.reach import (
    Certificate,
    ControlSet,
    classify_edges,
    edge_problem,
    ground_truth,
    predict_edges,
    synthesize_affine_feedback,
)
from prts_verify.reach.certificates import verify_controls_exact
from prts_verify.reach.engine import decide
from prts_verify.reach.structured import cell_table

U = ControlSet.box([-5, -5], [5, 5])


def _paper():
    x1, x2, u1, u2 = sp.symbols("x1 x2 u1 u2")
    return ControlAffineSystem(
        [x1, x2], [u1, u2],
        [-0.5 * sp.sin(0.1 * x1 - 0.2 * x2) - 4.5, -0.2 * sp.sin(0.3 * x1 - 0.1 * x2) - 4.5],
        [[1 + 0.02 * x1, 0.02 * x2], [-0.02 * x1, 1 - 0.02 * x2]],
    )


@pytest.fixture(scope="module")
def paper():
    G = GridPartition([-10, -10], [10, 10], [20, 20])
    return G, _paper(), ground_truth(G, _paper(), U, name="paper")


def test_ground_truth_equals_reference_path(paper):
    G, system, gt = paper
    assert gt.counts() == {"certain": 1041, "absent": 479, "uncertain": 0}
    probs, keys = [], []
    for s, t, i in G.candidate_edges():
        probs.append(edge_problem(G.cell(s), i, system.linearize(G.center_float(s)), U))
        keys.append((s, t))
    ref = decide(probs)
    for k, d in zip(keys, ref):
        v = gt.verdicts[k]
        assert v.edge_class is d.edge_class, k
        if v.edge_class is EdgeClass.CERTAIN:
            assert np.array_equal(v.certificate.controls, d.certificate.controls)
            assert v.slack_lower == d.slack_lower and v.margin == d.margin
    # every certificate of the fast path verifies, exactly and through the rigorous float path
    for v in gt.verdicts.values():
        assert v.certificate.verify(exact=False)
    rng = np.random.default_rng(0)
    vals = list(gt.verdicts.values())
    for q in rng.choice(len(vals), 200, replace=False):
        assert vals[q].certificate.verify(exact=True)


def test_bulk_linearization_and_table_match_the_partition(paper):
    G, system, gt = paper
    tab = cell_table(G)
    for k, c in enumerate(G.cells):
        assert gt.models[c].equals(system.linearize(G.center_float(c)))
        assert np.array_equal(tab.vertices[0][k], G.cell(c).vertices_float)
        assert np.array_equal(tab.centers[k], G.center_float(c))
    assert tab.exact.all()


def test_non_float_grid_stays_fast_and_agrees():
    # h = 2/3 is not a float: the float path adds the vertex rounding error to its bound (so the
    # grid stays on it) and must decide exactly as the per-edge path; certificates verify exactly.
    G = GridPartition([0, 0], [2, 2], [3, 3])
    tab = cell_table(G)
    assert tab.exact.all() and tab.verr[0].any()
    system = _paper()
    Us = ControlSet.box([-1, -1], [1, 1])
    models = {c: system.linearize(G.center_float(c)) for c in G.cells}
    fast = classify_edges(G, models, Us)
    for (s, t), v in fast.items():
        i = G.shared_facet(s, t)[0]
        d = decide([edge_problem(G.cell(s), i, models[s], Us)])[0]
        assert v.edge_class is d.edge_class
        if v.certificate is not None:
            assert v.certificate.verify(exact=True)


def test_predict_fast_equals_per_edge(paper):
    G, _system, gt = paper
    rng = np.random.default_rng(1)
    pairs = []
    for r in [G.cells[q] for q in rng.choice(len(G.cells), 12, replace=False)]:
        pairs += [(r, s) for s in G.neighbors(r).values()]
    for bounds in ("paper", "tight"):
        fast = predict_edges(G, pairs, gt.models, U, L_df=0.03, L_g=0.03, bounds=bounds)
        probs, keys = [], []
        for r, s in pairs:
            m = gt.models[r]
            bd = difference_bound(m.x_e, G.center_float(s), m.A, 0.03, 0.03, bounds=bounds)
            for i, t in sorted(G.neighbors(s).items()):
                probs.append(edge_problem(G.cell(s), i, m, U, eps_B=bd.eps_B, delta=bd.delta(G.cell(s).vertices_float)))
                keys.append((r, s, t))
        ref = decide(probs)
        classes = set()
        for k, d in zip(keys, ref):
            v = fast[k]
            classes.add(v.edge_class)
            assert v.edge_class is d.edge_class, k
            assert v.reason.startswith(f"Prop. 1-2 from {k[0]}")
            if v.certificate is not None:
                assert v.certificate.verify(exact=False)
            if v.edge_class is EdgeClass.CERTAIN:  # Prop. 1: also valid for the true source model
                assert verify_controls_exact(edge_problem(G.cell(k[1]), v.facet, gt.models[k[1]], U),
                                             v.certificate.controls)
        assert len(classes) >= 2


def test_deferred_certificate_is_an_ordinary_value(paper):
    _G, _s, gt = paper
    v = next(x for x in gt.verdicts.values() if x.edge_class is EdgeClass.CERTAIN)
    c = v.certificate
    assert isinstance(c, Certificate) and v.certificate is c  # built once
    w = dataclasses.replace(v, reason="x")
    assert w.certificate is c
    with pytest.raises(dataclasses.FrozenInstanceError):
        v.certificate = None  # type: ignore[misc]


def test_affine_feedback_lp(paper):
    _G, _system, gt = paper
    certain = [v for v in gt.verdicts.values() if v.edge_class is EdgeClass.CERTAIN][:40]
    absent = next(v for v in gt.verdicts.values() if v.edge_class is EdgeClass.ABSENT)
    for v in certain:
        law = synthesize_affine_feedback(v.certificate)
        assert law is not None
        prob = law.problem
        X = np.random.default_rng(2).uniform(prob.cell.vertices_float.min(0), prob.cell.vertices_float.max(0), (20, 2))
        u = law(X)
        assert np.all(np.abs(u) <= 5)
        # the vertex controls of the law are a valid certificate, re-checked exactly
        for j, vj in enumerate(prob.cell.vertices):
            uq = tuple(sum((Fraction(float(law.F[k, l])) * vj[l] for l in range(2)), Fraction(0))
                       + Fraction(float(law.g[k])) for k in range(2))
            assert prob.row_value_exact(j, prob.exit_facet, uq) > 0
        assert law.slack_lower > 0
    assert synthesize_affine_feedback(absent.certificate.problem) is None


def test_non_dyadic_grid_ground_truth_on_the_float_path(monkeypatch):
    # h = 4/3 (15x15 on [-10, 10]^2): the float path decides (no exact re-check needed) exactly
    # as the per-edge reference path, and every certificate verifies exactly in rationals.
    import prts_verify.reach.certain as certain_side

    calls = []
    orig = certain_side.vertex_control_exact
    monkeypatch.setattr(certain_side, "vertex_control_exact", lambda *a: calls.append(1) or orig(*a))
    G = GridPartition([-10, -10], [10, 10], [15, 15])
    system = _paper()
    gt = ground_truth(G, system, U)
    assert not calls and cell_table(G).verr[0].any()
    probs = [edge_problem(G.cell(s), i, system.linearize(G.center_float(s)), U) for s, t, i in G.candidate_edges()]
    ref = decide(probs)
    counts = {c: 0 for c in EdgeClass}
    for (s, t, _i), d in zip(G.candidate_edges(), ref):
        v = gt.verdicts[(s, t)]
        assert v.edge_class is d.edge_class
        counts[v.edge_class] += 1
    assert counts[EdgeClass.CERTAIN] > 0 and counts[EdgeClass.ABSENT] > 0
    rng = np.random.default_rng(3)
    vals = [v for v in gt.verdicts.values() if v.certificate is not None]
    for q in rng.choice(len(vals), 150, replace=False):
        assert vals[q].certificate.verify(exact=True) and vals[q].certificate.verify(exact=False)


@pytest.mark.parametrize("n,m", [(3, 3), (3, 2), (2, 4)])
def test_phase1_and_block_dual_decide_as_the_enumerated_dual(monkeypatch, n, m):
    # ABSENT multipliers from the phase-1 KKT (infeasible non-strict part) and from the
    # block-diagonal Clarabel dual must give the same classes as the enumerated capped dual LP
    # (the reference path), own models and Prop. 1-2 alike; every certificate verifies exactly.
    import prts_verify.reach.absent as eng
    from prts_verify.dynamics.random_systems import random_system

    system, L_df, L_g = random_system(np.random.default_rng(7 + n + m), n, m)
    G = GridPartition([-5] * n, [5] * n, [4] * n if n == 3 else [6] * n)
    w = 3 if m < 4 else 0.125  # small enough that some edges are ABSENT
    Us = ControlSet.box([-w] * m, [w] * m)

    def run():
        gt = ground_truth(G, system, Us)
        pairs = [(r, s) for r in [G.cells[q] for q in rng.choice(len(G.cells), 6, replace=False)]
                 for s in G.neighbors(r).values()]
        pr = predict_edges(G, pairs, gt.models, Us, L_df=L_df, L_g=L_g)
        return gt, {k: v.edge_class for k, v in gt.verdicts.items()}, {k: v.edge_class for k, v in pr.items()}, pr

    rng = np.random.default_rng(5)
    gt, fast_gt, fast_pr, pr = run()
    for v in [*gt.verdicts.values(), *pr.values()]:
        if v.edge_class is EdgeClass.ABSENT:
            assert v.certificate.verify(exact=True)
    assert EdgeClass.ABSENT in fast_gt.values()
    with monkeypatch.context() as mp:
        mp.setattr(eng, "_phase1_farkas", lambda g, *a: np.full(g.shape[:2], np.nan))
        mp.setattr(eng, "_DUAL_ENUM_MAX_SUBSETS", 10**9)
        rng = np.random.default_rng(5)
        _g, ref_gt, ref_pr, _p = run()
    assert fast_gt == ref_gt and fast_pr == ref_pr
    with monkeypatch.context() as mp:
        mp.setattr(eng, "_phase1_farkas", lambda g, *a: np.full(g.shape[:2], np.nan))
        mp.setattr(eng, "_DUAL_ENUM_MAX_SUBSETS", 0)
        rng = np.random.default_rng(5)
        _g, blk_gt, blk_pr, _p = run()
    assert blk_gt == ref_gt and blk_pr == ref_pr
