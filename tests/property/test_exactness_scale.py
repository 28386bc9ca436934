"""Soundness over scale and exact ties against an exact oracle (issue 11).

Random polynomial systems with rational coefficients, expanded so that their float evaluation
cancels at large coordinates (offsets 1 .. 1e10, cell widths 1 .. 1e-6), often with an exit row
that is exactly zero at a grid vertex. Every CERTAIN / ABSENT verdict of the ground truth, of
the own-model classification at both soundness levels and of Propositions 1-2 must agree with
``tests/exact_oracle.py`` (Fraction arithmetic, no package code). UNCERTAIN is always allowed.
"""

from __future__ import annotations

from fractions import Fraction as Q

import sympy as sp
from hypothesis import given
from hypothesis import strategies as st

from prts_verify.dynamics.system import ControlAffineSystem
from prts_verify.graph import EdgeClass
from prts_verify.partition import GridPartition
from prts_verify.reach import ControlSet, classify_edges, ground_truth, predict_edges
from tests import exact_oracle as oracle

x1, x2, u = sp.symbols("x1 x2 u")
OFFSETS = [0, 1, 10**3, 10**6, 10**8, -(10**8), 10**10]
WIDTHS = [Q(1), Q(1, 3), Q(1, 1000), Q(1, 10**6)]
small = st.fractions(min_value=-1, max_value=1, max_denominator=9)


@st.composite
def settings(draw):
    o = draw(st.sampled_from(OFFSETS))
    h = draw(st.sampled_from(WIDTHS))
    a = [[draw(small) for _ in range(2)] for _ in range(2)]
    q = draw(st.sampled_from([Q(0), Q(0), Q(1, 10**12), Q(-1, 10**6)]))
    bgain = draw(st.sampled_from([Q(1), Q(1, 2), Q(-2)]))
    lo = [Q(o), Q(o)]
    # an exact tie: f1 vanishes at a grid vertex (i, j) (the exit row of x1 facets is 0 there)
    i, j = draw(st.integers(0, 3)), draw(st.integers(0, 3))
    tie = draw(st.booleans())
    vx, vy = lo[0] + i * h, lo[1] + j * h
    k1 = -(a[0][0] * (vx - o) + a[0][1] * (vy - o) + q * (vx - o) ** 2) if tie else draw(small) * h
    k2 = draw(small) * h
    R = sp.Rational
    X1, X2 = x1 - R(o), x2 - R(o)
    f1 = sp.expand(R(a[0][0].numerator, a[0][0].denominator) * X1 + R(a[0][1].numerator, a[0][1].denominator) * X2
                   + R(k1.numerator, k1.denominator) + R(q.numerator, q.denominator) * X1**2)
    f2 = sp.expand(R(a[1][0].numerator, a[1][0].denominator) * X1 + R(a[1][1].numerator, a[1][1].denominator) * X2
                   + R(k2.numerator, k2.denominator))
    system = ControlAffineSystem([x1, x2], [u], [f1, f2], [[0], [R(bgain.numerator, bgain.denominator)]])
    G = GridPartition(lo, [lo[0] + 3 * h, lo[1] + 3 * h], [3, 3])
    U = ControlSet.box([-1], [1])
    return system, G, U, float(2 * abs(q))


def _truth(system, G, s, t, cache):
    if (s, t) not in cache:
        cache[(s, t)] = oracle.grid_edge_exists(system, G, s, t, [Q(-1)], [Q(1)])
    return cache[(s, t)]


def _agree(system, G, verdicts, cache, edge_of=lambda k: k):
    for k, v in verdicts.items():
        if v.edge_class is EdgeClass.UNCERTAIN:
            continue
        s, t = edge_of(k)
        assert (v.edge_class is EdgeClass.CERTAIN) == _truth(system, G, s, t, cache), (k, v.edge_class, v.reason)


@given(settings())
def test_ground_truth_and_own_models_agree_with_the_exact_oracle(setting):
    system, G, U, L_df = setting
    cache: dict = {}
    gt = ground_truth(G, system, U)
    _agree(system, G, gt.verdicts, cache)
    # the nonlinear level only removes CERTAIN verdicts; what remains must still be true
    vs = classify_edges(G, gt.models, U, soundness="nonlinear", L_df=L_df, L_g=0.0)
    _agree(system, G, vs, cache)


@given(settings(), st.sampled_from(["paper", "tight"]))
def test_propositions_agree_with_the_exact_oracle(setting, bounds):
    system, G, U, L_df = setting
    cache: dict = {}
    gt = ground_truth(G, system, U)
    pairs = [(r, s) for r in G.cells for _i, s in sorted(G.neighbors(r).items())]
    verdicts = predict_edges(G, pairs, gt.models, U, L_df=L_df, L_g=0.0, bounds=bounds)
    _agree(system, G, verdicts, cache, edge_of=lambda k: (k[1], k[2]))
