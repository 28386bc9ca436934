"""The MuJoCo terrain world with the servo robot: protocol, determinism, terrain, identification,
robustness. (The rover, the default robot, has its own tests in ``test_rover.py``.)"""

from __future__ import annotations

import numpy as np
import pytest

from prts_verify.envs.base import Environment, Rollout, StepResult
from prts_verify.envs.mujoco_world import (
    MuJoCoWorld,
    RenderResult,
    estimate_lipschitz,
    identify_local,
    paper_drift,
)
from prts_verify.envs.settings import RobotKind, RobotSettings, TerrainSettings
from prts_verify.envs.terrain import Bump, FrictionPatch
from prts_verify.errors import DimensionError, IdentificationError, NonFiniteError, SimulationDivergedError

pytestmark = pytest.mark.mujoco

LO, HI = np.array([-10.0, -10.0]), np.array([10.0, 10.0])
EVERYWHERE = (np.vstack([np.eye(2), -np.eye(2)]), np.full(4, 100.0))


_TERRAIN_KEYS = set(TerrainSettings.__dataclass_fields__)
_ROBOT_KEYS = set(RobotSettings.__dataclass_fields__) - {"kind"}


def servo_world(lower=LO, upper=HI, **kw):
    """The servo robot (the world before the rover), terrain and robot keywords given flat."""
    # the terrain of the servo world's era, which these tests were written against
    terrain = dict(bump_height=0.5, base_friction=0.3, friction_range=(0.05, 0.8))
    terrain.update({k: kw.pop(k) for k in list(kw) if k in _TERRAIN_KEYS})
    robot = {k: kw.pop(k) for k in list(kw) if k in _ROBOT_KEYS}
    return MuJoCoWorld(
        lower, upper, terrain=TerrainSettings(**terrain), robot=RobotSettings(kind=RobotKind.SERVO, **robot), **kw
    )


def box_region(lo, hi):
    return np.vstack([np.eye(2), -np.eye(2)]), np.concatenate([np.asarray(hi, float), -np.asarray(lo, float)])


def _diverge():
    w = servo_world(LO, HI, servo_rate=1e7, bump_height=0.0)
    w.reset(np.zeros(2))
    w.step(np.array([1.0, 0.0]), 0.1)


#: The MuJoCo world's case in tests/envs/test_conformance.py (WorldCase keyword arguments):
#: the paper's current with a command that nets about +0.5 m/s along x1 and x2, as for the
#: ODE world; the run stops within one physics step (<= 5 m/s * 2 ms) of the boundary.
CONFORMANCE = dict(
    make=lambda noise: servo_world(LO, HI, seed=0, drift="paper", velocity_noise=noise),
    x0=np.array([0.5, 0.5]),
    u=np.array([1.0, -2.0]),
    dt=0.1,
    region=box_region((0.0, 0.0), (1.0, 1.0)),
    policy=lambda x: np.array([5.0, 5.0 - 0.5 * x[0]]),
    t_max=10.0,
    t_short=0.2,
    boundary_tol=0.02,
    diverge=_diverge,
)


@pytest.fixture(scope="module")
def world():
    return servo_world(LO, HI, seed=0)


@pytest.fixture(scope="module")
def two_cells():
    """Flat slippery ground around (-5, -5); a bump with a high-friction patch at (5, 5)."""
    return servo_world(
        LO,
        HI,
        bumps=[Bump((5.0, 5.0), 1.0, 1.5)],
        friction_patches=[FrictionPatch((2.0, 2.0), (9.0, 9.0), 0.9)],
        base_friction=0.05,
    )


# ---------------------------------------------------------------- protocol
def test_conforms_to_environment_protocol(world):
    assert isinstance(world, Environment)
    assert (world.state_dim, world.control_dim) == (2, 2)
    obs = world.reset(np.array([1.0, -2.0]))
    assert obs.t == 0.0 and world.time == 0.0
    np.testing.assert_array_equal(obs.x, [1.0, -2.0])
    r = world.step(np.array([1.0, 0.0]), 0.1)
    assert isinstance(r, StepResult)
    assert r.x.shape == (2,) and r.xdot.shape == (2,) and r.u.shape == (2,)
    assert r.t == pytest.approx(0.1)
    assert r.x[0] > 1.05  # it moved along +x1


