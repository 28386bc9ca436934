"""The rover, the default robot of the MuJoCo terrain world: force-limited, so the terrain shows."""

from __future__ import annotations

import numpy as np
import pytest

from prts_verify.envs.mujoco_world import MuJoCoWorld
from prts_verify.envs.settings import DEFAULT_TERRAIN, ROVER, RobotKind, RobotSettings, TerrainSettings
from prts_verify.envs.terrain import Bump, FrictionPatch
from prts_verify.errors import DimensionError, NonFiniteError, SimulationDivergedError

pytestmark = pytest.mark.mujoco

LO, HI = np.array([-10.0, -10.0]), np.array([10.0, 10.0])
EVERYWHERE = (np.vstack([np.eye(2), -np.eye(2)]), np.full(4, 100.0))
FLAT = TerrainSettings(bump_height=0.0, friction_patches=0, base_friction=0.05)
G = 9.81


def _box(lo, hi):
    return np.vstack([np.eye(2), -np.eye(2)]), np.concatenate([np.asarray(hi, float), -np.asarray(lo, float)])


def _diverge():
    # a motor gain that no step size can integrate: the speed limit catches it
    w = MuJoCoWorld(LO, HI, terrain=FLAT, robot=RobotSettings(gain=1e6), max_speed=50.0)
    w.reset(np.zeros(2))
    w.step(np.array([5.0, 0.0]), 0.1)


#: The rover's case in tests/envs/test_conformance.py: from (0.5, 0.5) full command north-east
#: leaves the unit cell in about a second (0.5 m/s on flat ground).
CONFORMANCE = dict(
    make=lambda noise: MuJoCoWorld(LO, HI, seed=0, velocity_noise=noise),
    x0=np.array([0.5, 0.5]),
    u=np.array([5.0, -5.0]),
    dt=0.1,
    region=_box((0.0, 0.0), (1.0, 1.0)),
    policy=lambda x: np.array([5.0, 5.0]),
    t_max=10.0,
    t_short=0.2,
    boundary_tol=0.01,
    diverge=_diverge,
)


def _steady(w, x0, u, t=1.0):
    w.reset(np.asarray(x0, float))
    w.step(np.asarray(u, float), t)  # five time constants and more
    return np.mean([w.step(np.asarray(u, float), 0.02).xdot for _ in range(10)], axis=0)


def test_defaults_are_the_documented_rover():
    assert MuJoCoWorld(LO, HI).robot == ROVER and ROVER.kind is RobotKind.ROVER
    assert ROVER.time_constant == pytest.approx(0.1) and ROVER.top_speed == pytest.approx(0.5)
    assert MuJoCoWorld(LO, HI).terrain_settings == DEFAULT_TERRAIN


def test_flat_ground_speed_is_force_over_damping_minus_rolling_resistance():
    w = MuJoCoWorld(LO, HI, terrain=FLAT)
    for u in (5.0, 3.0):
        v = _steady(w, (-5.0, 0.0), (u, 0.0))
        assert v[0] == pytest.approx(ROVER.gain * u / ROVER.damping - 0.05 * G * ROVER.time_constant, abs=0.01)
        assert abs(v[1]) < 0.005


def test_commands_saturate_at_u_max():
    w = MuJoCoWorld(LO, HI, terrain=FLAT)
    assert _steady(w, (-5.0, 0.0), (50.0, 0.0))[0] == pytest.approx(_steady(w, (-5.0, 0.0), (5.0, 0.0))[0], abs=1e-6)


def test_mud_costs_speed():
    mud = TerrainSettings(bump_height=0.0, friction_patches=[FrictionPatch((-10.0, -10.0), (0.0, 10.0), 0.25)],
                          base_friction=0.05)
    w = MuJoCoWorld(LO, HI, terrain=mud)
    v_mud = _steady(w, (-5.0, 0.0), (5.0, 0.0))[0]
    v_firm = _steady(w, (5.0, 0.0), (5.0, 0.0))[0]
    assert v_firm - v_mud == pytest.approx((0.25 - 0.05) * G * ROVER.time_constant, abs=0.02)
    assert v_mud < 0.6 * v_firm


