"""Prop. 1 with the ``eps_B ||n|| ||u||_2`` B-term (docs/specification.md#erratum-5, ``reach/socp.py``):
never more conservative than the L1 form, sound for the true source model, exactly re-verifiable, and
robust to a lying solver."""

from __future__ import annotations

import dataclasses
import types
from fractions import Fraction

import numpy as np
import pytest

import prts_verify.reach.socp as socp
from prts_verify.bounds import difference_bound
from prts_verify.dynamics.affine import AffineModel
from prts_verify.dynamics.random_systems import random_system
from prts_verify.errors import CertificateError, DimensionError, NonFiniteError, OptionError, PartitionError
from prts_verify.geometry import Polytope
from prts_verify.graph import EdgeClass
from prts_verify.partition import GridPartition
from prts_verify.problems import builtin_problem
from prts_verify.reach import ControlSet, edge_problem, ground_truth, predict_edges
from prts_verify.reach.certificates import verify_controls_exact
from prts_verify.reach.lp import LPStatus
from prts_verify.reach.socp import SocpCertificate, predict_edge_socp

CERTAIN = EdgeClass.CERTAIN


def _compare(G, models, U, L_df, L_g, bounds):
    """All ordered adjacent pairs (r, s): the L1 verdicts (batch path) and the SOCP verdicts."""
    pairs = [(r, s) for r in G.cells for _i, s in sorted(G.neighbors(r).items())]
    l1 = predict_edges(G, pairs, models, U, L_df=L_df, L_g=L_g, bounds=bounds)
    so = {}
    for r, s in pairs:
        m = models[r]
        bd = difference_bound(m.x_e, G.center_float(s), m.A, L_df, L_g, bounds=bounds)
        for i, t in sorted(G.neighbors(s).items()):
            so[(r, s, t)] = (i, bd, predict_edge_socp(G.cell(s), i, m, bd, U))
    return l1, so


def _true_model_check(G, models, U, key, facet, cert):
    """Prop. 1 soundness: the controls satisfy (1a)-(2b) of the TRUE centre model of the source."""
    _r, s, _t = key
    return verify_controls_exact(edge_problem(G.cell(s), facet, models[s], U), cert.controls)


@pytest.fixture(scope="module")
def paper():
    p = builtin_problem("paper")
    G, U = p.partition, ControlSet.from_polytope(p.P_u)
    gt = ground_truth(G, p.system(), U)
    l1, so = _compare(G, gt.models, U, p.L_df, p.L_g, "tight")
    return p, G, U, gt, l1, so


def test_socp_certifies_every_l1_certain_edge_of_the_paper(paper):
    _p, G, U, gt, l1, so = paper
    n_l1 = sum(v.edge_class is CERTAIN for v in l1.values())
    n_so = sum(v.edge_class is CERTAIN for _i, _b, v in so.values())
    lost = [k for k, v in l1.items() if v.edge_class is CERTAIN and so[k][2].edge_class is not CERTAIN]
    assert not lost
    assert all(v.edge_class in (CERTAIN, EdgeClass.UNCERTAIN) for _i, _b, v in so.values())  # never ABSENT
    comb_l1 = {k[1:] for k, v in l1.items() if v.edge_class is CERTAIN}
    comb_so = {k[1:] for k, (_i, _b, v) in so.items() if v.edge_class is CERTAIN}
    assert comb_l1 <= comb_so
    print(f"\npaper grid, tight bounds: {len(l1)} classifications, L1 CERTAIN {n_l1}, SOCP CERTAIN {n_so} "
          f"(+{n_so - n_l1}); combined edges {len(comb_l1)} -> {len(comb_so)} (+{len(comb_so) - len(comb_l1)}) "
          f"of {len(G.candidate_edges())}")
    assert n_so - n_l1 >= 100 and len(comb_so) > len(comb_l1)  # 2875 -> 3126, 823 -> 884 when written
    # the extra ones are sound too: the controls work for the true source model (a sample; all below)
    certain = [k for k, (_i, _b, v) in so.items() if v.edge_class is CERTAIN]
    extra = [k for k in certain if l1[k].edge_class is not CERTAIN]
    rng = np.random.default_rng(0)
    sample = extra + [certain[q] for q in rng.choice(len(certain), 150, replace=False)]
    for k in sample:
        i, _b, v = so[k]
        assert _true_model_check(G, gt.models, U, k, i, v.certificate), k
        assert v.certificate.verify()
        assert 0 < v.slack_lower <= v.margin * (1 + 1e-6) + 1e-9
        assert Fraction(v.slack_lower) <= v.certificate.slack_exact()


