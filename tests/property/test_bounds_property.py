"""Hypothesis: the Appendix A bounds (paper and tight), the nonlinear margin and Prop. 1's
implication hold on random systems whose Lipschitz constants are known by construction."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from prts_verify.bounds import difference_bound, nonlinear_margin
from prts_verify.dynamics.random_systems import random_system_batch

TOL = 1e-9  # relative slack for the float evaluation of the exact side


@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(2, 4),
    m=st.integers(1, 4),
    d=st.floats(1e-3, 3.0),
    spread=st.floats(0.0, 10.0),
)
def test_difference_bounds_hold(seed: int, n: int, m: int, d: float, spread: float) -> None:
    rng = np.random.default_rng(seed)
    batch = random_system_batch(rng, 8, n, m)
    x_r = rng.normal(0, spread + 1e-9, size=(8, n))
    direction = rng.normal(size=(8, n))
    x_s = x_r + d * direction / np.linalg.norm(direction, axis=1, keepdims=True)
    V = x_s[:, None] + rng.uniform(-1, 1, size=(8, 5, n))
    X = np.stack([x_r, x_s], 1)
    F, J, G = batch.f(X), batch.grad_f(X), batch.g(X)
    for i in range(8):
        A_r, A_s, B_r, B_s = J[i, 0], J[i, 1], G[i, 0], G[i, 1]
        c_r, c_s = F[i, 0] - A_r @ x_r[i], F[i, 1] - A_s @ x_s[i]
        term = np.linalg.norm((V[i] @ A_s.T + c_s) - (V[i] @ A_r.T + c_r), axis=1)
        slack = 1e-13 * (1 + np.abs(V[i] @ A_s.T + c_s).sum(1) + np.abs(A_r).sum() * np.abs(V[i]).sum(1))
        for kind in ("paper", "tight"):
            b = difference_bound(x_r[i], x_s[i], A_r, batch.L_df[i], batch.L_g[i], bounds=kind)
            assert np.linalg.norm(A_s - A_r, 2) <= b.eps_A * (1 + TOL) + 1e-13 * np.abs(A_r).sum()
            assert np.linalg.norm(B_s - B_r, 2) <= b.eps_B * (1 + TOL) + 1e-13 * np.abs(B_r).sum()
            assert np.linalg.norm(c_s - c_r) <= b.eps_c * (1 + TOL) + slack.max()
            assert np.all(term <= b.delta(V[i]) * (1 + TOL) + slack)


@given(seed=st.integers(0, 2**32 - 1), n=st.integers(2, 4), m=st.integers(1, 4), R=st.floats(0.01, 2.0))
def test_nonlinear_margin_holds(seed: int, n: int, m: int, R: float) -> None:
    rng = np.random.default_rng(seed)
    batch = random_system_batch(rng, 4, n, m)
    x_e = rng.normal(0, 3, size=(4, n))
    w = rng.normal(size=(4, 16, n))
    w *= R * rng.uniform(size=(4, 16, 1)) / np.linalg.norm(w, axis=-1, keepdims=True)
    x = x_e[:, None] + w
    u = rng.uniform(-2, 2, size=(4, 16, m))
    true = batch.velocity(x, u)
    J, G, F = batch.grad_f(x_e[:, None])[:, 0], batch.g(x_e[:, None])[:, 0], batch.f(x_e[:, None])[:, 0]
    lin = F[:, None] + np.einsum("sij,spj->spi", J, x - x_e[:, None]) + np.einsum("sij,spj->spi", G, u)
    err = np.linalg.norm(true - lin, axis=-1)
    for i in range(4):
        rho = nonlinear_margin(R, batch.L_df[i], batch.L_g[i], 2 * np.sqrt(m))
        assert np.all(err[i] <= rho * (1 + TOL) + 1e-12 * (1 + np.abs(true[i]).sum(-1)))
