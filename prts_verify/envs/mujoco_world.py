"""The MuJoCo world: a holonomic robot on seeded bumpy terrain with friction patches.

This module is the only importer of ``mujoco`` in the package (import-linter keeps it so
for the rest of the layers by convention; see ``docs/mujoco_world.md``).

Physics
-------
The robot is a sphere of radius ``radius`` and mass ``mass`` on three slide joints
(``x``, ``y`` horizontal, ``z`` vertical and unactuated, so it rides the terrain under
gravity and contact). Two velocity actuators on ``x`` and ``y`` apply

.. math::  F = k_v\\,(r - v_{xy}),\\qquad r = d(x) + G(x)\\,u

where ``u`` is the command, ``d`` the optional drift current and ``G`` the optional input
map (both identity/zero by default). Contact with the terrain is Coulomb friction (elliptic
cone) with the friction coefficient of the tile under the robot. Once the servo has settled
(time constant ``mass / k_v``) the planar velocity is approximately

.. math::  \\dot x \\approx d(x) + G(x) u
           - \\frac{m g}{k_v}\\Big(\\nabla h(x) + \\mu(x)\\,\\frac{\\dot x}{\\|\\dot x\\|}\\Big),

so in the single-integrator abstraction of the paper (Sec. V) ``f(x)`` collects the current,
a downhill term proportional to the slope ``grad h`` and a drag of constant magnitude
``mu m g / k_v`` against the motion, and ``g(x)`` is ``G(x)`` shrunk across the direction of
motion by ``mu m g / (k_v |xdot|)`` (the linearization of the drag). Friction jumps at tile
seams, so ``f`` is only piecewise Lipschitz: :func:`estimate_lipschitz` measures it.
"""

from __future__ import annotations

import logging
import math
import os
import subprocess
import sys
import tempfile
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from prts_verify.envs.base import Observation, Policy, Rollout, StepResult
from prts_verify.envs.terrain import Bump, FrictionPatch, generate_terrain
from prts_verify.errors import DimensionError, IdentificationError, NonFiniteError, SimulationDivergedError
from prts_verify.numeric import SYSID_RANK_TOL, readonly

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

#: Standard gravity used in the model (m/s^2).
GRAVITY = 9.81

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

#: Relative tolerance for deciding that a duration is a whole number of physics steps
#: (``0.1 / 0.002`` is 50.000000000000004 in binary floating point).
STEP_RTOL: float = 1e-9

# Public lower-case names -> MJCF spellings.
_INTEGRATORS = {"euler": "Euler", "implicit": "implicit", "implicitfast": "implicitfast", "rk4": "RK4"}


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


@dataclass(frozen=True, eq=False)
class RenderResult:
    """Outcome of an offscreen render: ``image`` (H, W, 3) uint8 or ``None`` with ``reason``."""

    image: np.ndarray | None
    backend: str | None
    reason: str