@pytest.mark.parametrize("n,m,shape,octagon", [(2, 2, [4, 4], False), (2, 3, [3, 3], False),
                                                (3, 2, [2, 2, 2], False), (2, 2, [4, 4], True),
                                                (2, 1, [4, 4], False)])
def test_random_systems_superset_and_sound(n, m, shape, octagon):
    extra = n_certain = 0
    for seed in range(4):
        system, L_df, L_g = random_system(np.random.default_rng(seed), n, m)
        G = GridPartition([-1] * n, [1] * n, shape)
        if octagon:  # a non-box P_u: |u_k| <= 3, |u_1 +- u_2| <= 4
            U = ControlSet.from_polytope(Polytope.from_hrep(
                [[1, 0], [-1, 0], [0, 1], [0, -1], [1, 1], [-1, -1], [1, -1], [-1, 1]], [3, 3, 3, 3, 4, 4, 4, 4]))
        else:
            U = ControlSet.box([-3] * m, [3] * m)
        gt = ground_truth(G, system, U)
        l1, so = _compare(G, gt.models, U, L_df, L_g, "tight")
        for k, (i, _b, v) in so.items():
            if l1[k].edge_class is CERTAIN:
                assert v.edge_class is CERTAIN, (seed, k)
            if v.edge_class is CERTAIN:
                n_certain += 1
                extra += l1[k].edge_class is not CERTAIN
                assert _true_model_check(G, gt.models, U, k, i, v.certificate), (seed, k)
            else:
                assert v.edge_class is EdgeClass.UNCERTAIN and v.certificate is None
    print(f"\nrandom n={n} m={m} octagon={octagon}: SOCP CERTAIN {n_certain}, of which {extra} not L1 CERTAIN")
    assert n_certain > 0
    if m == 1:
        assert extra == 0  # ||u||_2 = |u|: the same rows, nothing to gain


def _one_certain(paper, *, extra_only=False):
    _p, G, U, gt, l1, so = paper
    for k, (i, bd, v) in so.items():
        if v.edge_class is CERTAIN and (not extra_only or l1[k].edge_class is not CERTAIN):
            return G, U, gt, k, i, bd, v
    raise AssertionError("no CERTAIN edge")


def test_tampered_certificate_fails(paper):
    G, U, _gt, k, i, _bd, v = _one_certain(paper, extra_only=True)
    cert = v.certificate
    assert cert.verify() and cert.verify(exact=False)
    prob = cert.problem
    bad = cert.controls.copy()
    bad[0] = 100.0  # outside P_u
    assert not dataclasses.replace(cert, controls=bad).verify()
    bad = cert.controls.copy()
    bad[-1, 0] = np.nan
    assert not dataclasses.replace(cert, controls=bad).verify()
    # the opposite exit facet: the strict row changes sign
    ne = np.asarray(G.cell(k[1]).A_float[i])
    opp = int(np.argmin(G.cell(k[1]).A_float @ ne))
    opp_prob = edge_problem(prob.cell, opp, prob.model, U, eps_B=prob.eps_B, delta=prob.delta)
    assert not dataclasses.replace(cert, problem=opp_prob).verify()
    # a larger delta that eats the exact slack at the worst vertex
    low = float(cert.slack_exact())
    nb = float(prob.cell.norm_ub[i])
    fat = edge_problem(prob.cell, i, prob.model, U, eps_B=prob.eps_B, delta=prob.delta + 2 * low / nb)
    assert not dataclasses.replace(cert, problem=fat).verify()
    # an extra edge needs the L2 term: the same controls fail the L1 check of the same problem
    assert not verify_controls_exact(prob, cert.controls)
    with pytest.raises(CertificateError):
        SocpCertificate(prob, cert.controls[:1])
    with pytest.raises(CertificateError):
        SocpCertificate(prob, cert.controls, kind="vertex controls")


