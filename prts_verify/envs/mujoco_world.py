r"""The MuJoCo terrain world: a robot on seeded bumpy terrain with friction patches.

One of the two modules that import ``mujoco`` (with :mod:`prts_verify.envs.mjcf_world`; an
import-linter contract keeps the rest of the package free of it). Settings are frozen
values (:mod:`prts_verify.envs.settings`); rendering (:mod:`prts_verify.envs.render`), probing
(:mod:`prts_verify.envs.probe`), the closed-loop rollout (:mod:`prts_verify.envs.rollout`) and
the terrain's MJCF text (:mod:`prts_verify.envs.terrain_mjcf`) live in modules of their own.

Physics
-------
The robot is a sphere on three slide joints (``x``, ``y`` horizontal and actuated, ``z``
vertical and free, so it rides the terrain under gravity and contact); contact with the
terrain is Coulomb friction (elliptic cone) with the tile's coefficient.

Rover (the default, :attr:`RobotKind.ROVER`): motor forces ``F = gain * G(x) u_c`` (``u_c``
the command clipped to ``u_max``) against viscous joint damping ``c``, and the optional current
``d(x)`` as the external force ``c d(x)``. In steady state

.. math::  \dot x \approx d(x) + \frac{\mathrm{gain}}{c} G(x) u
           - \frac{m g}{c}\Big(\nabla h(x) + \mu(x)\,\frac{\dot x}{\|\dot x\|}\Big),

so slopes push downhill at ``m g / c`` per unit slope and the motor (at most ``gain u_max``)
cannot climb slopes steeper than about ``gain u_max / (m g) - mu``: the terrain decides which
moves are possible. Servo (:attr:`RobotKind.SERVO`, the earlier world): velocity actuators
``F = k_v (r - v)`` toward ``r = d(x) + G(x) u``, which the stiff servo tracks whatever the
terrain. Friction jumps at tile seams, so ``f`` is only piecewise Lipschitz:
:func:`prts_verify.envs.probe.estimate_lipschitz` measures it.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from prts_verify.envs import rollout
from prts_verify.envs.base import (
    BoxWorld,
    Observation,
    Policy,
    Rollout,
    RolloutReason,
    StatedVelocityBound,
    StepResult,
    positive_number,
)
from prts_verify.envs.mujoco_base import MuJoCoClock
from prts_verify.envs.probe import LipschitzEstimate, LocalFit, estimate_lipschitz, identify_local
from prts_verify.envs.render import RenderResult, render_mjcf
from prts_verify.envs.settings import DEFAULT_TERRAIN, ROVER, RobotKind, RobotSettings, TerrainSettings
from prts_verify.envs.terrain import FrictionPatch, generate_terrain
from prts_verify.envs.terrain_mjcf import _INTEGRATORS, terrain_mjcf
from prts_verify.errors import DimensionError, NonFiniteError, SimulationDivergedError
from prts_verify.numeric import STEP_RTOL

__all__ = [
    "MuJoCoWorld",
    "TerrainInfo",
    "RenderResult",
    "LocalFit",
    "LipschitzEstimate",
    "paper_drift",
    "paper_input_map",
    "identify_local",
    "estimate_lipschitz",
]

Drift = Callable[[np.ndarray], np.ndarray]
InputMap = Callable[[np.ndarray], np.ndarray]

# MuJoCo warnings that mean the state is no longer trustworthy. On a bad qacc MuJoCo resets
# mjData silently and carries on, so the counters are the only reliable trace.
_DIVERGENCE_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADCTRL,
)


_log = logging.getLogger(__name__)

# MuJoCo's default warning sink appends to MUJOCO_LOG.TXT in the working directory; route its
# messages to logging instead, unless the application installed a handler of its own.
if mujoco.get_mju_user_warning() is None:
    mujoco.set_mju_user_warning(lambda msg: _log.warning("MuJoCo: %s", msg))

# Everything mj_step reads: replaying from it reproduces the steps bitwise.
_SNAPSHOT = int(mujoco.mjtState.mjSTATE_INTEGRATION)



def paper_drift(x: np.ndarray) -> np.ndarray:
    """The paper's drift field (Sec. V), used as a velocity current.

    .. math::  f(x) = \\begin{bmatrix} -0.5\\sin(0.1x_1-0.2x_2)-4.5 \\\\
                                      -0.2\\sin(0.3x_1-0.1x_2)-4.5 \\end{bmatrix}
    """
    return np.array(
        [
            -0.5 * math.sin(0.1 * x[0] - 0.2 * x[1]) - 4.5,
            -0.2 * math.sin(0.3 * x[0] - 0.1 * x[1]) - 4.5,
        ]
    )


def paper_input_map(x: np.ndarray) -> np.ndarray:
    """The paper's input matrix (Sec. V), used to map commands to servo targets.

    .. math::  g(x) = \\begin{bmatrix} 1+0.02x_1 & 0.02x_2 \\\\ -0.02x_1 & 1-0.02x_2 \\end{bmatrix}
    """
    return np.array([[1 + 0.02 * x[0], 0.02 * x[1]], [-0.02 * x[0], 1 - 0.02 * x[1]]])


@dataclass(frozen=True, eq=False)
class TerrainInfo:
    """What the world's terrain looks like -- for figures only, never for planning.

    ``heights[i, j]`` is the elevation at ``(xs[j], ys[i])``; ``friction[i, j]`` the
    coefficient of tile ``[tile_edges_x[j], tile_edges_x[j+1]] x [tile_edges_y[i],
    tile_edges_y[i+1]]``; ``extent = (x_min, x_max, y_min, y_max)``; ``lower, upper`` the
    state box. Arrays are read-only.
    """

    heights: np.ndarray
    xs: np.ndarray
    ys: np.ndarray
    friction: np.ndarray
    tile_edges_x: np.ndarray
    tile_edges_y: np.ndarray
    extent: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    patches: tuple[FrictionPatch, ...]


def _vector(value: object, n: int, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (n,):
        raise DimensionError(f"{name}: expected shape ({n},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise NonFiniteError(f"{name}: expected finite entries, got {arr.tolist()}")
    return arr


def _steps_of(duration: float, dt_physics: float, name: str) -> int:
    """Number of physics steps in ``duration``; it must be a positive multiple of the step."""
    d = float(duration)
    if not math.isfinite(d):
        raise NonFiniteError(f"{name} must be finite, got {d!r}")
    if d <= 0:
        raise DimensionError(f"{name} must be positive, got {d!r}")
    k = round(d / dt_physics)
    if k < 1 or abs(k * dt_physics - d) > STEP_RTOL * max(d, dt_physics):
        raise DimensionError(f"{name}={d!r} is not a positive multiple of the physics step {dt_physics!r}")
    return int(k)


class MuJoCoWorld(MuJoCoClock, BoxWorld, StatedVelocityBound):
    """A MuJoCo terrain world implementing the :class:`~prts_verify.envs.base.Environment` protocol.

    State ``x`` is the robot's planar position, control ``u`` its two commands.

    Parameters
    ----------
    lower, upper : (2,) array_like
        The problem's state box (the domain), e.g. ``[-10, -10]`` and ``[10, 10]`` metres.
    seed : int
        Seeds the terrain (bumps and friction patches) and the noise stream.
    terrain : TerrainSettings
        Every terrain parameter (:class:`prts_verify.envs.settings.TerrainSettings`).
    robot : RobotSettings
        The robot: the force-limited rover (default) or the velocity servo.
    drift : callable, ``"paper"`` or None
        Current ``d(x)`` (``"paper"``: :func:`paper_drift`): a force ``damping * d(x)`` on the
        rover, added to the target velocity of the servo.
    input_map : callable, ``"paper"`` or None
        Matrix ``G(x)`` applied to the command (default identity).
    dt_physics : float
        MuJoCo time step in seconds.
    control_dt : float
        Control period of :meth:`run_feedback` and the update period of the drift current
        inside :meth:`step`; a multiple of ``dt_physics``.
    velocity_noise : float
        Standard deviation (m/s) of Gaussian noise on reported velocities (default 0; the
        noise stream is seeded by :meth:`reset`).
    stuck_window, stuck_distance : float
        A run is ``"stuck"`` when over ``stuck_window`` seconds the robot moved less than
        ``stuck_distance`` metres while the commands asked for at least five times that.
    fall_clearance : float
        A run has ``"fell"`` when the sphere is more than this far above the surface (thrown
        off) or sunk below it by more than its radius.
    max_speed : float
        Speeds above this (m/s) are treated as a diverged simulation.
    integrator : str
        MuJoCo integrator name; ``"implicitfast"`` integrates servo and joint damping implicitly.

    Notes
    -----
    The planner must use only :attr:`state`, velocities and :attr:`time`;
    :meth:`terrain_info` exists for figures. See ``docs/mujoco_world.md`` for the choice of
    scales (the paper's mission from ``[8.5, -8.5]`` to ``[-8.5, 8.5]`` against a 4.5 m/s
    current).
    """

    def __init__(
        self,
        lower: object,
        upper: object,
        *,
        seed: int = 0,
        terrain: TerrainSettings = DEFAULT_TERRAIN,
        robot: RobotSettings = ROVER,
        drift: Drift | str | None = None,
        input_map: InputMap | str | None = None,
        dt_physics: float = 0.002,
        control_dt: float = 0.01,
        velocity_noise: float = 0.0,
        stuck_window: float = 1.0,
        stuck_distance: float = 0.02,
        fall_clearance: float = 0.75,
        max_speed: float = 100.0,
        integrator: str = "implicitfast",
    ) -> None:
        if not isinstance(terrain, TerrainSettings):
            raise DimensionError(f"MuJoCoWorld: terrain must be a TerrainSettings, got {type(terrain).__name__}")
        if not isinstance(robot, RobotSettings):
            raise DimensionError(f"MuJoCoWorld: robot must be a RobotSettings, got {type(robot).__name__}")
        self._robot = robot
        self._dt = positive_number(dt_physics, "MuJoCoWorld: dt_physics")
        self._control_steps = _steps_of(control_dt, self._dt, "MuJoCoWorld: control_dt")
        self._radius = robot.radius
        self._mass = robot.mass
        self._stuck_window = positive_number(stuck_window, "MuJoCoWorld: stuck_window")
        self._stuck_distance = positive_number(stuck_distance, "MuJoCoWorld: stuck_distance")
        self._fall_clearance = positive_number(fall_clearance, "MuJoCoWorld: fall_clearance")
        self._max_speed = positive_number(max_speed, "MuJoCoWorld: max_speed")
        noise = float(velocity_noise)
        if not math.isfinite(noise) or noise < 0:
            raise DimensionError(f"MuJoCoWorld: velocity_noise must be finite and >= 0, got {noise!r}")
        self._noise = noise
        if integrator not in _INTEGRATORS:
            raise DimensionError(
                f"MuJoCoWorld: integrator must be one of {sorted(_INTEGRATORS)}, got {integrator!r}"
            )
        self._drift = self._resolve(drift, paper_drift, "drift")
        self._input_map = self._resolve(input_map, paper_input_map, "input_map")
        self._terrain_settings = terrain
        self._terrain = generate_terrain(lower, upper, terrain, seed=seed)
        # a planar robot: the state is its (x, y), the controls its two motor commands
        self._n = self._m = 2
        self._lower = np.asarray(self._terrain.lower, dtype=np.float64)
        self._upper = np.asarray(self._terrain.upper, dtype=np.float64)
        self._xml = terrain_mjcf(self._terrain, self._robot, radius=self._radius, mass=self._mass, dt=self._dt,
                                 integrator=integrator)
        try:
            self._model = mujoco.MjModel.from_xml_string(self._xml)
        except ValueError as e:  # the MJCF compiler reports bad parameters as ValueError
            raise DimensionError(f"MuJoCoWorld: the generated model does not compile: {e}") from e
        self._data = mujoco.MjData(self._model)
        self._rng = np.random.default_rng(seed)
        self._last_u = np.zeros(2)
        self.reset(0.5 * (self._terrain.lower + self._terrain.upper))

    # ------------------------------------------------------------------ construction
    @staticmethod
    def _resolve(value: object, paper: Callable, name: str) -> Callable | None:
        if value is None:
            return None
        if isinstance(value, str):
            if value != "paper":
                raise DimensionError(f"MuJoCoWorld: {name} must be a callable, 'paper' or None, got {value!r}")
            return paper
        if not callable(value):
            raise DimensionError(f"MuJoCoWorld: {name} must be a callable, 'paper' or None, got {type(value).__name__}")
        return value

    # ------------------------------------------------------------------ protocol
    @property
    def state(self) -> np.ndarray:
        """Planar position ``(x, y)`` of the robot (a fresh copy)."""
        return np.array(self._data.qpos[:2], dtype=np.float64)

    @property
    def velocity(self) -> np.ndarray:
        """Planar velocity (noise-free)."""
        return np.array(self._data.qvel[:2], dtype=np.float64)

    @property
    def settling_time(self) -> float:
        """Five time constants of the robot: after this the velocity is within 1 % of steady state."""
        return 5.0 * self._robot.time_constant

    @property
    def robot(self) -> RobotSettings:
        """The terrain robot's settings (rover or servo)."""
        return self._robot

    @property
    def terrain_settings(self) -> TerrainSettings:
        """The terrain's settings (one frozen object)."""
        return self._terrain_settings

    @property
    def mjcf(self) -> str:
        """The generated MJCF (self-contained; ``mujoco.MjModel.from_xml_string`` rebuilds it)."""
        return self._xml

    def reset(self, x0: np.ndarray, *, seed: int | None = None) -> Observation:
        """Place the robot at rest at ``x0`` on the terrain surface, settle it, set time 0.

        ``seed`` reseeds the velocity-noise stream (the only random choice after
        construction; the terrain is fixed by the constructor's ``seed``).

        Raises
        ------
        DimensionError, NonFiniteError
            ``x0`` not a finite 2-vector, or outside the terrain.
        """
        x0 = _vector(x0, 2, "MuJoCoWorld.reset: x0")
        ext = self._terrain.extent
        if not (ext[0] <= x0[0] <= ext[1] and ext[2] <= x0[1] <= ext[3]):
            raise DimensionError(f"MuJoCoWorld.reset: x0={x0.tolist()} is outside the terrain extent {ext.tolist()}")
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        m, d = self._model, self._data
        mujoco.mj_resetData(m, d)
        z0 = self._terrain.height_at(x0[0], x0[1]) + self._radius
        d.qpos[:] = (x0[0], x0[1], z0)
        d.qvel[:] = 0.0
        d.ctrl[:] = 0.0
        # Let the vertical joint find its contact equilibrium with x, y pinned, so the first
        # step starts from rest on the surface rather than from a drop.
        for _ in range(25):
            mujoco.mj_step(m, d)
            d.qpos[:2] = x0
            d.qvel[:2] = 0.0
        d.qvel[2] = 0.0
        d.time = 0.0
        mujoco.mj_forward(m, d)
        self._check_divergence("reset")
        self._last_u = np.zeros(2)
        return Observation(t=0.0, x=self.state, xdot=self._measured_velocity())

    def step(self, u: np.ndarray, dt: float) -> StepResult:
        """Apply the constant command ``u`` for ``dt`` seconds (a multiple of ``dt_physics``).

        The drift current and the input map are re-evaluated every ``control_dt`` (the
        environment moves under the robot); ``u`` itself is held constant.

        Returns
        -------
        StepResult
            Position and planar velocity at the end of the step. After a reset the servo
            needs :attr:`settling_time` to reach its steady velocity.

        Raises
        ------
        DimensionError, NonFiniteError
            Bad ``u`` or ``dt``.
        SimulationDivergedError
            Non-finite or exploding state, or a MuJoCo instability warning.
        """
        u = _vector(u, 2, "MuJoCoWorld.step: u")
        n = _steps_of(dt, self._dt, "MuJoCoWorld.step: dt")
        while n > 0:
            k = min(n, self._control_steps)
            self._apply(u)
            mujoco.mj_step(self._model, self._data, nstep=k)
            self._check_divergence("step")
            n -= k
        return StepResult(t=self.time, x=self.state, xdot=self._measured_velocity(), u=u.copy())

    def run_feedback(
        self,
        policy: Policy,
        *,
        t_max: float,
        region: tuple[np.ndarray, np.ndarray],
        record_dt: float = 0.05,
    ) -> Rollout:
        """Run ``u = policy(x)``, re-evaluated every ``control_dt``, until an end condition.

        End conditions, checked at every control instant in this order: the state left the
        domain box (``"left_domain"``), left ``region = (H, h)``, i.e. some row of
        ``H x <= h`` is violated (``"exited"``), fell off the surface (``"fell"``), did not
        move (``"stuck"``), or ``t_max`` seconds passed (``"time"``). ``exited`` is true
        whenever the final state lies outside the region.

        Samples are recorded at the first control instant past every multiple of
        ``record_dt``, plus the start and the final instant.

        Raises
        ------
        DimensionError, NonFiniteError
            Bad region, times, or a policy output that is not a finite 2-vector.
        SimulationDivergedError
            The simulation blew up.
        """
        return rollout.run_feedback(
            _TerrainStepper(self),
            policy,
            t_max=t_max,
            region=region,
            domain=(self._terrain.lower, self._terrain.upper),
            m=2,
            record_dt=record_dt,
            stuck=rollout.StuckRule(self._stuck_window, self._stuck_distance),
            call_policy=lambda p, x: self._call_policy(p, x),
        )

    # ------------------------------------------------------------------ terrain, rendering
    def terrain_info(self) -> TerrainInfo:
        """Heightmap, friction tiles and extents -- for visualization, not for planning."""
        T = self._terrain
        return TerrainInfo(
            heights=T.heights,
            xs=T.xs,
            ys=T.ys,
            friction=T.friction,
            tile_edges_x=T.tile_edges_x,
            tile_edges_y=T.tile_edges_y,
            extent=T.extent,
            lower=T.lower,
            upper=T.upper,
            patches=T.patches,
        )

    camera = "overview"

    def qpos_of(self, x: np.ndarray) -> np.ndarray:
        """The model pose of the robot resting at planar position ``x`` (for videos of a run)."""
        x = np.asarray(x, dtype=np.float64)
        return np.array([x[0], x[1], self._terrain.height_at(float(x[0]), float(x[1])) + self._radius])

    def render(self, *, width: int = 640, height: int = 480, backends: Sequence[str] = ("egl", "osmesa")) -> RenderResult:
        """Render the current scene offscreen (:func:`prts_verify.envs.render.render_mjcf`).

        Parameters
        ----------
        width, height, backends
            As in :func:`prts_verify.envs.render.render_mjcf`.
        """
        return render_mjcf(self._xml, np.array(self._data.qpos), width=width, height=height, backends=backends)

    # ------------------------------------------------------------------ internals
    def _measured_velocity(self) -> np.ndarray:
        v = self.velocity
        if self._noise > 0:
            v = v + self._rng.normal(0.0, self._noise, size=2)
        return v

    def _apply(self, u: np.ndarray) -> float:
        """Set the actuators from the command ``u`` at the current state.

        Servo: target velocity ``r = d(x) + G(x) u``. Rover: motor forces ``gain * G(x) u_c``
        with ``u_c`` the command clipped to ``[-u_max, u_max]``, and the current ``d(x)`` as
        the external force ``damping * d(x)`` (the drag of water moving at ``d``). Returns the
        speed the command alone asks for (m/s on flat ground), for the stuck test.
        """
        x = self.state
        R = self._robot
        rover = R.kind is RobotKind.ROVER
        cmd = np.clip(u, -R.u_max, R.u_max) if rover else u.copy()
        if self._input_map is not None:
            G = np.asarray(self._input_map(x), dtype=np.float64)
            if G.shape != (2, 2):
                raise DimensionError(f"MuJoCoWorld: input_map(x) must have shape (2, 2), got {G.shape}")
            cmd = G @ cmd
        dx = None
        if self._drift is not None:
            dx = np.asarray(self._drift(x), dtype=np.float64)
            if dx.shape != (2,):
                raise DimensionError(f"MuJoCoWorld: drift(x) must have shape (2,), got {dx.shape}")
        target = cmd if dx is None or rover else cmd + dx
        if not np.isfinite(target).all() or (dx is not None and not np.isfinite(dx).all()):
            raise NonFiniteError(f"MuJoCoWorld: actuator input is not finite at x={x.tolist()} (u={u.tolist()})")
        self._data.ctrl[:] = target
        if rover and dx is not None:
            self._data.qfrc_applied[:2] = R.damping * dx
        self._last_u = u
        speed = float(np.hypot(target[0], target[1]))
        return speed * R.gain / R.damping if rover else speed

    def _call_policy(self, policy: Policy, x: np.ndarray) -> np.ndarray:
        u = np.asarray(policy(x.copy()), dtype=np.float64)
        if u.shape != (2,):
            raise DimensionError(f"run_feedback: policy(x) must return shape (2,), got {u.shape}")
        if not np.isfinite(u).all():
            raise NonFiniteError(f"run_feedback: policy returned a non-finite command {u.tolist()} at x={x.tolist()}")
        return u

    def _check_divergence(self, where: str) -> None:
        d = self._data
        counts = d.warning.number  # one vector read: this runs every control period
        for w in _DIVERGENCE_WARNINGS:
            if counts[w] > 0:
                raise SimulationDivergedError(
                    f"MuJoCoWorld.{where}: MuJoCo reported {mujoco.mjtWarning(w).name} at t={d.time:.4f} "
                    f"(MuJoCo reset the state; the trajectory is lost)"
                )
        # A sum is non-finite exactly when some entry is (or it overflowed: diverged anyway).
        if not (math.isfinite(float(d.qpos.sum())) and math.isfinite(float(d.qvel @ d.qvel))):
            raise SimulationDivergedError(f"MuJoCoWorld.{where}: non-finite position or velocity at t={d.time:.4f}")
        speed = math.sqrt(float(d.qvel @ d.qvel))
        if speed > self._max_speed:
            raise SimulationDivergedError(
                f"MuJoCoWorld.{where}: speed {speed:.3g} m/s exceeds max_speed={self._max_speed} at t={d.time:.4f}"
            )

    def _fell(self) -> bool:
        x, y, z = (float(v) for v in self._data.qpos[:3])
        ext = self._terrain.extent
        if not (ext[0] <= x <= ext[1] and ext[2] <= y <= ext[3]):
            return True
        clearance = z - self._radius - self._terrain.height_at(x, y)
        return clearance > self._fall_clearance or clearance < -self._radius