def _vector(value: object, n: int, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (n,):
        raise DimensionError(f"{name}: expected shape ({n},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise NonFiniteError(f"{name}: expected finite entries, got {arr.tolist()}")
    return arr


def _positive(name: str, value: float) -> float:
    v = float(value)
    if not math.isfinite(v):
        raise NonFiniteError(f"MuJoCoWorld: {name} must be finite, got {v!r}")
    if v <= 0:
        raise DimensionError(f"MuJoCoWorld: {name} must be positive, got {v!r}")
    return v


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


def _fmt(v: float) -> str:
    return repr(float(v))


class MuJoCoWorld:
    """A MuJoCo terrain world implementing the :class:`~prts_verify.envs.base.Environment` protocol.

    State ``x`` is the robot's planar position, control ``u`` its two velocity commands.

    Parameters
    ----------
    lower, upper : (2,) array_like
        The problem's state box (the domain), e.g. ``[-10, -10]`` and ``[10, 10]`` metres.
    seed : int
        Seeds the terrain (bumps and friction patches).
    bump_height, bump_count, bump_width, bumps, friction_patches, base_friction, friction_range,
    margin, tile_size, tile_samples
        Terrain parameters, see :func:`prts_verify.envs.terrain.generate_terrain`.
    drift : callable, ``"paper"`` or None
        Velocity current ``d(x)`` added to the servo target (``"paper"``: :func:`paper_drift`).
    input_map : callable, ``"paper"`` or None
        Matrix ``G(x)`` mapping the command to the servo target (default identity).
    dt_physics : float
        MuJoCo time step in seconds.
    control_dt : float
        Control period of :meth:`run_feedback` and the update period of the drift current
        inside :meth:`step`; a multiple of ``dt_physics``.
    radius, mass : float
        Robot sphere radius (m) and mass (kg).
    servo_rate : float
        ``k_v / mass`` in 1/s, the inverse time constant of the velocity servo.
    velocity_noise : float
        Standard deviation (m/s) of Gaussian noise on reported velocities (default 0; the
        noise stream is seeded by :meth:`reset`).
    stuck_window, stuck_distance : float
        A run is ``"stuck"`` when over ``stuck_window`` seconds the robot moved less than
        ``stuck_distance`` metres while the servo targets asked for at least five times that.
    fall_clearance : float
        A run has ``"fell"`` when the sphere is more than this far above the surface (thrown
        off) or sunk below it by more than its radius.
    max_speed : float
        Speeds above this (m/s) are treated as a diverged simulation.
    integrator : str
        MuJoCo integrator name; ``"implicitfast"`` integrates the servo damping implicitly.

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
        bump_height: float = 0.5,
        bump_count: int = 40,
        bump_width: float = 1.2,
        bumps: Sequence[Bump] | None = None,
        friction_patches: int | Sequence[FrictionPatch] = 6,
        base_friction: float = 0.3,
        friction_range: tuple[float, float] = (0.05, 0.8),
        margin: float = 2.0,
        tile_size: float = 1.0,
        tile_samples: int = 9,
        drift: Drift | str | None = None,
        input_map: InputMap | str | None = None,
        dt_physics: float = 0.002,
        control_dt: float = 0.01,
        radius: float = 0.15,
        mass: float = 1.0,
        servo_rate: float = 50.0,
        velocity_noise: float = 0.0,
        stuck_window: float = 1.0,
        stuck_distance: float = 0.02,
        fall_clearance: float = 0.75,
        max_speed: float = 100.0,
        integrator: str = "implicitfast",
    ) -> None:
        self._dt = _positive("dt_physics", dt_physics)
        self._control_steps = _steps_of(control_dt, self._dt, "MuJoCoWorld: control_dt")
        self._radius = _positive("radius", radius)
        self._mass = _positive("mass", mass)
        self._servo_rate = _positive("servo_rate", servo_rate)
        self._stuck_window = _positive("stuck_window", stuck_window)
        self._stuck_distance = _positive("stuck_distance", stuck_distance)
        self._fall_clearance = _positive("fall_clearance", fall_clearance)
        self._max_speed = _positive("max_speed", max_speed)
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
        self._terrain = generate_terrain(
            lower,
            upper,
            seed=seed,
            bump_height=bump_height,
            bump_count=bump_count,
            bump_width=bump_width,
            bumps=bumps,
            friction_patches=friction_patches,
            base_friction=base_friction,
            friction_range=friction_range,
            margin=margin,
            tile_size=tile_size,
            tile_samples=tile_samples,
        )
        self._xml = self._build_mjcf(integrator)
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

    def _build_mjcf(self, integrator: str) -> str:
        """Write the MJCF of this world; self-contained, so ``mjcf`` reproduces the model."""
        T = self._terrain
        ex = T.tile_edges_x
        ey = T.tile_edges_y
        fmax = max(float(T.friction.max()), 1e-3)
        assets: list[str] = []
        geoms: list[str] = []
        for i in range(len(ey) - 1):
            for j in range(len(ex) - 1):
                Ht = T.tile_heights(i, j)
                zmin, zmax = float(Ht.min()), float(Ht.max())
                span = zmax - zmin
                # MuJoCo normalises elevation data to [0, 1] and scales it by size[2]; giving
                # each tile its own span and base reproduces the global heights exactly.
                # MJCF lists the +y row first, so the rows are flipped.
                if span > 0:
                    elev = ((Ht[::-1] - zmin) / span).ravel()
                    zsize = span
                else:
                    elev = np.zeros(Ht.size)
                    zsize = 1.0
                hx, hy = 0.5 * (ex[j + 1] - ex[j]), 0.5 * (ey[i + 1] - ey[i])
                nrow, ncol = Ht.shape
                assets.append(
                    f'<hfield name="hf_{i}_{j}" nrow="{nrow}" ncol="{ncol}" '
                    f'size="{_fmt(hx)} {_fmt(hy)} {_fmt(zsize)} 1.0" '
                    f'elevation="{" ".join(_fmt(v) for v in elev)}"/>'
                )
                mu = float(T.friction[i, j])
                shade = 0.35 + 0.5 * (mu / fmax)  # darker tiles are slipperier, as in the figures
                geoms.append(
                    f'<geom name="tile_{i}_{j}" type="hfield" hfield="hf_{i}_{j}" '
                    f'pos="{_fmt(ex[j] + hx)} {_fmt(ey[i] + hy)} {_fmt(zmin)}" '
                    f'friction="{_fmt(mu)} 0.005 0.0001" rgba="{shade:.3f} {0.8 * shade:.3f} 0.45 1"/>'
                )
        kv = self._servo_rate * self._mass
        r = self._radius
        span = float(max(T.extent[1] - T.extent[0], T.extent[3] - T.extent[2]))
        cx, cy = 0.5 * (T.extent[0] + T.extent[1]), 0.5 * (T.extent[2] + T.extent[3])
        return f"""<mujoco model="prts_terrain">
  <compiler angle="radian"/>
  <option timestep="{_fmt(self._dt)}" integrator="{_INTEGRATORS[integrator]}" cone="elliptic" gravity="0 0 {-GRAVITY}"/>
  <visual><global offwidth="1280" offheight="960"/><map zfar="{_fmt(10 * span)}"/></visual>
  <asset>
    {chr(10).join("    " + a for a in assets).strip()}
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 {_fmt(span)}" dir="0 0 -1" directional="true"/>
    <camera name="overview" pos="{_fmt(cx)} {_fmt(cy - 0.75 * span)} {_fmt(0.75 * span)}" xyaxes="1 0 0 0 0.7071 0.7071"/>
    {chr(10).join("    " + g for g in geoms).strip()}
    <body name="robot" pos="0 0 0">
      <joint name="jx" type="slide" axis="1 0 0"/>
      <joint name="jy" type="slide" axis="0 1 0"/>
      <joint name="jz" type="slide" axis="0 0 1"/>
      <!-- zero friction on the robot: contacts take the larger coefficient, i.e. the tile's -->
      <geom name="robot" type="sphere" size="{_fmt(r)}" mass="{_fmt(self._mass)}" friction="0 0 0"
            rgba="0.9 0.2 0.2 1"/>
    </body>
  </worldbody>
  <actuator>
    <velocity name="vx" joint="jx" kv="{_fmt(kv)}"/>
    <velocity name="vy" joint="jy" kv="{_fmt(kv)}"/>
  </actuator>
</mujoco>
"""

    # ------------------------------------------------------------------ protocol
    @property
    def state_dim(self) -> int:
        return 2

    @property
    def control_dim(self) -> int:
        return 2

    @property
    def time(self) -> float:
        return float(self._data.time)

    @property
    def state(self) -> np.ndarray:
        """Planar position ``(x, y)`` of the robot (a fresh copy)."""
        return np.array(self._data.qpos[:2], dtype=np.float64)

    @property
    def velocity(self) -> np.ndarray:
        """Planar velocity (noise-free)."""
        return np.array(self._data.qvel[:2], dtype=np.float64)

    @property
    def dt_physics(self) -> float:
        return self._dt

    @property
    def control_dt(self) -> float:
        return self._control_steps * self._dt

    @property
    def settling_time(self) -> float:
        """Five servo time constants: after this the velocity is within 1 % of steady state."""
        return 5.0 / self._servo_rate

    @property
    def lower(self) -> np.ndarray:
        return self._terrain.lower

    @property
    def upper(self) -> np.ndarray:
        return self._terrain.upper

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
        H = np.asarray(region[0], dtype=np.float64)
        h = np.asarray(region[1], dtype=np.float64).reshape(-1)
        if H.ndim != 2 or H.shape[1] != 2 or h.shape != (H.shape[0],):
            raise DimensionError(f"run_feedback: region must be (H (k, 2), h (k,)), got shapes {H.shape}, {h.shape}")
        if not (np.all(np.isfinite(H)) and np.all(np.isfinite(h))):
            raise NonFiniteError("run_feedback: region (H, h) has non-finite entries")
        t_max = float(t_max)
        if not math.isfinite(t_max) or t_max <= 0:
            raise DimensionError(f"run_feedback: t_max must be finite and positive, got {t_max!r}")
        record_dt = float(record_dt)
        if not math.isfinite(record_dt) or record_dt <= 0:
            raise DimensionError(f"run_feedback: record_dt must be finite and positive, got {record_dt!r}")

        steps_total = math.ceil(t_max / self._dt * (1 - STEP_RTOL))  # 1.0 / 0.002 must not become 501
        win = max(1, round(self._stuck_window / (self._control_steps * self._dt)))
        lo, hi = self._terrain.lower, self._terrain.upper
        ts, xs, us = [], [], []
        # Sliding window of the last `win` control instants: positions and the distance the
        # servo targets asked for, with a running sum so each check is O(1).
        hist_x: deque[np.ndarray] = deque(maxlen=win + 1)
        hist_cmd: deque[float] = deque(maxlen=win)
        asked = 0.0
        period = self._control_steps * self._dt
        t0 = self.time
        next_rec = t0
        done = 0
        reason = "time"
        x = self.state
        u = self._call_policy(policy, x)
        snapshot = np.empty(mujoco.mj_stateSize(self._model, _SNAPSHOT))
        while True:
            x = self.state
            inside_region = bool((H @ x <= h).all())
            if not (lo[0] <= x[0] <= hi[0] and lo[1] <= x[1] <= hi[1]):
                reason = "left_domain"
                break
            if not inside_region:
                reason = "exited"
                break
            if self._fell():
                reason = "fell"
                break
            if len(hist_x) > win:
                moved = float(np.linalg.norm(x - hist_x[0]))
                if moved < self._stuck_distance and asked > 5 * self._stuck_distance:
                    reason = "stuck"
                    break
            if done >= steps_total:
                break
            u = self._call_policy(policy, x)
            if self.time >= next_rec - 0.5 * self._dt:
                ts.append(self.time)
                xs.append(x)
                us.append(u)
                next_rec += record_dt * max(1, math.ceil((self.time - next_rec) / record_dt * (1 + STEP_RTOL)))
            target = self._apply(u)
            k = min(self._control_steps, steps_total - done)
            mujoco.mj_getState(self._model, self._data, snapshot, _SNAPSHOT)
            mujoco.mj_step(self._model, self._data, nstep=k)
            self._check_divergence("run_feedback")
            if not self._inside(H, h, lo, hi):
                # Replay the period one physics step at a time (bitwise the same physics:
                # nstep is a plain loop and the snapshot holds the warm start), so the run
                # stops within one physics step of the boundary, not one control period.
                mujoco.mj_setState(self._model, self._data, snapshot, _SNAPSHOT)
                for j in range(1, k + 1):
                    mujoco.mj_step(self._model, self._data)
                    if not self._inside(H, h, lo, hi):
                        k = j
                        break
                self._check_divergence("run_feedback")
            done += k
            hist_x.append(x)
            step_ask = float(np.hypot(target[0], target[1])) * period
            if len(hist_cmd) == win:
                asked -= hist_cmd[0]
            hist_cmd.append(step_ask)
            asked += step_ask
        if not ts or ts[-1] < self.time:
            if ts:
                u = self._call_policy(policy, x)  # samples pair each state with policy(state)
            ts.append(self.time)
            xs.append(x)
            us.append(u)
        viol = (H @ x - h) / np.maximum(np.linalg.norm(H, axis=1), np.finfo(float).tiny)
        exited = bool(np.any(viol > 0))
        return Rollout(
            t=readonly(np.array(ts)),
            x=readonly(np.array(xs)),
            u=readonly(np.array(us)),
            exited=exited,
            reason=reason,
            exit_row=int(np.argmax(viol)) if exited else None,
        )

    def _inside(self, H: np.ndarray, h: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> bool:
        x = self._data.qpos[:2]
        x0, x1 = float(x[0]), float(x[1])
        return bool(lo[0] <= x0 <= hi[0] and lo[1] <= x1 <= hi[1] and (H @ x <= h).all())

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

    def render(self, *, width: int = 640, height: int = 480, backends: Sequence[str] = ("egl", "osmesa")) -> RenderResult:
        """Render the current scene offscreen, trying each OpenGL backend in turn.

        Each attempt runs in a child process with ``MUJOCO_GL`` set, because MuJoCo binds
        its GL backend at import time and a broken driver can abort the process; a failure
        therefore never takes this process down.

        Returns
        -------
        RenderResult
            ``image`` is ``None`` when no backend worked; ``reason`` says why.
        """
        if int(width) <= 0 or int(height) <= 0 or int(width) > 1280 or int(height) > 960:
            raise DimensionError(f"render: width, height must be in 1..1280 x 1..960, got {width}x{height}")
        reasons = []
        with tempfile.TemporaryDirectory() as tmp:
            xml = Path(tmp) / "world.xml"
            xml.write_text(self._xml)
            qpos = Path(tmp) / "qpos.npy"
            np.save(qpos, np.array(self._data.qpos))
            out = Path(tmp) / "frame.npy"
            for backend in backends:
                env = dict(os.environ, MUJOCO_GL=backend, PYOPENGL_PLATFORM=backend)
                cmd = [sys.executable, "-c", _RENDER_CHILD, str(xml), str(qpos), str(out), str(width), str(height)]
                try:
                    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120, check=False)
                except (OSError, subprocess.TimeoutExpired) as e:
                    reasons.append(f"{backend}: {type(e).__name__}: {e}")
                    continue
                if proc.returncode == 0 and out.exists():
                    return RenderResult(image=np.load(out), backend=backend, reason="ok")
                tail = (proc.stderr or proc.stdout).strip().splitlines()
                reasons.append(f"{backend}: {tail[-1] if tail else f'exit code {proc.returncode}'}")
        return RenderResult(image=None, backend=None, reason="no offscreen OpenGL backend worked: " + "; ".join(reasons))

    # ------------------------------------------------------------------ internals
    def _measured_velocity(self) -> np.ndarray:
        v = self.velocity
        if self._noise > 0:
            v = v + self._rng.normal(0.0, self._noise, size=2)
        return v

    def _apply(self, u: np.ndarray) -> np.ndarray:
        """Set the servo targets ``r = d(x) + G(x) u`` from the current state; return ``r``."""
        x = self.state
        target = u.copy()
        if self._input_map is not None:
            G = np.asarray(self._input_map(x), dtype=np.float64)
            if G.shape != (2, 2):
                raise DimensionError(f"MuJoCoWorld: input_map(x) must have shape (2, 2), got {G.shape}")
            target = G @ u
        if self._drift is not None:
            dx = np.asarray(self._drift(x), dtype=np.float64)
            if dx.shape != (2,):
                raise DimensionError(f"MuJoCoWorld: drift(x) must have shape (2,), got {dx.shape}")
            target = target + dx
        if not np.isfinite(target).all():
            raise NonFiniteError(f"MuJoCoWorld: servo target is not finite at x={x.tolist()} (u={u.tolist()})")
        self._data.ctrl[:] = target
        self._last_u = u
        return target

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


# The child process of MuJoCoWorld.render: MUJOCO_GL is read when mujoco is imported.
_RENDER_CHILD = """
import sys
import numpy as np
import mujoco
xml, qpos, out, w, h = sys.argv[1:6]
m = mujoco.MjModel.from_xml_string(open(xml).read())
d = mujoco.MjData(m)
d.qpos[:] = np.load(qpos)
mujoco.mj_forward(m, d)
r = mujoco.Renderer(m, height=int(h), width=int(w))
r.update_scene(d, camera="overview")
np.save(out, r.render())
r.close()
"""


# ---------------------------------------------------------------------- identification
@dataclass(frozen=True, eq=False)
class LocalFit:
    """A local affine model ``xdot ~ A (x - x0) + B u + c0`` identified about ``x0``.

    ``residual_rms`` is the RMS of the regression residual (m/s), ``condition`` the
    condition number of the (column-scaled) regressor, ``samples`` the sample count.
    """

    x0: np.ndarray
    A: np.ndarray
    B: np.ndarray
    c0: np.ndarray
    residual_rms: float
    condition: float
    samples: int

    @property
    def c(self) -> np.ndarray:
        """Offset of the global form ``xdot = A x + B u + c``."""
        return self.c0 - self.A @ self.x0


def identify_local(
    world: MuJoCoWorld,
    x0: object,
    *,
    samples: int = 30,
    radius: float = 0.25,
    u_nominal: object = (0.0, 0.0),
    u_spread: float = 1.0,
    duration: float | None = None,
    seed: int = 0,
) -> LocalFit:
    """Identify a local affine model about ``x0`` by least squares (paper Alg. 2, local form).

    .. math::  \\dot x_s \\approx A (x_s - x_0) + B u_s + c_0,\\qquad s = 1..N

    Each sample holds a random command ``u_s = u_nominal + U(-u_spread, u_spread)^2`` for
    ``duration`` (default :attr:`MuJoCoWorld.settling_time`, so the servo has settled) and
    records the final ``(x_s, xdot_s)``. To keep ``x_s`` near ``x0`` despite the motion, a
    pre-roll measures the displacement ``D`` from a target point ``p_s`` (uniform in the box
    of half-width ``radius``) and the sample restarts at ``p_s - D`` -- the physics is
    deterministic, so the end point lands close to ``p_s``. Regressing in local coordinates
    and scaling columns keeps the problem well conditioned (SPEC erratum 10).

    Raises
    ------
    IdentificationError
        Rank-deficient data (e.g. ``u_spread = 0``).
    """
    x0 = _vector(x0, 2, "identify_local: x0")
    u_nom = _vector(u_nominal, 2, "identify_local: u_nominal")
    if int(samples) != samples or samples < 6:
        raise DimensionError(f"identify_local: need an integer samples >= 6 (5 unknowns per row), got {samples!r}")
    radius = _positive("radius", radius)
    u_spread = float(u_spread)
    if not math.isfinite(u_spread) or u_spread < 0:
        raise DimensionError(f"identify_local: u_spread must be finite and >= 0, got {u_spread!r}")
    dur = world.settling_time if duration is None else float(duration)
    dur = world.dt_physics * max(1, round(dur / world.dt_physics))
    rng = np.random.default_rng(seed)
    ext = world.terrain_info().extent
    rows, ys = [], []
    for _ in range(int(samples)):
        p = x0 + rng.uniform(-radius, radius, size=2)
        u = u_nom + rng.uniform(-u_spread, u_spread, size=2)
        world.reset(p)
        disp = world.step(u, dur).x - p
        start = np.clip(p - disp, [ext[0], ext[2]], [ext[1], ext[3]])
        world.reset(start)
        r = world.step(u, dur)
        rows.append(np.concatenate([r.x - x0, u, [1.0]]))
        ys.append(r.xdot)
    Phi = np.array(rows)
    Y = np.array(ys)
    scale = np.linalg.norm(Phi, axis=0)
    scale[scale == 0] = 1.0
    Phis = Phi / scale
    sv = np.linalg.svd(Phis, compute_uv=False)
    if sv[-1] <= SYSID_RANK_TOL * sv[0]:
        raise IdentificationError(
            f"identify_local: regressor [x - x0, u, 1] is rank deficient at x0={x0.tolist()} "
            f"(singular values {sv.tolist()}); increase radius or u_spread"
        )
    theta, *_ = np.linalg.lstsq(Phis, Y, rcond=None)
    theta = theta / scale[:, None]
    res = Y - Phi @ theta
    return LocalFit(
        x0=readonly(x0.copy()),
        A=readonly(theta[0:2].T.copy()),
        B=readonly(theta[2:4].T.copy()),
        c0=readonly(theta[4].copy()),
        residual_rms=float(np.sqrt(np.mean(res**2))),
        condition=float(sv[0] / sv[-1]),
        samples=int(samples),
    )


@dataclass(frozen=True, eq=False)
class LipschitzEstimate:
    """Empirical Lipschitz constants of ``grad f`` and ``g`` from local fits on a grid.

    ``L_df = max ||A_i - A_j||_2 / ||x_i - x_j||`` and ``L_g`` likewise with ``B``, over
    grid neighbours. These are *estimates* (lower bounds on the true constants, plus
    identification noise), not bounds: use :meth:`with_safety` before feeding them to a
    sound computation.
    """

    L_df: float
    L_g: float
    points: np.ndarray
    fits: tuple[LocalFit, ...]
    max_residual: float

    def with_safety(self, factor: float = 2.0) -> tuple[float, float]:
        """Return ``(factor * L_df, factor * L_g)``.

        The grid samples pairs at one spacing; curvature between grid points and friction
        seams inside a spacing are missed, hence a factor >= 1 (2 by default, a common
        engineering margin; it is a judgement, not a guarantee).
        """
        f = float(factor)
        if not math.isfinite(f) or f < 1:
            raise DimensionError(f"LipschitzEstimate.with_safety: factor must be finite and >= 1, got {f!r}")
        return f * self.L_df, f * self.L_g


def estimate_lipschitz(
    world: MuJoCoWorld,
    lower: object,
    upper: object,
    *,
    grid: tuple[int, int] = (5, 5),
    seed: int = 0,
    samples: int = 30,
    radius: float = 0.25,
    u_nominal: object = (0.0, 0.0),
    u_spread: float = 1.0,
) -> LipschitzEstimate:
    """Estimate ``L_df`` and ``L_g`` by probing: local fits on a grid, differences of neighbours.

    .. math::  \\hat L_{df} = \\max_{i \\sim j} \\frac{\\|A_i - A_j\\|}{\\|x_i - x_j\\|},\\qquad
               \\hat L_g = \\max_{i \\sim j} \\frac{\\|B_i - B_j\\|}{\\|x_i - x_j\\|}

    Parameters
    ----------
    world : MuJoCoWorld
    lower, upper : (2,) array_like
        Box to probe; the grid points are the centres of a ``grid`` partition of it.
    grid : (int, int)
        Points per axis (>= 2 on some axis).
    seed : int
        Seeds every local fit (fit ``k`` uses ``seed + k``).
    samples, radius, u_nominal, u_spread
        Passed to :func:`identify_local`. Without drift, choose ``u_nominal`` away from 0:
        at rest Coulomb friction is not affine in ``u``.

    Notes
    -----
    Paper: Assumption (Lip ass), Appendix A. Feeds ``prts-verify lipschitz --env mujoco``.
    """
    lo = _vector(lower, 2, "estimate_lipschitz: lower")
    hi = _vector(upper, 2, "estimate_lipschitz: upper")
    if not np.all(hi > lo):
        raise DimensionError(f"estimate_lipschitz: expected lower < upper, got {lo.tolist()}, {hi.tolist()}")
    g = tuple(int(k) for k in grid)
    if len(g) != 2 or min(g) < 1 or max(g) < 2:
        raise DimensionError(f"estimate_lipschitz: grid must be two positive counts, one >= 2, got {grid!r}")
    axes = [lo[k] + (np.arange(g[k]) + 0.5) * (hi[k] - lo[k]) / g[k] for k in range(2)]
    fits: dict[tuple[int, int], LocalFit] = {}
    for i in range(g[0]):
        for j in range(g[1]):
            x0 = np.array([axes[0][i], axes[1][j]])
            fits[(i, j)] = identify_local(
                world,
                x0,
                samples=samples,
                radius=radius,
                u_nominal=u_nominal,
                u_spread=u_spread,
                seed=seed + i * g[1] + j,
            )
    L_df = 0.0
    L_g = 0.0
    for (i, j), fa in fits.items():
        for di, dj in ((1, 0), (0, 1)):
            fb = fits.get((i + di, j + dj))
            if fb is None:
                continue
            dist = float(np.linalg.norm(fa.x0 - fb.x0))
            L_df = max(L_df, float(np.linalg.norm(fa.A - fb.A, 2)) / dist)
            L_g = max(L_g, float(np.linalg.norm(fa.B - fb.B, 2)) / dist)
    ordered = tuple(fits[k] for k in sorted(fits))
    return LipschitzEstimate(
        L_df=L_df,
        L_g=L_g,
        points=readonly(np.array([f.x0 for f in ordered])),
        fits=ordered,
        max_residual=max(f.residual_rms for f in ordered),
    )