def test_lying_solver_gives_uncertain(paper, monkeypatch):
    G, U, gt, k, i, bd, _v = _one_certain(paper)
    cell, model = G.cell(k[1]), gt.models[k[0]]
    real = socp.solve_socp
    M, p = len(cell.vertices), model.m + 1

    def liar(fn):
        def solve(q, A, b, n_lin, soc_dims):
            return fn(real(q, A, b, n_lin, soc_dims), q)
        return solve

    def blown_up(res, q):  # a point with a huge positive float slack, far outside P_u
        _st, x = res
        X = x.reshape(M, p).copy()
        X[:, :-1] = -100.0 * np.sign(q.reshape(M, p)[:, :-1])  # along n_e^T B_r: slack up by ~100
        return LPStatus.OPTIMAL, X.reshape(-1)

    def cone_cheat(res, q):  # claim s = 0 for a u scaled far beyond the box
        _st, x = res
        X = x.reshape(M, p).copy()
        X[:, :-1] *= 1e3
        X[:, -1] = 0.0
        return LPStatus.OPTIMAL, X.reshape(-1)

    cases = [
        liar(blown_up),
        liar(cone_cheat),
        liar(lambda res, q: (LPStatus.OPTIMAL, np.full_like(res[1], np.nan))),
        liar(lambda res, q: (LPStatus.OPTIMAL, res[1][:-1])),
        liar(lambda res, q: (LPStatus.OPTIMAL, None)),
        liar(lambda res, q: (LPStatus.INACCURATE, None)),
        liar(lambda res, q: (LPStatus.ERROR, res[1])),
        liar(lambda res, q: (LPStatus.INFEASIBLE, None)),
    ]
    for fake in cases:
        monkeypatch.setattr(socp, "solve_socp", fake)
        out = predict_edge_socp(cell, i, model, bd, U)
        assert out.edge_class is EdgeClass.UNCERTAIN and out.certificate is None, out.reason
    monkeypatch.setattr(socp, "solve_socp", real)
    assert predict_edge_socp(cell, i, model, bd, U).edge_class is CERTAIN
    # inside P_u, large float slack, but a non-strict row violated: the box corner along n_e^T B_r
    hit = 0
    for kk, (ii, bb, vv) in paper[5].items():
        if vv.edge_class is not CERTAIN:
            continue
        mdl = gt.models[kk[0]]
        corner = np.where(np.asarray(G.cell(kk[1]).A_float[ii]) @ mdl.B >= 0, 5.0, -5.0)
        prob = vv.certificate.problem
        if all(socp.socp_vertex_value(prob, j, corner) is not None for j in range(prob.cell.M)):
            continue  # the corner is a valid certificate here: not garbage

        def corner_solver(q, A, b, n_lin, soc_dims, corner=corner):
            X = np.tile(np.append(corner, np.linalg.norm(corner)), M)
            return LPStatus.OPTIMAL, X

        monkeypatch.setattr(socp, "solve_socp", corner_solver)
        out = predict_edge_socp(G.cell(kk[1]), ii, mdl, bb, U)
        assert out.edge_class is EdgeClass.UNCERTAIN and "exact check" in out.reason
        hit += 1
        if hit == 20:
            break
    assert hit == 20
    monkeypatch.setattr(socp, "solve_socp", real)
    # a solver that raises inside the real adapter: an ERROR status, never an exception
    import clarabel

    def boom(*a, **kw):
        raise RuntimeError("solver crashed")

    monkeypatch.setattr(clarabel, "DefaultSolver", boom)
    out = predict_edge_socp(cell, i, model, bd, U)
    assert out.edge_class is EdgeClass.UNCERTAIN and "error" in out.reason


