"""Soundness campaigns of the reach layer (the toolbox's reason to exist).

* Prop. 1 CERTAIN => the certified vertex controls satisfy (1a)-(2b) for the TRUE centre
  linearization of the source (checked exactly).
* Prop. 2 ABSENT => the true system has no vertex-control certificate: the own-model decision
  of the true linearization is never CERTAIN (that would be an exact proof of a contradiction)
  and the naive Clarabel LP at the refuting vertex finds no positive margin.
* The rigorous float path never accepts what the exact check rejects (near-degenerate rows).
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from prts_verify.bounds import difference_bound
from prts_verify.dynamics.affine import AffineModel
from prts_verify.dynamics.random_systems import random_system
from prts_verify.geometry import Polytope
from prts_verify.graph import EdgeClass
from prts_verify.reach.certificates import (
    check_controls_float,
    check_farkas_float,
    farkas_piece_exact,
    verify_controls_exact,
    vertex_control_exact,
)
from prts_verify.reach.conditions import ControlSet, Side, edge_problem
from prts_verify.reach.engine import decide
from prts_verify.reach.lp import ClarabelBackend, LPBatch, LPStatus
from prts_verify.reach.rows import flatten


def _box(rng, n):
    lo = rng.integers(-8, 6, n) / 4
    w = rng.integers(2, 9, n) / 4
    return lo, lo + w


@settings(max_examples=15)
@given(seed=st.integers(0, 2**31 - 1), n=st.sampled_from([2, 2, 3]), kind=st.sampled_from(["paper", "tight"]))
def test_prop1_certain_and_prop2_absent_are_sound(seed, n, kind):
    rng = np.random.default_rng(seed)
    m = int(rng.integers(1, 3)) if n == 3 else 2
    system, L_df, L_g = random_system(rng, n, m)
    lo, hi = _box(rng, n)
    cell = Polytope.box([Fraction(x) for x in lo], [Fraction(x) for x in hi])
    x_s = (lo + hi) / 2
    x_r = x_s + rng.normal(0, 0.5, n)
    ul = -rng.integers(0, 4, m) / 2 - rng.integers(0, 2, m) * 0.0
    uh = ul + rng.integers(1, 6, m) / 2
    U = ControlSet.box([Fraction(x) for x in ul], [Fraction(x) for x in uh])
    mr = system.linearize(x_r)
    ms = system.linearize(x_s)
    bd = difference_bound(x_r, x_s, mr.A, L_df, L_g, bounds=kind)
    delta = bd.delta(cell.vertices_float)
    probs = [edge_problem(cell, e, mr, U, eps_B=bd.eps_B, delta=delta) for e in range(2 * n)]
    own = [edge_problem(cell, e, ms, U) for e in range(2 * n)]
    pred = decide(probs)
    true = decide(own)
    for e, (p, t) in enumerate(zip(pred, true)):
        if p.edge_class is EdgeClass.CERTAIN:
            assert verify_controls_exact(own[e], p.certificate.controls), "Prop. 1 unsound"
            assert t.edge_class is not EdgeClass.ABSENT
        if p.edge_class is EdgeClass.ABSENT:
            assert t.edge_class is not EdgeClass.CERTAIN, "Prop. 2 unsound"
            j = p.certificate.vertex
            rows = flatten([own[e]])
            for r in rows.values():
                sel = r.j == j
                if not sel.any():
                    continue
                a, rr, g, rg = r.coefficients(Side.NARROWED, None)
                D = np.concatenate([np.eye(m), -np.eye(m)])
                d = np.concatenate([uh, -ul])
                G = np.concatenate([g[sel], D[None]], axis=1)
                h = np.concatenate([-rg[sel], d[None]], axis=1)
                res = ClarabelBackend().solve(LPBatch(a[sel], G, h))
                if res.status[0] == LPStatus.OPTIMAL:
                    assert res.value[0] + rr[sel][0] <= 1e-7, "true system feasible at the refuting vertex"


@settings(max_examples=60)
@given(seed=st.integers(0, 2**31 - 1), scale=st.sampled_from([1.0, 1e-8, 1e8]), shift=st.integers(-3, 3))
def test_float_path_never_accepts_what_exact_rejects(seed, scale, shift):
    rng = np.random.default_rng(seed)
    cell = Polytope.box([0, 0], [1, 2])
    A = rng.normal(0, 1, (2, 2)) * scale
    B = rng.normal(0, 1, (2, 2)) * scale
    U = ControlSet.box([-1, -1], [1, 1])
    u = rng.uniform(-1, 1, (4, 2))
    e = int(rng.integers(4))
    c = rng.normal(0, 1, 2) * scale
    # Put the exit row of vertex 0 (and with it others) within a few ulps of zero.
    model0 = AffineModel(A, B, c)
    k = e // 2
    val = float(cell.A_float[e] @ model0.velocity(cell.vertices_float[0], u[0]))
    c2 = c.copy()
    c2[k] -= cell.A_float[e][k] * val
    c2[k] = np.nextafter(c2[k], np.inf * shift) if shift else c2[k]
    eps = float(rng.choice([0.0, 1e-3]))
    delta = rng.choice([0.0, 1e-3], 4)
    prob = edge_problem(cell, e, AffineModel(A, B, c2), U, eps_B=eps, delta=delta)
    rows = flatten([prob])
    ok_all = True
    for r in rows.values():
        ok, _ = check_controls_float(r, u[r.j], U)
        ok_all &= bool(ok.all())
    if ok_all:
        assert verify_controls_exact(prob, u)
    # Farkas side with random multipliers, near-degenerate too
    for r in rows.values():
        y = np.abs(rng.normal(0, 1, (r.Q, r.R)))
        sig = (1, 1) if eps else None
        W = U.piece_vertices(sig)
        Wf = np.array([[float(x) for x in w] for w in W])
        ok, _ = check_farkas_float(r, sig, Wf, y)
        for q in np.nonzero(ok)[0]:
            assert farkas_piece_exact(prob, int(r.j[q]), sig, y[q])


@settings(max_examples=60)
@given(seed=st.integers(0, 2**31 - 1), width=st.sampled_from([Fraction(1, 3), Fraction(1, 5), Fraction(2, 7),
                                                              Fraction(4, 5), Fraction(10, 3)]),
       start=st.integers(-40, 40), scale=st.sampled_from([1.0, 1e-6, 1e6]), shift=st.integers(-4, 4),
       n=st.sampled_from([2, 2, 3]))
def test_float_path_never_accepts_what_exact_rejects_on_non_dyadic_cells(seed, width, start, scale, shift, n):
    # Vertices on grid lines i*w with w = 1/3, 1/5, 2/7, ... are not floats: the float path sees
    # fl(v) and must cover |v - fl(v)| by its error bound (vertex_error_bound).
    rng = np.random.default_rng(seed)
    lo = [start * width + int(rng.integers(-3, 3)) * width for _ in range(n)]
    cell = Polytope.box(lo, [x + width * int(rng.integers(1, 3)) for x in lo])
    m = 2
    A = rng.normal(0, 1, (n, n)) * scale
    B = rng.normal(0, 1, (n, m)) * scale
    U = ControlSet.box([-1] * m, [1] * m)
    M = len(cell.vertices)
    u = rng.uniform(-1, 1, (M, m))
    e = int(rng.integers(2 * n))
    c = rng.normal(0, 1, n) * scale
    # Put the exit row of one vertex (exactly, in rationals) within a few ulps of zero.
    j0 = int(rng.integers(M))
    k = e // 2
    v0 = cell.vertices[j0]
    nrm = cell.A[e]
    Aq = [[Fraction(x) for x in row] for row in A.tolist()]
    Bq = [[Fraction(x) for x in row] for row in B.tolist()]
    uq = [Fraction(x) for x in u[j0].tolist()]
    val = sum(nrm[i] * (sum(Aq[i][l] * v0[l] for l in range(n)) + sum(Bq[i][l] * uq[l] for l in range(m))
                        + Fraction(c[i])) for i in range(n))
    c2 = c.copy()
    c2[k] = float(Fraction(c[k]) - nrm[k] * val)
    for _ in range(abs(shift)):
        c2[k] = np.nextafter(c2[k], np.inf if shift > 0 else -np.inf)
    eps = float(rng.choice([0.0, 1e-3]))
    delta = rng.choice([0.0, 1e-3], M)
    prob = edge_problem(cell, e, AffineModel(A, B, c2), U, eps_B=eps, delta=delta)
    assert prob.cell.vertex_error.any() or all(x.denominator == 1 for v in cell.vertices for x in v)
    rows = flatten([prob])
    for r in rows.values():
        ok, lower = check_controls_float(r, u[r.j], U)
        for q in np.nonzero(ok)[0]:
            exact = vertex_control_exact(prob, int(r.j[q]), u[r.j[q]])
            assert exact is not None, "float path accepted a vertex control the exact check rejects"
            assert Fraction(float(lower[q])) <= exact, "slack lower bound above the exact slack"
    for r in rows.values():
        y = np.abs(rng.normal(0, 1, (r.Q, r.R)))
        sig = (1, 1) if eps else None
        W = U.piece_vertices(sig)
        Wf = np.array([[float(x) for x in w] for w in W])
        ok, _ = check_farkas_float(r, sig, Wf, y)
        for q in np.nonzero(ok)[0]:
            assert farkas_piece_exact(prob, int(r.j[q]), sig, y[q]), "float Farkas check accepted an invalid bound"


@settings(max_examples=60)
@given(num=st.lists(st.integers(-10**6, 10**6), min_size=3, max_size=3),
       den=st.sampled_from([3, 5, 7, 15, 49, 3 * 2**40]), seed=st.integers(0, 2**31 - 1))
def test_vertex_error_bound_covers_the_exact_representation_error(num, den, seed):
    rng = np.random.default_rng(seed)
    v = [Fraction(a, den) for a in num]
    cell = Polytope.box(v, [x + Fraction(1, den) for x in v])
    from prts_verify.reach.conditions import CellGeometry
    from prts_verify.reach.rigorous import vertex_error_bound

    g = CellGeometry(cell)
    A = rng.normal(0, 1, (3, 3)) * 10.0 ** rng.integers(-8, 8)
    for j, vj in enumerate(cell.vertices):
        vf = g.vertices_float[j]
        assert all(abs(x - Fraction(f)) <= Fraction(d) for x, f, d in zip(vj, vf.tolist(), g.vertex_error[j].tolist()))
        for i, nrm in enumerate(cell.A):
            exact = sum(nrm[k] * Fraction(A[k, l]) * (vj[l] - Fraction(vf[l])) for k in range(3) for l in range(3))
            bound = vertex_error_bound(g.normals_float[i], A, g.vertex_error[j])
            assert abs(exact) <= Fraction(float(bound))