class MuJoCoStepper:
    """A MuJoCo world as a :class:`prts_verify.envs.rollout.Stepper` (shared by the terrain world
    and the user-model world): the world's ``_apply``, ``state``, ``time``, physics snapshots.
    Subclasses say how ``k`` physics steps advance and when a rollout ends early."""

    def __init__(self, world: Any) -> None:
        self._w = world
        self.dt_physics = world._dt
        self.control_steps = world._control_steps
        self._buf = np.empty(mujoco.mj_stateSize(world._model, _SNAPSHOT))

    @property
    def state(self) -> np.ndarray:
        """The current state."""
        return self._w.state

    @property
    def time(self) -> float:
        """The current simulated time."""
        return self._w.time

    def apply(self, u: np.ndarray) -> float:
        """Apply the control ``u`` (the world's own input map); returns its saturation measure."""
        return self._w._apply(u)

    def advance(self, k: int) -> None:
        """Advance ``k`` physics steps."""
        mujoco.mj_step(self._w._model, self._w._data, nstep=k)

    def snapshot(self) -> np.ndarray:
        """Everything mj_step reads: replaying from it reproduces the steps bitwise."""
        mujoco.mj_getState(self._w._model, self._w._data, self._buf, _SNAPSHOT)
        return self._buf

    def restore(self, snap: np.ndarray) -> None:
        """Restore a :meth:`snapshot`.

        Parameters
        ----------
        snap : array
            A state returned by :meth:`snapshot`.
        """
        mujoco.mj_setState(self._w._model, self._w._data, snap, _SNAPSHOT)

    def ended(self) -> RolloutReason | None:
        """Why the rollout ends early (None: it goes on)."""
        return None


class _TerrainStepper(MuJoCoStepper):
    """The terrain world: divergence checked after every advance, a fall ends the rollout."""

    def advance(self, k: int) -> None:
        mujoco.mj_step(self._w._model, self._w._data, nstep=k)
        self._w._check_divergence("run_feedback")

    def ended(self) -> RolloutReason | None:
        return RolloutReason.FELL if self._w._fell() else None
