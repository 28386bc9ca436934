"""Identified models' data-driven error bounds hold against the true linearization.

The bound (prts_verify.dynamics.data_bounds) claims |A* - A| <= E_A, |B* - B| <= E_B and
|f(x_e) - A x_e - c| <= E_c for the exact centre linearization (A*, B*, f(x_e)). The truth is
known here to within its own rigorous float enclosure (ControlAffineSystem.linearize), so a
violation must exceed both radii together: nothing is loosened.
"""

from __future__ import annotations

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from prts_verify.dynamics.data_bounds import identification_enclosure
from prts_verify.dynamics.random_systems import random_system
from prts_verify.dynamics.sysid import identify
from prts_verify.envs.ode_world import ODEWorld


def _cell(center: np.ndarray, half: float) -> tuple[np.ndarray, np.ndarray]:
    n = center.shape[0]
    H = np.vstack([np.eye(n), -np.eye(n)])
    return H, np.r_[center + half, -(center - half)]


def _check_contains(ident, system, L_df: float, L_g: float, eps) -> bool:
    m = ident.model
    db = identification_enclosure(ident.X, ident.U, ident.Xdot, ident.center, m.A, m.B, m.c, L_df=L_df, L_g=L_g,
                                  velocity_error=eps, bilinear=ident.bilinear)
    if db.enclosure is None:
        return False
    lin = system.linearize(ident.center)
    le = lin.enclosure
    e = db.enclosure
    c_loc_true = lin.A @ ident.center + lin.c  # = f(x_e) up to lin's own E_c
    assert np.all(np.abs(lin.A - m.A) <= e.E_A + le.E_A), (np.abs(lin.A - m.A), e.E_A)
    assert np.all(np.abs(lin.B - m.B) <= e.E_B + le.E_B), (np.abs(lin.B - m.B), e.E_B)
    assert np.all(np.abs(c_loc_true - (m.A @ ident.center + m.c)) <= e.E_c + le.E_c + 1e-12 * (1 + np.abs(c_loc_true)))
    return True


@settings(max_examples=12)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 3), m=st.integers(1, 2),
       half=st.sampled_from([0.25, 0.5, 1.0]), u_scale=st.sampled_from([0.5, 2.0]),
       bilinear=st.booleans())
# found by this test: an early running fit with a nearly singular B steered with inputs of 2e5
# (no control bounds to clip them) and the world diverged inside identify
@example(seed=513, n=2, m=2, half=0.25, u_scale=0.5, bilinear=False)
def test_the_bound_contains_the_true_linearization(seed: int, n: int, m: int, half: float, u_scale: float,
                                                   bilinear: bool) -> None:
    rng = np.random.default_rng(seed)
    system, L_df, L_g = random_system(rng, n, m)
    center = rng.uniform(-2, 2, size=n)
    world = ODEWorld(system, domain=(center - 50, center + 50))
    world.reset(center + rng.uniform(-half, half, size=n) * 0.8)
    ident = identify(world, center=center, samples=4 * (n + m + 1 + n * m), dt=0.01, u_scale=u_scale,
                     seed=seed, cell=_cell(center, half), bilinear=bilinear)
    eps = world.velocity_errors(ident.X, ident.U, ident.Xdot)
    assert eps is not None and np.all(eps >= 0) and np.all(eps < 1e-9)
    _check_contains(ident, system, L_df, L_g, eps)


@settings(max_examples=6)
@given(seed=st.integers(0, 10_000), ridge=st.sampled_from([0.1, 1.0, 10.0]))
def test_a_ridge_fit_is_bounded_with_its_measured_bias(seed: int, ridge: float) -> None:
    """A ridge pulls A toward 0: the bound sees how far from least squares the numbers are."""
    rng = np.random.default_rng(seed)
    system, L_df, L_g = random_system(rng, 2, 1)
    center = rng.uniform(-2, 2, size=2)
    world = ODEWorld(system, domain=(center - 50, center + 50))
    world.reset(center)
    ident = identify(world, center=center, samples=40, dt=0.01, u_scale=1.0, seed=seed, cell=_cell(center, 0.5),
                     ridge=ridge)
    eps = world.velocity_errors(ident.X, ident.U, ident.Xdot)
    assert _check_contains(ident, system, L_df, L_g, eps)
