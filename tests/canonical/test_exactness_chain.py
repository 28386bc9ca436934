"""The exactness chain starts at the linearization (issue 11): verdicts against an exact oracle.

The two reproducers of the adversarial review are kept as canonical regressions: an affine
system whose exit row is exactly 0 at a vertex (the float ``c`` differs by an ulp between
cells), and a system at coordinates ~1e8 whose float ``c`` is off by 7e-10 while the true exit
row is -2e-9. Every CERTAIN / ABSENT verdict is compared with ``tests/exact_oracle.py``
(Fractions only, no package code).
"""

from __future__ import annotations

from fractions import Fraction as Q

import numpy as np
import pytest
import sympy as sp

from prts_verify.bounds import difference_bound
from prts_verify.dynamics.system import ControlAffineSystem
from prts_verify.graph import EdgeClass
from prts_verify.partition import GridPartition
from prts_verify.reach import ControlSet, classify_edges, ground_truth, predict_all, predict_edge_socp
from tests import exact_oracle as oracle

x1, x2, u = sp.symbols("x1 x2 u")


def _setting(f, lower, upper, shape):
    system = ControlAffineSystem([x1, x2], [u], f, [[0], [1]])
    G = GridPartition(lower, upper, shape)
    U = ControlSet.box([-1], [1])
    return system, G, U


def _truth(system, G, s, t):
    """Oracle verdict of the edge s -> t (True: a certificate exists for the exact linearization)."""
    return oracle.grid_edge_exists(system, G, s, t, [Q(-1)], [Q(1)])


def _check_against_oracle(system, G, verdicts, key=lambda k: k):
    checked = 0
    for k, v in verdicts.items():
        s, t = key(k)
        if v.edge_class is EdgeClass.UNCERTAIN:
            continue
        assert (v.edge_class is EdgeClass.CERTAIN) == _truth(system, G, s, t), (k, v.edge_class, v.reason)
        checked += 1
    return checked


TIE = (["-1/10*x1 + 1/10*x2 - 6/10", 0], [1, 8], [5, 12], [4, 4])
E8 = (["-(Rational(2,7))*x1 + Rational(1,3)*x2 + ((Rational(2,7)*100000001 - Rational(1,3)*100000001) "
       "+ Rational(2,10**9)) + Rational(1,10**12)*(x1 - 100000000)**2", 0],
      [100000000, 100000000], [100000003, 100000003], [3, 3])


def test_tie_reproducer_no_wrong_verdict_and_no_conflict():
    system, G, U = _setting([sp.sympify(TIE[0][0]), sp.Integer(0)], *TIE[1:])
    gt = ground_truth(G, system, U)
    assert _check_against_oracle(system, G, gt.verdicts) > 30
    rep = predict_all(G, system, U, 0.0, 0.0, bounds="tight", soundness="pwa", truth=gt)
    assert rep.conflicts == []
    assert _check_against_oracle(system, G, rep.verdicts, key=lambda k: (k[1], k[2])) > 100
    # the reviewed edge: reference (3, 2) must not call (2, 2) -> (3, 2) CERTAIN (exact row 0)
    assert rep.verdicts[((3, 2), (2, 2), (3, 2))].edge_class is not EdgeClass.CERTAIN
    assert not _truth(system, G, (2, 2), (3, 2))


def test_large_coordinates_reproducer_no_wrong_verdict():
    system, G, U = _setting([sp.sympify(E8[0][0]), sp.Integer(0)], *E8[1:])
    gt = ground_truth(G, system, U)
    _check_against_oracle(system, G, gt.verdicts)
    edge = ((1, 0), (0, 0))
    assert not _truth(system, G, *edge)
    assert gt.verdicts[edge].edge_class is not EdgeClass.CERTAIN
    assert "model enclosure" in gt.verdicts[edge].reason
    for snd in ("pwa", "nonlinear"):
        vs = classify_edges(G, gt.models, U, soundness=snd, L_df=2e-12, L_g=0.0)
        assert vs[edge].edge_class is not EdgeClass.CERTAIN
        _check_against_oracle(system, G, vs)
    # the model of every cell carries its enclosure, and linearize agrees with the bulk path
    m = system.linearize(G.center_float((1, 0)))
    assert m.enclosure is not None and not m.enclosure.is_zero
    assert m.equals(gt.models[(1, 0)])


def test_socp_form_uses_the_enclosure():
    system, G, U = _setting([sp.sympify(TIE[0][0]), sp.Integer(0)], *TIE[1:])
    gt = ground_truth(G, system, U)
    r, s, t = (3, 2), (2, 2), (3, 2)
    bd = difference_bound(G.center_float(r), G.center_float(s), gt.models[r].A, 0.0, 0.0, bounds="tight")
    v = predict_edge_socp(G.cell(s), G.shared_facet(s, t)[0], gt.models[r], bd, U)
    assert v.edge_class is not EdgeClass.CERTAIN


def test_identified_models_are_taken_as_given():
    # an AffineModel without an enclosure (identified data) is decided exactly as before:
    # no enclosure radius is added, and the verdict is about the given numbers
    from prts_verify.dynamics.affine import AffineModel

    system, G, U = _setting([sp.sympify(TIE[0][0]), sp.Integer(0)], *TIE[1:])
    gt = ground_truth(G, system, U)
    plain = {c: AffineModel(m.A, m.B, m.c, x_e=m.x_e, source="identified") for c, m in gt.models.items()}
    vs = classify_edges(G, plain, U)
    for k, v in vs.items():
        cert = v.certificate
        if cert is not None:
            assert np.all(np.asarray(cert.problem.delta) == 0.0), k


@pytest.mark.parametrize("scale", [1e307])
def test_overflowing_rows_are_uncertain_with_a_reason(scale):
    system, G, U = _setting([sp.Float(scale) * x1 - sp.Float(scale) * x2, sp.Integer(0)], *TIE[1:])
    gt = ground_truth(G, system, U)
    assert all(v.edge_class is EdgeClass.UNCERTAIN for v in gt.verdicts.values())
    assert all("overflow" in v.reason for v in gt.verdicts.values())