def test_reset_puts_robot_on_surface_at_rest(world):
    world.reset(np.array([3.0, 4.0]))
    info = world.terrain_info()
    z = float(world._data.qpos[2])
    # resting on the surface: on a slope s the centre sits r (sqrt(1 + s^2) - 1) above the
    # point one radius over the surface straight below it
    slope = float(np.linalg.norm(world._terrain.slope_at(3.0, 4.0)))
    clearance = z - world._radius - generate_height(info, 3.0, 4.0)
    assert abs(clearance - world._radius * (np.hypot(1.0, slope) - 1.0)) < 0.02
    np.testing.assert_allclose(world._data.qvel, 0.0, atol=1e-12)


def generate_height(info, x, y):
    from scipy.interpolate import RegularGridInterpolator

    return float(RegularGridInterpolator((info.ys, info.xs), info.heights)([y, x])[0])


def test_same_seed_gives_bitwise_identical_rollouts():
    def run(w):
        w.reset(np.array([2.0, -3.0]), seed=5)
        steps = [w.step(np.array([1.5, -0.5]), 0.05).x for _ in range(6)]
        ro = w.run_feedback(lambda x: -0.8 * (x - np.array([4.0, -1.0])), t_max=0.8, region=EVERYWHERE)
        return np.array(steps), ro

    a = servo_world(LO, HI, seed=3, drift="paper", velocity_noise=0.01)
    b = servo_world(LO, HI, seed=3, drift="paper", velocity_noise=0.01)
    sa, ra = run(a)
    sb, rb = run(b)
    assert np.array_equal(sa, sb)
    assert np.array_equal(ra.x, rb.x) and np.array_equal(ra.u, rb.u) and np.array_equal(ra.t, rb.t)
    assert a.mjcf == b.mjcf
    # replaying in the same world after a reset is identical too
    sa2, ra2 = run(a)
    assert np.array_equal(sa, sa2) and np.array_equal(ra.x, ra2.x)


def test_different_seeds_give_different_terrains():
    a = servo_world(LO, HI, seed=1).terrain_info()
    b = servo_world(LO, HI, seed=2).terrain_info()
    assert a.heights.shape == b.heights.shape
    assert np.max(np.abs(a.heights - b.heights)) > 0.1
    assert not np.array_equal(a.friction, b.friction)


def test_terrain_info_is_read_only_and_covers_domain(world):
    info = world.terrain_info()
    assert info.extent[0] < LO[0] and info.extent[1] > HI[0]
    assert info.heights.shape == (len(info.ys), len(info.xs))
    assert info.friction.shape == (len(info.tile_edges_y) - 1, len(info.tile_edges_x) - 1)
    with pytest.raises(ValueError):
        info.heights[0, 0] = 1.0


def test_mjcf_heights_match_terrain(world):
    """The hfield MuJoCo collides with is the terrain we report (ray cast from above)."""
    import mujoco

    info = world.terrain_info()
    m = mujoco.MjModel.from_xml_string(world.mjcf)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    robot = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "robot")
    for i, j in [(10, 17), (100, 53), (150, 150)]:
        x, y = info.xs[j], info.ys[i]
        dist = mujoco.mj_ray(m, d, np.array([x, y, 50.0]), np.array([0, 0, -1.0]), None, True, robot, np.zeros(1, np.int32))
        assert 50.0 - dist == pytest.approx(info.heights[i, j], abs=1e-4)


# ---------------------------------------------------------------- physics that matters
def test_paper_drift_acts_as_a_current():
    w = servo_world(LO, HI, seed=0, bump_height=0.0, friction_patches=0, base_friction=0.05, drift="paper")
    w.reset(np.array([8.5, -8.5]))
    r = w.step(np.zeros(2), 0.2)
    # drag mu m g / k_v = 0.05 * 9.81 / 50 ~ 0.01 m/s, plus the contact jitter
    np.testing.assert_allclose(r.xdot, paper_drift(r.x), atol=0.08)


def test_identified_model_fits_inside_flat_cell(two_cells):
    fit = identify_local(two_cells, (-5.5, -5.5), u_nominal=(2.0, 1.0), seed=1)
    assert fit.residual_rms < 0.01
    np.testing.assert_allclose(fit.A, 0.0, atol=0.02)
    np.testing.assert_allclose(fit.B, np.eye(2), atol=0.03)
    assert fit.condition < 100


