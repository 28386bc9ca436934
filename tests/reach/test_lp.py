"""The closed-form p = 2 kernel of the enumeration backend answers exactly as the general
enumeration path (status, vertex, objective, active rows) on random batches -- feasible,
infeasible and degenerate -- and agrees with the cvxpy oracle on a sample."""

from __future__ import annotations

import numpy as np
import pytest

from prts_verify.reach.lp import CvxpyBackend, EnumerationBackend, LPBatch, LPStatus

BOX = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])


def _batch(rng: np.random.Generator, L: int, K: int, *, box: bool = True, degenerate: bool = True) -> LPBatch:
    """``K`` random rows (+ a random box ``P_u``), like the vertex LPs of the reach layer."""
    G = rng.normal(size=(L, K, 2))
    h = rng.normal(size=(L, K))
    if degenerate and K >= 2:
        G[::5, 1] = G[::5, 0]  # duplicate rows (parallel pair, tied vertices)
        h[::5, 1] = h[::5, 0]
        G[::7, 0] = 0.0  # a zero row (0 <= h: feasible or infeasible)
        G[::9, 1] = -G[::9, 0]  # opposite rows: a strip or empty
        h[::9, 1] = -h[::9, 0] - rng.uniform(0, 1, size=h[::9, 1].shape)
        G[::13, 0] *= 1e-9  # badly scaled row
    if box:
        G = np.concatenate([G, np.broadcast_to(BOX, (L, 4, 2))], axis=1)
        h = np.concatenate([h, rng.uniform(0.1, 5.0, size=(L, 4))], axis=1)
    c = rng.normal(size=(L, 2))
    c[::11] = 0.0  # constant objective: every feasible vertex ties
    return LPBatch(c, G, h)