def test_rho_tightens(paper):
    G, U, gt, k, i, bd, v = _one_certain(paper)
    cell, model = G.cell(k[1]), gt.models[k[0]]
    small = predict_edge_socp(cell, i, model, bd, U, rho=1e-3)
    assert small.edge_class is CERTAIN and small.certificate.problem.rho == 1e-3
    assert small.certificate.verify() and small.slack_lower < v.slack_lower
    assert predict_edge_socp(cell, i, model, bd, U, rho=1e3).edge_class is EdgeClass.UNCERTAIN


def test_bad_input_raises_typed_errors(paper):
    G, U, gt, k, i, bd, _v = _one_certain(paper)
    cell, model = G.cell(k[1]), gt.models[k[0]]
    with pytest.raises(PartitionError):
        predict_edge_socp(cell, 99, model, bd, U)
    with pytest.raises(PartitionError):
        predict_edge_socp(cell, True, model, bd, U)
    with pytest.raises(DimensionError):  # state dimension
        predict_edge_socp(cell, i, AffineModel(np.eye(3), np.ones((3, 2)), np.zeros(3)), bd, U)
    with pytest.raises(DimensionError):  # inputs vs P_u
        predict_edge_socp(cell, i, AffineModel(np.eye(2), np.ones((2, 1)), np.zeros(2)), bd, U)
    with pytest.raises(DimensionError):
        predict_edge_socp(cell, i, "not a model", bd, U)
    with pytest.raises(DimensionError):
        predict_edge_socp(cell, i, model, bd, "not a control set")
    with pytest.raises(DimensionError):
        predict_edge_socp(cell, i, model, object(), U)
    with pytest.raises(DimensionError):  # one delta per vertex
        predict_edge_socp(cell, i, model, types.SimpleNamespace(eps_B=0.1, delta=lambda V: np.zeros(3)), U)
    with pytest.raises(NonFiniteError):
        predict_edge_socp(cell, i, model, types.SimpleNamespace(eps_B=-1.0, delta=lambda V: np.zeros(4)), U)
    with pytest.raises(NonFiniteError):
        predict_edge_socp(cell, i, model, types.SimpleNamespace(eps_B=0.1, delta=lambda V: np.full(4, np.nan)), U)
    with pytest.raises(NonFiniteError):
        predict_edge_socp(cell, i, model, bd, U, rho=-1.0)


def test_predict_edges_with_the_socp_b_term():
    """``b_norm="socp"``: never fewer CERTAIN than L1, every SOCP verdict re-verifies exactly,
    and the exported certificate re-checks from the file alone (a tampered one does not)."""
    from prts_verify.reach.export import certificate_kind, certificate_record
    from prts_verify.reach.recheck import check_record

    p = builtin_problem("paper")
    G = GridPartition([-10, -10], [10, 10], [8, 8])
    U = ControlSet.from_polytope(p.P_u)
    gt = ground_truth(G, p.system(), U)
    pairs = [(r, s) for r in G.cells for _i, s in sorted(G.neighbors(r).items())]
    l1 = predict_edges(G, pairs, gt.models, U, L_df=0.03, L_g=0.03, bounds="tight")
    so = predict_edges(G, pairs, gt.models, U, L_df=0.03, L_g=0.03, bounds="tight", b_norm="socp")
    assert set(l1) == set(so)
    gained = [k for k in so if so[k].edge_class is CERTAIN and l1[k].edge_class is not CERTAIN]
    assert gained, "the SOCP form decides nothing the L1 form leaves open on this grid"
    for k, v in so.items():
        if l1[k].edge_class is CERTAIN:
            assert v.edge_class is CERTAIN and v is not None
        if k in gained:
            assert isinstance(v.certificate, SocpCertificate) and v.certificate.verify()
            assert certificate_kind(v) == "socp vertex controls" and v.reference == k[0]
    rec = certificate_record(so[gained[0]], problem_name="paper")
    assert check_record(rec).ok
    bad = dict(rec)
    bad["controls"] = [[str(-Fraction(x)) for x in row] for row in rec["controls"]]
    assert not check_record(bad).ok
    with pytest.raises(OptionError, match="b_norm"):
        predict_edges(G, pairs[:1], gt.models, U, L_df=0.03, L_g=0.03, b_norm="l2")