def _servo_steady_state(bump, x0, mu, u, servo_rate=50.0, g=9.81):
    """The servo robot's local model from its physics, the thresholds' source (docs/mujoco_world.md).

    In steady state the servo force balances the slope and Coulomb friction,
    ``k (u - v) = g grad h(x) + mu g v / |v|`` (per unit mass, ``k = servo_rate``), so about a
    command ``u`` (``v ~ u``) the local affine model ``xdot ~ A (x - x0) + B u + c0`` is
    ``A = -(g/k) Hess h(x0)``, ``B = I - (mu g / (k |u|)) (I - u u^T / |u|^2)``,
    ``c0 = -(g/k) grad h(x0) - (mu g / k) u / |u|``, for the Gaussian bump ``h`` of ``bump``.
    """
    x0, u = np.asarray(x0, float), np.asarray(u, float)
    p = x0 - np.asarray(bump.center, float)
    w2 = bump.width**2
    e = bump.height * np.exp(-(p @ p) / (2 * w2))
    grad = -e * p / w2
    hess = e * (np.outer(p, p) / w2**2 - np.eye(2) / w2)
    uhat = u / np.linalg.norm(u)
    A = -(g / servo_rate) * hess
    B = np.eye(2) - mu * g / (servo_rate * np.linalg.norm(u)) * (np.eye(2) - np.outer(uhat, uhat))
    c0 = -(g / servo_rate) * grad - (mu * g / servo_rate) * uhat
    return A, B, c0


_BUMP = Bump((5.0, 5.0), 1.0, 1.5)


def test_models_differ_between_flat_slippery_and_sloped_rough_cells(two_cells):
    # Uphill drag and the patch's friction (0.9 against 0.05) slow the robot: the physics
    # predicts the offset and gain differences below; the fit must show at least half of each.
    # (A is not compared here: under mu = 0.9 the Coulomb term is far from affine in u over the
    # commands' spread, and its residual leaks into A -- 0.09 to 0.36 of error over seeds 1-4,
    # against the bump's curvature of 0.078; the next test isolates the curvature.)
    u = (2.0, 1.0)
    flat = identify_local(two_cells, (-5.5, -5.5), u_nominal=u, seed=1)
    rough = identify_local(two_cells, (4.5, 4.5), u_nominal=u, seed=1)
    _, B_f, c_f = _servo_steady_state(Bump((0.0, 0.0), 0.0, 1.0), (-5.5, -5.5), 0.05, u)
    _, B_r, c_r = _servo_steady_state(_BUMP, (4.5, 4.5), 0.9, u)
    assert np.linalg.norm(rough.c0 - flat.c0) > 0.5 * np.linalg.norm(c_r - c_f)  # 0.5 * 0.22
    assert np.linalg.norm(rough.B - flat.B, 2) > 0.5 * np.linalg.norm(B_r - B_f, 2)  # 0.5 * 0.075


def test_the_identified_A_is_the_bump_curvature_on_firm_ground():
    # With little friction (0.05 everywhere) the motion is affine in u and the state dependence
    # is the slope's: A = -(g/k) Hess h, 0.078 in norm at (4.5, 4.5), and 0 on flat ground. The
    # fit from 30 samples in a 0.25 box comes within 6-34 % of it (seeds 1-5); allowed: 50 %.
    w = servo_world(LO, HI, bumps=[_BUMP], friction_patches=0, base_friction=0.05)
    A_pred, _, _ = _servo_steady_state(_BUMP, (4.5, 4.5), 0.05, (2.0, 1.0))
    rough = identify_local(w, (4.5, 4.5), u_nominal=(2.0, 1.0), seed=1)
    flat = identify_local(w, (-5.5, -5.5), u_nominal=(2.0, 1.0), seed=1)
    scale = np.linalg.norm(A_pred, 2)
    assert np.linalg.norm(rough.A - A_pred, 2) < 0.5 * scale
    assert np.linalg.norm(flat.A, 2) < 0.1 * scale  # measured 0.0015-0.003


def test_friction_slows_motion_as_documented():
    """Steady speed on flat ground is u - mu g / servo_rate (Coulomb drag against the servo)."""
    mu, u = 0.6, 2.0
    w = servo_world(LO, HI, bump_height=0.0, friction_patches=0, base_friction=mu)
    w.reset(np.array([-5.0, 0.0]))
    v = np.mean([w.step(np.array([u, 0.0]), 0.02).xdot[0] for _ in range(40)][10:])
    assert v == pytest.approx(u - mu * 9.81 / 50.0, abs=0.02)


def test_identification_rejects_unexcited_data(two_cells):
    with pytest.raises(IdentificationError, match="rank deficient"):
        identify_local(two_cells, (-5.5, -5.5), u_nominal=(2.0, 1.0), u_spread=0.0)


