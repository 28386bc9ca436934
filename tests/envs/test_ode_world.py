"""Tests specific to the ODE world: accuracy against closed forms, exits, noise, errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from prts_verify.envs.ode_world import ODEWorld, active_rows, exit_row
from prts_verify.errors import DimensionError, NonFiniteError, PrtsError, SimulationDivergedError
from prts_verify.numeric import SIM_EVENT_TOL
from tests.envs.systems import BlowUp, Linear, NaNBeyond, PaperSystem
from tests.envs.test_conformance import box

DOMAIN = ([-10.0, -10.0], [10.0, 10.0])
LIN = Linear([[-0.3, 1.0], [-1.0, -0.3]], [[1.0, 0.0], [0.5, 1.0]])


def paper_world(**kw):
    return ODEWorld(PaperSystem(), domain=DOMAIN, **kw)


def test_step_matches_the_closed_form_of_a_linear_system():
    w = ODEWorld(LIN, domain=DOMAIN)
    x0, u = np.array([1.0, -2.0]), np.array([0.3, -0.7])
    w.reset(x0)
    x = x0
    for _ in range(5):
        res = w.step(u, 0.37)
        x = LIN.solution(x, u, 0.37)
        np.testing.assert_allclose(res.x, x, rtol=1e-9, atol=1e-10)
        # noise-free velocity is exactly the model's at the end state
        np.testing.assert_array_equal(res.xdot, LIN.f(res.x) + LIN.g(res.x) @ u)


def test_rk45_also_accurate():
    w = ODEWorld(LIN, domain=DOMAIN, method="RK45")
    w.reset([1.0, 0.0])
    np.testing.assert_allclose(w.step([0.0, 0.0], 1.0).x, LIN.solution([1.0, 0.0], [0.0, 0.0], 1.0), rtol=1e-8)


def test_measurement_noise_is_gaussian_with_the_given_std():
    w = paper_world(noise=0.01)
    w.reset([0.5, 0.5], seed=11)
    u = np.array([4.0, 4.0])
    errs = []
    for _ in range(400):
        r = w.step(u, 0.001)
        errs.append(r.xdot - (PaperSystem().f(r.x) + PaperSystem().g(r.x) @ u))
    errs = np.array(errs)
    assert abs(errs.mean()) < 0.003  # 5 sigma of the mean of 800 draws
    assert errs.std() == pytest.approx(0.01, rel=0.15)


def test_paper_example_exits_through_the_intended_facet():
    # cell [0, 1]^2; u1 = 5 beats the drift -4.5 +- 0.5 along x1, u2 = 4.5 about cancels it
    w = paper_world()
    w.reset([0.5, 0.5])
    H, h = box([0.0, 0.0], [1.0, 1.0])
    roll = w.run_feedback(lambda x: np.array([5.0, 4.5]), t_max=20.0, region=(H, h), record_dt=0.05)
    assert roll.reason == "exited" and roll.exited
    assert exit_row(H, h, roll.final_state) == 1 == roll.exit_row  # +x1
    assert abs(roll.final_state[0] - 1.0) <= SIM_EVENT_TOL
    # samples every record_dt from the start, then the located exit
    np.testing.assert_allclose(np.diff(roll.t[:-1]), 0.05, rtol=1e-9)
    assert 0 < roll.t[-1] - roll.t[-2] <= 0.05


def test_exit_time_agrees_with_the_closed_form():
    # linear system along x1 only: x1' = -x1 + u, u = 2: x1(t) = 2 - 1.5 e^{-t}; leaves x1 <= 1 at ln 1.5
    lin = Linear([[-1.0, 0.0], [0.0, -1.0]], [[1.0], [0.0]])
    w = ODEWorld(lin, domain=DOMAIN)
    w.reset([0.5, 0.0])
    roll = w.run_feedback(lambda x: np.array([2.0]), t_max=5.0, region=box([-1.0, -1.0], [1.0, 1.0]))
    assert roll.t[-1] == pytest.approx(math.log(1.5), abs=1e-9)


def test_time_continues_across_steps_and_runs():
    w = paper_world()
    w.reset([0.5, 0.5])
    w.step([0.0, 0.0], 0.01)
    roll = w.run_feedback(lambda x: np.array([5.0, 4.5]), t_max=20.0, region=box([-1.0, 0.0], [1.0, 1.0]))
    assert roll.t[0] == pytest.approx(0.01) and w.time == roll.t[-1]


def test_leaving_the_domain_is_reported():
    w = paper_world()
    w.reset([9.5, 0.0])
    roll = w.run_feedback(lambda x: np.array([6.0, 4.5]), t_max=20.0, region=box([-20.0, -20.0], [20.0, 20.0]))
    assert roll.reason == "left_domain" and not roll.exited and roll.exit_row is None
    assert roll.final_state[0] == pytest.approx(10.0, abs=SIM_EVENT_TOL)


def test_region_facet_on_the_domain_boundary_reports_both():
    w = paper_world()
    w.reset([9.5, 0.5])
    roll = w.run_feedback(lambda x: np.array([6.0, 4.5]), t_max=20.0, region=box([9.0, 0.0], [10.0, 1.0]))
    assert roll.exited and roll.reason == "left_domain" and roll.exit_row == 1


def test_start_on_the_entry_facet_moving_inwards_runs_on():
    w = paper_world()
    H, h = box([0.0, 0.0], [1.0, 1.0])
    w.reset([0.0, 0.5])  # exactly on the -x1 facet, moving +x1
    roll = w.run_feedback(lambda x: np.array([6.0, 4.5]), t_max=20.0, region=(H, h))
    assert roll.exited and roll.exit_row == 1 and roll.duration > 0.5


def test_start_a_hair_past_a_facet_still_sees_its_crossing():
    w = paper_world()
    H, h = box([0.0, 0.0], [1.0, 1.0])
    w.reset([1.0 + 1e-12, 0.5])  # within SIM_EVENT_TOL outside +x1, moving further out
    roll = w.run_feedback(lambda x: np.array([6.0, 4.5]), t_max=20.0, region=(H, h))
    assert roll.exited and roll.reason == "exited" and roll.duration < 1e-6
    assert exit_row(H, h, roll.final_state) == 1 == roll.exit_row


def test_start_clearly_outside_ends_at_once():
    w = paper_world()
    w.reset([1.5, 0.5])
    H, h = box([0.0, 0.0], [1.0, 1.0])
    roll = w.run_feedback(lambda x: np.array([6.0, 4.5]), t_max=20.0, region=(H, h))
    assert roll.exited and roll.reason == "exited" and roll.t.size == 1 and roll.duration == 0.0
    assert roll.exit_row == 1
    w.reset([10.5, 0.5])
    roll = w.run_feedback(lambda x: np.array([6.0, 4.5]), t_max=20.0, region=box([-20, -20], [20, 20]))
    assert not roll.exited and roll.reason == "left_domain"


def test_exit_row_and_active_rows():
    H, h = box([0.0, 0.0], [1.0, 1.0])
    assert exit_row(H, h, [0.5, 0.5]) is None
    assert exit_row(H, h, [1.0, 0.5]) == 1
    assert exit_row(H, h, [0.5, -1e-12]) == 2
    assert exit_row(H, h, [0.5, 1.0 - 1e-3], tol=1e-2) == 3
    assert active_rows(H, h, [1.0, 1.0]) == (1, 3)
    assert active_rows(H, h, [0.5, 0.5]) == ()
    with pytest.raises(DimensionError):
        exit_row(H, h, [0.5])
    with pytest.raises(DimensionError):
        exit_row(H[:, :1], h, [0.5, 0.5])


def test_divergence_by_speed_limit_and_by_integrator_failure():
    w = ODEWorld(BlowUp(), domain=([-1e6], [1e6]))
    w.reset([1.0])
    with pytest.raises(SimulationDivergedError, match="max_speed"):
        w.step([0.0], 2.0)
    w = ODEWorld(BlowUp(), domain=([-1e6], [1e6]), max_speed=math.inf)
    w.reset([1.0])
    with pytest.raises(SimulationDivergedError):
        w.step([0.0], 2.0)


def test_divergence_in_a_closed_loop_run():
    w = ODEWorld(BlowUp(), domain=([-1e300], [1e300]))
    w.reset([1.0])
    with pytest.raises(SimulationDivergedError):
        w.run_feedback(lambda x: np.zeros(1), t_max=5.0, region=(np.array([[1.0]]), np.array([1e300])))


def test_non_finite_model_values_count_as_divergence():
    w = ODEWorld(NaNBeyond(), domain=([-10.0], [10.0]))
    w.reset([0.0])
    with pytest.raises(SimulationDivergedError, match="non-finite"):
        w.step([0.0], 5.0)


def test_construction_errors():
    with pytest.raises(DimensionError, match="n, m"):
        ODEWorld(object(), domain=DOMAIN)
    with pytest.raises(DimensionError, match="domain"):
        ODEWorld(PaperSystem(), domain=([0.0], [1.0]))
    with pytest.raises(DimensionError, match="lower < upper"):
        ODEWorld(PaperSystem(), domain=([0.0, 1.0], [1.0, 1.0]))
    with pytest.raises(NonFiniteError):
        ODEWorld(PaperSystem(), domain=([0.0, np.nan], [1.0, 1.0]))
    with pytest.raises(DimensionError, match="noise"):
        paper_world(noise=-1.0)
    with pytest.raises(DimensionError, match="method"):
        paper_world(method="Euler")
    with pytest.raises(DimensionError, match="rtol"):
        paper_world(rtol=0.0)

    class WrongG(PaperSystem):
        m = 3

    with pytest.raises(DimensionError, match="shape"):
        ODEWorld(WrongG(), domain=DOMAIN)


def test_step_before_reset_raises():
    with pytest.raises(PrtsError, match="reset"):
        paper_world().step([0.0, 0.0], 0.1)


def test_state_is_a_read_only_copy():
    w = paper_world()
    w.reset([0.5, 0.5])
    with pytest.raises(ValueError):
        w.state[0] = 3.0
    r = w.step([0.0, 0.0], 0.1)
    with pytest.raises(ValueError):
        r.x[0] = 3.0


def test_millisecond_steps_take_the_embedded_step_and_match_solve_ivp():
    """Algorithm 2's 1 ms steps run one Dormand-Prince 5(4) step under the world's tolerances
    (solve_ivp's set-up cost more than the integration): same states as DOP853 to ~1e-13."""
    from prts_verify.problems import builtin_problem

    system = builtin_problem("paper").system()
    fast, ref = ODEWorld(system, domain=DOMAIN), ODEWorld(system, domain=DOMAIN)
    ref._dopri_step = lambda u, dt: None  # the reference: solve_ivp for every step
    rng = np.random.default_rng(3)
    x0 = np.array([-3.3, 2.1])
    fast.reset(x0)
    ref.reset(x0)
    for _ in range(200):
        u = rng.uniform(-5, 5, size=2)
        a, b = fast.step(u, 1e-3), ref.step(u, 1e-3)
        np.testing.assert_allclose(a.x, b.x, rtol=0, atol=1e-12)
        np.testing.assert_allclose(a.xdot, b.xdot, rtol=0, atol=1e-10)
    assert fast._dopri_step(np.zeros(2), 1e-3) is not None


def test_a_long_step_fails_the_embedded_error_test_and_stays_accurate():
    """A step too long for one 5(4) step goes to solve_ivp (the error test), not through."""
    import sympy as sp

    from prts_verify.dynamics.system import ControlAffineSystem

    x1, x2, u1, u2 = sp.symbols("x1 x2 u1 u2", real=True)
    A, B = np.array(LIN.A), np.array(LIN.B)
    f = [sum(sp.nsimplify(A[i, j]) * s for j, s in enumerate((x1, x2))) for i in range(2)]
    g = [[sp.nsimplify(B[i, j]) for j in range(2)] for i in range(2)]
    w = ODEWorld(ControlAffineSystem([x1, x2], [u1, u2], f, g, name="lin"), domain=DOMAIN)
    x0, u = np.array([1.0, -2.0]), np.array([0.3, -0.7])
    w.reset(x0)
    assert w._dopri_step(u, 0.37) is None
    np.testing.assert_allclose(w.step(u, 0.37).x, LIN.solution(x0, u, 0.37), rtol=1e-9, atol=1e-10)
