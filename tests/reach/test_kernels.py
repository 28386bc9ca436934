"""The fused rigorous float checks equal the row-by-row reference bit for bit, and the bulk
verdict constructor builds the same instance as EdgeVerdict.__init__."""

from __future__ import annotations

import numpy as np
import pytest

from prts_verify.graph import EdgeClass
from prts_verify.reach.certificates import check_controls_float, check_farkas_float
from prts_verify.reach.conditions import ControlSet
from prts_verify.reach.rows import VertexRows, row_terms_planar
from prts_verify.verdict import EdgeVerdict, deferred, new_verdict
from tests.reach.oracles import check_controls_float_reference, check_farkas_float_reference, row_terms


def _rows(rng, Q, R, n, m, dv):
    wide = lambda *s: rng.standard_normal(s) * np.exp(rng.uniform(-20, 20, s))  # noqa: E731
    return VertexRows(
        job=np.arange(Q), j=np.zeros(Q, dtype=np.intp), v=wide(Q, n), ne=wide(Q, n), nbe=np.abs(wide(Q)),
        ns=wide(Q, R, n), nbs=np.abs(wide(Q, R)), A=wide(Q, n, n), B=wide(Q, n, m), c=wide(Q, n),
        eps=np.abs(wide(Q)) * (rng.random(Q) < 0.5), delta=np.abs(wide(Q)), rho=np.abs(wide(Q)),
        exact=rng.random(Q) < 0.9, dv=np.abs(wide(Q, n)) * dv,
    )


@pytest.mark.parametrize("R,n,m,dv", [(0, 2, 2, 0), (1, 2, 2, 0), (2, 2, 2, 1), (2, 3, 1, 0), (3, 3, 3, 1),
                                      (1, 4, 7, 0)])
def test_fused_controls_check_equals_reference(R, n, m, dv):
    rng = np.random.default_rng(R * 100 + n * 10 + m)
    rows = _rows(rng, 3000, R, n, m, dv)
    U = ControlSet.box([-5] * m, [5] * m)
    for scale in (1e-3, 1.0, 5.0):
        u = rng.uniform(-1, 1, (rows.Q, m)) * scale
        u[rng.random(rows.Q) < 0.02] = np.nan
        ok, lo = check_controls_float(rows, u, U)
        ok0, lo0 = check_controls_float_reference(rows, u, U)
        assert np.array_equal(ok, ok0) and np.array_equal(lo, lo0, equal_nan=True)
    # near the P_u boundary (the box rows decide)
    u = rng.choice([-5.0, 5.0, np.nextafter(5.0, 6), 4.999999999999999], (rows.Q, m))
    assert all(np.array_equal(a, b) for a, b in zip(check_controls_float(rows, u, U),
                                                     check_controls_float_reference(rows, u, U)))


@pytest.mark.parametrize("R,n,m,dv", [(0, 2, 2, 0), (1, 2, 2, 0), (2, 3, 2, 1), (3, 3, 2, 0), (3, 3, 3, 1),
                                      (4, 4, 4, 0), (2, 4, 4, 1)])
def test_planar_farkas_check_equals_reference(R, n, m, dv):
    rng = np.random.default_rng(7 + R * 100 + n * 10 + m)
    rows = _rows(rng, 2000, R, n, m, dv)
    U = ControlSet.box([-5] * m, [5] * m)
    for sigma in [None, *U.signs[:3]]:
        W = np.array([[float(x) for x in w] for w in U.piece_vertices(sigma)])
        y = np.abs(rng.standard_normal((rows.Q, R))) * np.exp(rng.uniform(-10, 10, (rows.Q, R)))
        y[rng.random(rows.Q) < 0.02] = np.nan
        y[rng.random(rows.Q) < 0.02, :1] = -1.0
        ok, up = check_farkas_float(rows, sigma, W, y)
        ok0, up0 = check_farkas_float_reference(rows, sigma, W, y)
        assert np.array_equal(ok, ok0) and np.array_equal(up, up0, equal_nan=True)


def test_farkas_check_accepts_and_rejects():
    """Not vacuous: the check proves a refutation that holds and rejects one that is off by a hair."""
    m, n = 2, 2
    U = ControlSet.box([-1] * m, [1] * m)
    W = np.array([[float(x) for x in w] for w in U.piece_vertices(None)])
    # strict row u1 + r > 0 with r = -1 - 2^-40 cannot hold on |u1| <= 1; with r = -1 + 2^-40 it can
    for r, want in ((-1.0 - 2.0**-40, True), (-1.0 + 2.0**-40, False)):
        rows = VertexRows(job=np.zeros(1, dtype=np.intp), j=np.zeros(1, dtype=np.intp), v=np.zeros((1, n)),
                          ne=np.array([[1.0, 0.0]]), nbe=np.ones(1), ns=np.zeros((1, 0, n)), nbs=np.zeros((1, 0)),
                          A=np.zeros((1, n, n)), B=np.eye(n)[None], c=np.array([[r, 0.0]]), eps=np.zeros(1),
                          delta=np.zeros(1), rho=np.zeros(1), exact=np.ones(1, dtype=bool), dv=np.zeros((1, n)))
        ok, up = check_farkas_float(rows, None, W, np.zeros((1, 0)))
        assert bool(ok[0]) is want and np.array_equal((ok, up), check_farkas_float_reference(rows, None, W, np.zeros((1, 0))))


def test_planar_terms_equal_row_terms():
    rng = np.random.default_rng(5)
    rows = _rows(rng, 500, 2, 2, 2, 0)
    u = rng.standard_normal((500, 2))
    sg = np.array([[-1.0], [1.0]])
    P = row_terms_planar(rows.ns.transpose(1, 0, 2), rows.nbs.T, sg, rows.v, rows.A, rows.B, rows.c, u, np.abs(u),
                         rows.eps, [rows.delta, rows.rho])
    for k, s in enumerate((-1.0, 1.0)):
        t = row_terms(rows.ns[:, k], rows.nbs[:, k], s, rows.v, rows.A, rows.B, rows.c, u, np.abs(u), rows.eps,
                      [rows.delta, rows.rho])
        assert np.array_equal(P[:, k].T, t)


def test_new_verdict_is_the_init_instance():
    d = deferred(print, 3)
    a = EdgeVerdict((1, 2), (1, 3), 2, EdgeClass.CERTAIN, d, 0.5, "own model: x", None, 0.25)
    b = new_verdict((1, 2), (1, 3), 2, EdgeClass.CERTAIN, d, 0.5, "own model: x", None, 0.25)
    assert type(a) is type(b) and list(vars(a).items()) == list(vars(b).items())
    c = new_verdict((1, 2), (1, 3), 2, EdgeClass.UNCERTAIN, None, 0.5, "r", (0, 0), float("nan"))
    assert c.certificate is None and c.reference == (0, 0)


@pytest.mark.parametrize("T", [1, 2, 3, 7, 8, 9, 14, 15, 16, 17, 24, 31, 130])
def test_planar_rigorous_sum_equals_rigorous_sum(T):
    from prts_verify.reach.rigorous import rigorous_sum, rigorous_sum_planar

    rng = np.random.default_rng(T)
    P = rng.standard_normal((T, 3, 4000)) * np.exp(rng.uniform(-40, 40, (T, 3, 4000)))
    P[:, 0, :10] = 0.0
    v, e = rigorous_sum_planar(P, 3)
    v0, e0 = rigorous_sum(np.ascontiguousarray(np.moveaxis(P, 0, -1)), 3)
    assert np.array_equal(v, v0) and np.array_equal(e, e0)