def test_estimate_lipschitz_and_safety_factor(two_cells):
    est = estimate_lipschitz(two_cells, (-8, -8), (8, 8), grid=(2, 2), samples=12, u_nominal=(2.0, 1.0))
    assert est.points.shape == (4, 2) and len(est.fits) == 4
    assert np.isfinite(est.L_df) and est.L_df > 0 and np.isfinite(est.L_g) and est.L_g > 0
    L_df2, L_g2 = est.with_safety(3.0)
    assert (L_df2, L_g2) == (3.0 * est.L_df, 3.0 * est.L_g)
    with pytest.raises(DimensionError, match="factor"):
        est.with_safety(0.5)
    with pytest.raises(DimensionError, match="grid"):
        estimate_lipschitz(two_cells, (-8, -8), (8, 8), grid=(1, 1))


# ---------------------------------------------------------------- closed loop and end reasons
def test_proportional_policy_reaches_nearby_point(world):
    goal = np.array([1.0, 1.0])
    world.reset(np.zeros(2))
    ro = world.run_feedback(lambda x: np.clip(3.0 * (goal - x), -5, 5), t_max=3.0, region=EVERYWHERE)
    assert isinstance(ro, Rollout)
    assert ro.reason == "time" and not ro.exited
    assert np.linalg.norm(ro.final_state - goal) < 0.1
    assert ro.t[0] == 0.0 and ro.t[-1] == pytest.approx(3.0)
    assert ro.x.shape == (len(ro.t), 2) and ro.u.shape == (len(ro.t), 2)


def test_leaving_region_is_reported(world):
    world.reset(np.array([0.5, 0.5]))
    H, h = box_region((0, 0), (1, 1))
    ro = world.run_feedback(lambda x: np.array([2.0, 0.0]), t_max=5.0, region=(H, h))
    assert ro.reason == "exited" and ro.exited and ro.exit_row == 0  # row 0 is +x1
    # stopped within one physics step (2 m/s * 2 ms) past the facet
    assert 1.0 < ro.final_state[0] < 1.0 + 2.0 * 0.002 * 1.05 and ro.duration < 0.5


def test_driving_off_the_edge_is_left_domain(world):
    world.reset(np.array([9.0, 0.0]))
    ro = world.run_feedback(lambda x: np.array([5.0, 0.0]), t_max=5.0, region=EVERYWHERE)
    assert ro.reason == "left_domain"
    assert ro.final_state[0] > 10.0
    assert not ro.exited  # the (huge) region still contains it


def test_tiny_command_on_rough_ground_is_stuck():
    w = servo_world(LO, HI, bump_height=0.0, friction_patches=0, base_friction=1.0)
    w.reset(np.zeros(2))
    # stiction: 0.15 m/s asked, mu g / servo_rate = 0.196 m/s of drag available
    ro = w.run_feedback(lambda x: np.array([0.15, 0.0]), t_max=5.0, region=EVERYWHERE)
    assert ro.reason == "stuck"
    assert ro.duration < 2.0
    assert np.linalg.norm(ro.final_state) < 0.02


def test_launch_over_a_sharp_bump_is_fell():
    w = servo_world(LO, HI, bumps=[Bump((0.0, 0.0), 1.5, 0.6)], friction_patches=0, base_friction=0.05)
    w.reset(np.array([-3.0, 0.0]))
    ro = w.run_feedback(lambda x: np.array([8.0, 0.0]), t_max=2.0, region=EVERYWHERE)
    assert ro.reason == "fell"


# ---------------------------------------------------------------- robustness and validation
def test_nan_command_is_a_typed_error(world):
    world.reset(np.zeros(2))
    with pytest.raises(NonFiniteError, match="u"):
        world.step(np.array([np.nan, 0.0]), 0.01)
    with pytest.raises(NonFiniteError, match="policy"):
        world.run_feedback(lambda x: np.array([np.inf, 0.0]), t_max=0.1, region=EVERYWHERE)


def test_absurd_actuator_gain_diverges():
    with pytest.raises(SimulationDivergedError):
        _diverge()


def test_explosive_euler_diverges_via_mujoco_warning_or_speed():
    w = servo_world(LO, HI, servo_rate=1e6, integrator="euler", bump_height=0.0)
    w.reset(np.zeros(2))
    with pytest.raises(SimulationDivergedError):
        w.run_feedback(lambda x: np.array([1.0, 1.0]), t_max=0.5, region=EVERYWHERE)


