"""The user's own MuJoCo model as a world: an MJCF file and a map from symbols to the model.

A problem's ``[world.mujoco]`` table (:mod:`prts_verify.problems.world_table`) names the
MJCF file, one source per state symbol (``qpos:JOINT``, ``qvel:JOINT`` of a hinge or slide
joint, or ``sensor:NAME`` of a scalar sensor), one actuator per control symbol and the
control period. The planner sees only the mapped states, their velocities and time.

Velocities: for ``qpos:J`` the joint's ``qvel``; for ``qvel:J`` the joint's acceleration
``qacc`` at the current state under the applied control (an ``mj_forward`` after the step);
for a sensor the difference quotient over the last physics step. ``reset(x0)`` writes the
``qpos``/``qvel`` entries (every other coordinate of the model takes its ``qpos0``, at rest);
a sensor-valued state cannot be written, so such a model can be run but not reset to an
arbitrary state (``WorldError``).

Controls are written to the named actuators' ``ctrl``; an actuator with ``ctrlrange`` clips
them (MuJoCo does), which is how the model states its torque or force limit.
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np

from prts_verify.envs import rollout
from prts_verify.envs.base import BoxWorld, Observation, Policy, Rollout, StatedVelocityBound, StepResult
from prts_verify.envs.mujoco_base import MuJoCoClock
from prts_verify.envs.mujoco_world import MuJoCoStepper
from prts_verify.envs.render import RenderResult, render_mjcf
from prts_verify.errors import (
    DimensionError,
    NonFiniteError,
    ResetNeededError,
    SimulationDivergedError,
    WorldError,
)
from prts_verify.numeric import STEP_RTOL
from prts_verify.problems.world_table import MuJoCoModelSpec, StateKind

__all__ = ["MJCFWorld", "flattened_mjcf"]

_DIVERGENCE_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADCTRL,
)
_SNAPSHOT = int(mujoco.mjtState.mjSTATE_INTEGRATION)
_ONE_DOF = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))


class MJCFWorld(MuJoCoClock, BoxWorld, StatedVelocityBound):
    """A user's MJCF model behind the :class:`~prts_verify.envs.base.Environment` protocol.

    Parameters
    ----------
    spec : MuJoCoModelSpec
        The problem's ``[world.mujoco]`` table.
    lower, upper : (n,) array_like
        The problem's state box (runs end ``LEFT_DOMAIN`` outside it).
    seed : int
        Seeds the optional velocity noise.
    velocity_noise : float
        Standard deviation of Gaussian noise on reported velocities (default 0).
    max_speed : float
        ``|qvel|`` above this is treated as a diverged simulation.

    Raises
    ------
    WorldError
        The file does not compile, or names a joint, sensor or actuator the model lacks, or
        a joint that is not a hinge or slide, or a control period that is not a multiple of
        the model's timestep.
    """

    def __init__(self, spec: MuJoCoModelSpec, lower: object, upper: object, *, seed: int = 0,
                 velocity_noise: float = 0.0, max_speed: float = 1e3) -> None:
        self._spec = spec
        if not Path(spec.model).is_file():
            raise WorldError(f"world.mujoco.model: no MJCF file at {str(spec.model)!r} (paths are relative to the problem file)")
        try:
            self._model = mujoco.MjModel.from_xml_path(str(spec.model))
        except ValueError as e:
            raise WorldError(f"MJCF model {str(spec.model)!r} does not compile: {e}") from e
        m = self._model
        self._data = mujoco.MjData(m)
        self._dt = float(m.opt.timestep)
        k = round(spec.control_period / self._dt)
        if k < 1 or abs(k * self._dt - spec.control_period) > STEP_RTOL * spec.control_period:
            raise WorldError(
                f"world.mujoco.control_period = {spec.control_period!r} is not a positive multiple of the "
                f"model's timestep {self._dt!r}"
            )
        self._control_steps = int(k)
        self._src: list[tuple[StateKind, int, int]] = []  # (kind, qpos/sensor address, dof address)
        for s in spec.state:
            if s.kind is StateKind.SENSOR:
                sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, s.name)
                if sid < 0:
                    raise WorldError(f"world.mujoco.state {s}: the model {spec.model.name} has no sensor {s.name!r}")
                if int(m.sensor_dim[sid]) != 1:
                    raise WorldError(f"world.mujoco.state {s}: sensor {s.name!r} has dimension {int(m.sensor_dim[sid])}, expected 1")
                self._src.append((s.kind, int(m.sensor_adr[sid]), -1))
                continue
            jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, s.name)
            if jid < 0:
                raise WorldError(f"world.mujoco.state {s}: the model {spec.model.name} has no joint {s.name!r}")
            if int(m.jnt_type[jid]) not in _ONE_DOF:
                raise WorldError(f"world.mujoco.state {s}: joint {s.name!r} is not a hinge or slide joint")
            self._src.append((s.kind, int(m.jnt_qposadr[jid]), int(m.jnt_dofadr[jid])))
        self._act = []
        for name in spec.control:
            aid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
            if aid < 0:
                raise WorldError(f"world.mujoco.control: the model {spec.model.name} has no actuator {name!r}")
            self._act.append(aid)
        self._n, self._m = len(self._src), len(self._act)
        self._lower = np.asarray(lower, dtype=np.float64).reshape(-1)
        self._upper = np.asarray(upper, dtype=np.float64).reshape(-1)
        if self._lower.shape != (self._n,) or self._upper.shape != (self._n,):
            raise DimensionError(f"MJCFWorld: lower/upper must have shape ({self._n},), got {self._lower.shape}, {self._upper.shape}")
        noise = float(velocity_noise)
        if not math.isfinite(noise) or noise < 0:
            raise DimensionError(f"MJCFWorld: velocity_noise must be finite and >= 0, got {noise!r}")
        self._noise = noise
        self._max_speed = float(max_speed)
        self._rng = np.random.default_rng(seed)
        self._prev_sensor = np.zeros(self._n)
        self._is_reset = False

    # ------------------------------------------------------------------ protocol
    @property
    def settling_time(self) -> float:
        """Hold time of a probe sample: one control period (the model's actuators are its own)."""
        return self.control_dt

    @property
    def model_path(self) -> Path:
        """The MJCF file the world was built from."""
        return self._spec.model

    @property
    def mjcf(self) -> str:
        """The model as one self-contained MJCF text (:func:`flattened_mjcf`): what a mission log keeps."""
        return flattened_mjcf(self._spec.model)

    @property
    def state(self) -> np.ndarray:
        """The current state (a copy)."""
        d = self._data
        out = np.empty(self._n)
        for i, (kind, adr, dof) in enumerate(self._src):
            out[i] = d.qpos[adr] if kind is StateKind.QPOS else d.qvel[dof] if kind is StateKind.QVEL else d.sensordata[adr]
        return out

    def velocity(self) -> np.ndarray:
        """``d/dt`` of the state at the current instant under the applied control (noise-free)."""
        d = self._data
        out = np.empty(self._n)
        for i, (kind, adr, dof) in enumerate(self._src):
            if kind is StateKind.QPOS:
                out[i] = d.qvel[dof]
            elif kind is StateKind.QVEL:
                out[i] = d.qacc[dof]
            else:
                out[i] = (d.sensordata[adr] - self._prev_sensor[i]) / self._dt
        return out

    def reset(self, x0: np.ndarray, *, seed: int | None = None) -> Observation:
        """Put the model at rest in ``qpos0`` with the mapped coordinates set to ``x0``; time 0.

        Parameters
        ----------
        seed : int, optional
            Reseeds the optional velocity noise (``None``: keep the current generator).
        """
        x0 = np.asarray(x0, dtype=np.float64).reshape(-1)
        if x0.shape != (self._n,):
            raise DimensionError(f"MJCFWorld.reset: x0 must have shape ({self._n},), got {x0.shape}")
        if not np.all(np.isfinite(x0)):
            raise NonFiniteError(f"MJCFWorld.reset: x0 must be finite, got {x0.tolist()}")
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        m, d = self._model, self._data
        mujoco.mj_resetData(m, d)
        for (kind, adr, dof), v in zip(self._src, x0):
            if kind is StateKind.SENSOR:
                raise WorldError("MJCFWorld.reset: a sensor-valued state cannot be set; map states to qpos/qvel to reset")
            if kind is StateKind.QPOS:
                d.qpos[adr] = v
            else:
                d.qvel[dof] = v
        mujoco.mj_forward(m, d)
        self._prev_sensor = self.state
        self._is_reset = True
        return Observation(t=0.0, x=self.state, xdot=self._measured())

    def step(self, u: np.ndarray, dt: float) -> StepResult:
        """Apply the constant control ``u`` for ``dt`` seconds (a multiple of the model's timestep)."""
        if not self._is_reset:
            raise ResetNeededError("MJCFWorld.step: call reset(x0) first")
        u = self._control(u, "MJCFWorld.step: u")
        d = float(dt)
        if not math.isfinite(d):
            raise NonFiniteError(f"MJCFWorld.step: dt must be finite, got {d!r}")
        k = round(d / self._dt)
        if d <= 0 or k < 1 or abs(k * self._dt - d) > STEP_RTOL * max(d, self._dt):
            raise DimensionError(f"MJCFWorld.step: dt={d!r} is not a positive multiple of the physics step {self._dt!r}")
        self._apply(u)
        self._advance(int(k))
        return StepResult(t=self.time, x=self.state, xdot=self._measured(), u=u.copy())

    def run_feedback(self, policy: Policy, *, t_max: float, region: tuple[np.ndarray, np.ndarray],
                     record_dt: float = 0.05) -> Rollout:
        """Run ``u = policy(x)`` every control period until the state leaves ``region`` or the
        box, or ``t_max`` passes (:func:`prts_verify.envs.rollout.run_feedback`).

        Parameters
        ----------
        record_dt : float
            Interval in seconds between recorded samples of the rollout.
        """
        if not self._is_reset:
            raise ResetNeededError("MJCFWorld.run_feedback: call reset(x0) first")
        return rollout.run_feedback(_Stepper(self), policy, t_max=t_max, region=region, domain=(self._lower, self._upper),
                                    m=self._m, record_dt=record_dt)

    def render(self, *, width: int = 640, height: int = 480, backends=("egl", "osmesa")) -> RenderResult:
        """Render the current scene offscreen (the model's first camera, else the free camera).

        Parameters
        ----------
        width, height, backends
            As in :func:`prts_verify.envs.render.render_mjcf`.
        """
        return render_mjcf(self._spec.model, np.array(self._data.qpos), width=width, height=height,
                           camera=self.camera, backends=backends)

    @property
    def camera(self) -> str:
        """The model's first camera ("" when it has none: the free camera)."""
        return (mujoco.mj_id2name(self._model, mujoco.mjtObj.mjOBJ_CAMERA, 0) or "") if self._model.ncam else ""

    def qpos_of(self, x: np.ndarray) -> np.ndarray:
        """The model pose for state ``x``: ``qpos0`` with the ``qpos``-mapped coordinates set."""
        q = np.array(self._model.qpos0)
        for (kind, adr, _), v in zip(self._src, np.asarray(x, dtype=np.float64)):
            if kind is StateKind.QPOS:
                q[adr] = v
        return q

    @property
    def qpos(self) -> np.ndarray:
        """The full ``qpos`` (for rendering a recorded run)."""
        return np.array(self._data.qpos)

    # ------------------------------------------------------------------ internals
    def _control(self, u: object, name: str) -> np.ndarray:
        u = np.asarray(u, dtype=np.float64).reshape(-1)
        if u.shape != (self._m,):
            raise DimensionError(f"{name}: expected shape ({self._m},), got {u.shape}")
        if not np.all(np.isfinite(u)):
            raise NonFiniteError(f"{name}: expected finite entries, got {u.tolist()}")
        return u

    def _apply(self, u: np.ndarray) -> float:
        self._data.ctrl[self._act] = u
        return 0.0

    def _advance(self, k: int) -> None:
        m, d = self._model, self._data
        if k > 1:
            mujoco.mj_step(m, d, nstep=k - 1)
        self._prev_sensor = self.state
        mujoco.mj_step(m, d)
        mujoco.mj_forward(m, d)  # qacc (and sensors) at the new state under the held control
        counts = d.warning.number
        for w in _DIVERGENCE_WARNINGS:
            if counts[w] > 0:
                raise SimulationDivergedError(f"MJCFWorld: MuJoCo reported {mujoco.mjtWarning(w).name} at t={d.time:.4f}")
        if not (math.isfinite(float(d.qpos.sum())) and math.isfinite(float(d.qvel @ d.qvel))):
            raise SimulationDivergedError(f"MJCFWorld: non-finite position or velocity at t={d.time:.4f}")
        if float(np.max(np.abs(d.qvel), initial=0.0)) > self._max_speed:
            raise SimulationDivergedError(f"MJCFWorld: |qvel| exceeds max_speed={self._max_speed} at t={d.time:.4f}")

    def _measured(self) -> np.ndarray:
        v = self.velocity()
        if self._noise > 0:
            v = v + self._rng.normal(0.0, self._noise, size=self._n)
        return v


class _Stepper(MuJoCoStepper):
    """The user-model world: the world's own advance (its divergence checks), and derived
    quantities (sensors) recomputed after a restore."""

    def advance(self, k: int) -> None:
        self._w._advance(k)

    def restore(self, snap: np.ndarray) -> None:
        super().restore(snap)
        mujoco.mj_forward(self._w._model, self._w._data)


def flattened_mjcf(path: str | Path) -> str:
    """The model at ``path`` as one self-contained MJCF text: its ``<include>`` files inlined.

    A copy of the main file alone would lose every included file (the dm_control suite's models
    include ``./common/*.xml``), and the video's renderer could not load it. The model is parsed
    (includes resolved) and written back from MuJoCo's own model specification
    (``mujoco.MjSpec``); asset file paths are made absolute so that the saved file also loads
    from the log directory.

    Parameters
    ----------
    path : str or Path
        The main MJCF file.
    """
    src = Path(path).resolve()
    spec = mujoco.MjSpec.from_file(str(src))
    # relative mesh, texture and asset directories refer to the main file's folder
    for attr in ("meshdir", "texturedir", "modelfiledir"):
        val = getattr(spec, attr, None)
        if isinstance(val, str) and val and not Path(val).is_absolute():
            setattr(spec, attr, str((src.parent / val).resolve()))
    if not getattr(spec, "meshdir", ""):
        spec.meshdir = str(src.parent)
    if not getattr(spec, "texturedir", ""):
        spec.texturedir = str(src.parent)
    spec.compile()
    return spec.to_xml()