def test_slope_drifts_downhill_and_a_steep_one_cannot_be_climbed():
    # a long ramp: a wide bump whose flank at x = -4 has slope 0.61 (the motor climbs 0.51 - 0.05)
    hill = TerrainSettings(bumps=[Bump((0.0, 0.0), 4.0, 4.0)], friction_patches=0, base_friction=0.05)
    w = MuJoCoWorld(LO, HI, terrain=hill)
    s = w._terrain.slope_at(-4.0, 0.0)
    assert s[0] > 0.55
    # at rest with no command the robot rolls downhill (-x1)
    v0 = _steady(w, (-4.0, 0.0), (0.0, 0.0), t=0.5)
    assert v0[0] < -0.1
    # full power uphill is not enough: the move east is impossible here
    assert _steady(w, (-4.0, 0.0), (5.0, 0.0), t=0.5)[0] < 0.0
    # downhill the motor adds to gravity
    assert _steady(w, (4.0, 0.0), (5.0, 0.0), t=0.5)[0] > ROVER.top_speed


def test_current_is_an_external_force_and_the_command_map_applies():
    w = MuJoCoWorld(LO, HI, terrain=FLAT, robot=RobotSettings(gain=10.0), drift=lambda x: np.array([0.0, -1.0]))
    v = _steady(w, (0.0, 0.0), (0.0, 0.0))
    assert v[1] == pytest.approx(-1.0 + 0.05 * G * 0.1, abs=0.02)


def test_identical_seeds_identical_runs_and_reasons_are_enums():
    from prts_verify.envs.base import RolloutReason

    a, b = MuJoCoWorld(LO, HI, seed=4), MuJoCoWorld(LO, HI, seed=4)
    ra = (a.reset(np.array([1.0, 2.0])), a.run_feedback(lambda x: np.array([3.0, -2.0]), t_max=2.0, region=EVERYWHERE))[1]
    rb = (b.reset(np.array([1.0, 2.0])), b.run_feedback(lambda x: np.array([3.0, -2.0]), t_max=2.0, region=EVERYWHERE))[1]
    assert np.array_equal(ra.x, rb.x) and ra.reason is RolloutReason.TIME and ra.reason == "time"


def test_stuck_in_a_valley():
    # a deep bowl: from its floor no command climbs out; the run reports stuck
    bowl = TerrainSettings(bumps=[Bump((0.0, 0.0), -3.0, 1.5)], friction_patches=0, base_friction=0.05)
    w = MuJoCoWorld(LO, HI, terrain=bowl)
    w.reset(np.zeros(2))
    ro = w.run_feedback(lambda x: np.array([5.0, 0.0]), t_max=20.0, region=EVERYWHERE)
    assert np.linalg.norm(ro.final_state) < 2.0
    assert ro.reason in ("stuck", "time")


@pytest.mark.parametrize(
    ("kw", "err"),
    [(dict(gain=0.0), DimensionError), (dict(damping=float("nan")), NonFiniteError), (dict(mass=-1.0), DimensionError)],
)
def test_bad_robot_settings(kw, err):
    with pytest.raises(err):
        RobotSettings(**kw)


def test_divergence_is_reported():
    with pytest.raises(SimulationDivergedError):
        _diverge()


def test_finite_difference_model_and_authority_on_flat_ground():
    from prts_verify.envs.probe import control_authority, finite_difference_model

    w = MuJoCoWorld(LO, HI, terrain=FLAT)
    fd = finite_difference_model(w, (0.0, 0.0), (3.0, 0.0))
    # along the motion the gain is gain / damping; across it Coulomb friction shrinks it
    assert fd.B[0, 0] == pytest.approx(ROVER.gain / ROVER.damping, abs=0.01)
    assert 0.0 < fd.B[1, 1] < fd.B[0, 0] and np.abs(fd.A).max() < 0.05
    auth = control_authority(w, [[0.0, 0.0]], [[5.0, 0.0], [-5.0, 0.0]], hold=0.6)
    assert auth.best((1, 0))[0] == pytest.approx(ROVER.top_speed - 0.05 * G * 0.1, abs=0.02)
    assert auth.best((0, 1))[0] == pytest.approx(0.0, abs=0.01)