def test_nonfinite_drift_is_a_typed_error():
    w = servo_world(LO, HI, drift=lambda x: np.array([np.nan, 0.0]))
    with pytest.raises(NonFiniteError, match="not finite"):
        w.step(np.zeros(2), 0.01)


@pytest.mark.parametrize(
    ("call", "err", "match"),
    [
        (lambda w: w.step(np.zeros(3), 0.01), DimensionError, "shape"),
        (lambda w: w.step(np.zeros(2), 0.003), DimensionError, "multiple of the physics step"),
        (lambda w: w.step(np.zeros(2), -0.01), DimensionError, "positive"),
        (lambda w: w.step(np.zeros(2), float("nan")), NonFiniteError, "finite"),
        (lambda w: w.reset(np.array([np.nan, 0.0])), NonFiniteError, "x0"),
        (lambda w: w.reset(np.array([50.0, 0.0])), DimensionError, "outside the terrain"),
        (lambda w: w.run_feedback(lambda x: x, t_max=1.0, region=(np.eye(2), np.zeros(3))), DimensionError, "region"),
        (lambda w: w.run_feedback(lambda x: x, t_max=0.0, region=EVERYWHERE), DimensionError, "t_max"),
        (lambda w: w.run_feedback(lambda x: np.zeros(3), t_max=0.1, region=EVERYWHERE), DimensionError, "policy"),
    ],
)
def test_bad_inputs_raise_typed_errors(world, call, err, match):
    world.reset(np.zeros(2))
    with pytest.raises(err, match=match):
        call(world)


@pytest.mark.parametrize(
    ("kwargs", "err", "match"),
    [
        (dict(lower=[0, 0], upper=[0, 1]), DimensionError, "lower < upper"),
        (dict(lower=[0, 0, 0], upper=[1, 1, 1]), DimensionError, "2-D"),
        (dict(drift="wind"), DimensionError, "drift"),
        (dict(dt_physics=0.0), DimensionError, "dt_physics"),
        (dict(control_dt=0.005), DimensionError, "control_dt"),
        (dict(integrator="leapfrog"), DimensionError, "integrator"),
        (dict(base_friction=-1.0), DimensionError, "base_friction"),
        (dict(servo_rate=float("inf")), NonFiniteError, "servo_rate"),
    ],
)
def test_bad_construction_raises_typed_errors(kwargs, err, match):
    args = dict(lower=LO, upper=HI)
    args.update(kwargs)
    with pytest.raises(err, match=match):
        servo_world(args.pop("lower"), args.pop("upper"), **args)


def test_settings_must_be_settings_objects():
    with pytest.raises(DimensionError, match="TerrainSettings"):
        MuJoCoWorld(LO, HI, terrain={"bump_height": 0.0})
    with pytest.raises(DimensionError, match=r"RobotSettings\.kind"):
        RobotSettings(kind="hovercraft")


def test_render_never_crashes(world):
    world.reset(np.zeros(2))
    res = world.render(width=64, height=48)
    assert isinstance(res, RenderResult)
    if res.image is None:
        assert res.reason and res.backend is None
    else:
        assert res.image.shape == (48, 64, 3) and res.image.dtype == np.uint8
    res2 = world.render(width=32, height=24, backends=("no-such-backend",))
    assert res2.image is None and "no-such-backend" in res2.reason


def test_paper_mission_is_physically_feasible():
    """An oracle policy (knowing the paper's f, g) reaches the paper's target in the world.

    This shows the default scales leave the mission reachable despite terrain and friction.
    """
    from prts_verify.envs.mujoco_world import paper_input_map

    w = servo_world(LO, HI, seed=0, drift="paper", input_map="paper")
    target = np.array([-8.5, 8.5])
    corners = [np.array([a, b], float) for a in (-5, 0, 5) for b in (-5, 0, 5)]

    def oracle(x):
        e = target - x
        if np.linalg.norm(e) < 0.3:
            return np.linalg.solve(paper_input_map(x), -paper_drift(x) + 2.0 * e)
        return max(corners, key=lambda u: e @ (paper_drift(x) + paper_input_map(x) @ u))

    w.reset(np.array([8.5, -8.5]))
    ro = w.run_feedback(oracle, t_max=40.0, region=EVERYWHERE, record_dt=0.5)
    assert np.min(np.linalg.norm(ro.x - target, axis=1)) < 0.3