@pytest.mark.parametrize("K,box", [(0, True), (1, True), (2, True), (3, True), (2, False), (4, False)])
def test_p2_kernel_equals_general_enumeration(K: int, box: bool) -> None:
    rng = np.random.default_rng(1000 + 10 * K + box)
    batch = _batch(rng, 3000, K, box=box)
    if batch.R < 2:
        pytest.skip("fewer rows than variables")
    fast = EnumerationBackend().solve(batch)
    ref = EnumerationBackend(specialize=False).solve(batch)
    np.testing.assert_array_equal(fast.status, ref.status)
    st = set(fast.status.tolist())
    assert int(LPStatus.OPTIMAL) in st
    if not box:
        assert int(LPStatus.INFEASIBLE) in st
    np.testing.assert_array_equal(fast.active, ref.active)
    ok = fast.status == int(LPStatus.OPTIMAL)
    assert np.all(np.isnan(fast.value[~ok])) and np.all(np.isnan(fast.x[~ok]))
    np.testing.assert_allclose(fast.value[ok], ref.value[ok], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(fast.x[ok], ref.x[ok], rtol=1e-9, atol=1e-9)


def test_p2_kernel_chunks_and_edge_cases() -> None:
    rng = np.random.default_rng(7)
    be = EnumerationBackend()
    # more LPs than one chunk plane: chunk boundaries must not matter
    batch = _batch(rng, 9000, 2)
    whole = be.solve(batch)
    part = be.solve(LPBatch(batch.c[4321:4400], batch.G[4321:4400], batch.h[4321:4400]))
    np.testing.assert_array_equal(whole.status[4321:4400], part.status)
    np.testing.assert_array_equal(whole.value[4321:4400], part.value)
    # empty batch and R < p keep the general path's answers
    empty = be.solve(LPBatch(np.zeros((0, 2)), np.zeros((0, 3, 2)), np.zeros((0, 3))))
    assert empty.status.shape == (0,)
    one = be.solve(LPBatch(np.ones((2, 2)), np.ones((2, 1, 2)), np.ones((2, 1))))
    assert np.all(one.status == int(LPStatus.UNBOUNDED))
    # the unit box, max u1 + u2: the corner (1, 1)
    sq = be.solve(LPBatch(np.array([[1.0, 1.0]]), BOX[None], np.ones((1, 4))))
    assert sq.status[0] == int(LPStatus.OPTIMAL) and sq.value[0] == 2.0
    np.testing.assert_array_equal(sq.x[0], [1.0, 1.0])


def test_p2_kernel_agrees_with_cvxpy_on_a_sample() -> None:
    pytest.importorskip("cvxpy")
    rng = np.random.default_rng(3)
    batch = _batch(rng, 60, 2, degenerate=False)
    # a few clearly infeasible ones: u1 >= 6 > hi
    G, h = batch.G.copy(), batch.h.copy()
    G[::6, 0] = [-1.0, 0.0]
    h[::6, 0] = -6.0
    batch = LPBatch(batch.c, G, h)
    fast = EnumerationBackend().solve(batch)
    ora = CvxpyBackend().solve(batch)
    decided = np.isin(ora.status, [int(LPStatus.OPTIMAL), int(LPStatus.INFEASIBLE)])
    assert decided.sum() >= 55
    np.testing.assert_array_equal(fast.status[decided], ora.status[decided])
    ok = decided & (ora.status == int(LPStatus.OPTIMAL))
    assert ok.sum() >= 30 and (fast.status == int(LPStatus.INFEASIBLE)).sum() >= 10
    # interior-point accuracy (the enumeration is exact up to rounding)
    np.testing.assert_allclose(fast.value[ok], ora.value[ok], rtol=1e-6, atol=1e-6)


def _box_batch(rng: np.random.Generator, L: int, R0: int, p: int, q: int, lo_first: bool,
               degenerate: bool) -> LPBatch:
    """``R0`` random rows, then the bound rows of the first ``q`` of ``p`` variables: ``[I; -I]``
    (the box ``P_u`` and its orthant pieces) or ``[-I; I]`` (the capped dual LP's ``0 <= y <= cap``)."""
    G0 = rng.normal(size=(L, R0, p))
    h0 = rng.normal(size=(L, R0))
    if degenerate and R0 >= 2:
        G0[::5, 1] = G0[::5, 0]  # duplicate rows: tied vertices
        h0[::5, 1] = h0[::5, 0]
        G0[::7, 0] = 0.0
        G0[::13, 0] *= 1e-9
    I = np.zeros((q, p))
    I[:, :q] = np.eye(q)
    lo = -rng.uniform(0.1, 5, (L, q))
    hi = rng.uniform(0.1, 5, (L, q))
    if degenerate:
        lo[::17, 0] = 0.0  # an orthant piece: a bound at zero
        hi[::19, 0] = lo[::19, 0]  # a flat box
    pat, hb = ((np.concatenate([-I, I]), np.concatenate([-lo, hi], 1)) if lo_first else
               (np.concatenate([I, -I]), np.concatenate([hi, -lo], 1)))
    c = rng.normal(size=(L, p))
    if degenerate:
        c[::11] = 0.0
        c[::23, 0] = 0.0
    return LPBatch(c, np.concatenate([G0, np.broadcast_to(pat, (L, 2 * q, p))], 1), np.concatenate([h0, hb], 1))


@pytest.mark.parametrize("R0,p,q,lo_first", [(0, 3, 3, False), (2, 3, 3, False), (3, 3, 3, False), (1, 4, 4, False),
                                             (3, 4, 4, False), (4, 4, 4, False), (2, 3, 2, False), (6, 3, 2, False),
                                             (4, 3, 2, True), (4, 4, 3, True)])
@pytest.mark.parametrize("degenerate", [False, True])
def test_box_kernel_equals_general_enumeration(R0: int, p: int, q: int, lo_first: bool, degenerate: bool) -> None:
    from prts_verify.reach.lp.enumeration import _box_block

    rng = np.random.default_rng(100 * R0 + 10 * p + q + 1000 * degenerate)
    batch = _box_batch(rng, 1500, R0, p, q, lo_first, degenerate)
    assert _box_block(batch) == (R0, q, lo_first)  # the kernel applies
    fast = EnumerationBackend().solve(batch)
    ref = EnumerationBackend(specialize=False).solve(batch)
    np.testing.assert_array_equal(fast.status, ref.status)
    ok = fast.status == int(LPStatus.OPTIMAL)
    assert ok.any() and np.all(np.isnan(fast.value[~ok]))
    np.testing.assert_allclose(fast.value[ok], ref.value[ok], rtol=1e-9, atol=1e-9)
    same = np.all(fast.active == ref.active, axis=1)
    if not degenerate:
        assert same.all()
    else:
        # tied optima (a zero objective entry, duplicate rows): the two paths round the tied
        # objectives differently, so either vertex may win -- it must be feasible and optimal
        assert same.mean() > 0.97
        other = ok & ~same
        lhs = np.einsum("lrp,lp->lr", batch.G[other], fast.x[other])
        assert np.all(lhs <= batch.h[other] + 1e-9 * (1 + np.abs(batch.h[other])) + 1e-12)
    np.testing.assert_allclose(fast.x[ok & same], ref.x[ok & same], rtol=1e-8, atol=1e-8)
    if R0 >= 2 and q == p:  # both passes ran: some LPs clearly optimal, some enumerated
        done = EnumerationBackend()._box_kkt(batch.G, batch.h, batch.c, R0, q, lo_first)[0]
        assert 0 < done.sum() < batch.L


def test_box_block_detection() -> None:
    from prts_verify.reach.lp.enumeration import _box_block

    rng = np.random.default_rng(0)
    b = _box_batch(rng, 10, 2, 3, 3, False, False)
    assert _box_block(b) == (2, 3, False)
    G = b.G.copy()
    G[4, -1, 0] = 1e-300  # one LP's bound row is not a unit row: the general path
    assert _box_block(LPBatch(b.c, G, b.h)) is None
