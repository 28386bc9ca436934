"""The Environment protocol every world implements (ODE world, MuJoCo world).

The planner sees a world only through this protocol: state, velocity and time. A world
never exposes its model (``f, g``, MJCF, terrain) to the planner.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from prts_verify.errors import DimensionError, NonFiniteError

__all__ = ["BoxWorld", "StatedVelocityBound", "Environment", "Observation", "Policy", "Rollout", "RolloutReason", "StepResult", "positive_number"]


def positive_number(value: object, name: str, *, allow_inf: bool = False) -> float:
    """``value`` as a float > 0 (``inf`` only with ``allow_inf``), or a typed error naming ``name``.

    The worlds' one check of their positive settings (time steps, tolerances, sizes).

    Raises
    ------
    NonFiniteError
        NaN, or an infinity not allowed.
    DimensionError
        Not a number, or not positive.
    """
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as e:
        raise DimensionError(f"{name}: expected a positive number, got {value!r}") from e
    if math.isnan(v) or (math.isinf(v) and not allow_inf):
        raise NonFiniteError(f"{name}: expected a finite number, got {v!r}")
    if v <= 0:
        raise DimensionError(f"{name}: expected a positive number, got {v!r}")
    return v

Policy = Callable[[np.ndarray], np.ndarray]
"""A state feedback ``u = policy(x)``; ``x`` has shape (n,), the result (m,)."""


@dataclass(frozen=True, eq=False)
class Observation:
    """What a world reports at one instant: time, state ``x`` and velocity ``xdot``."""

    t: float
    x: np.ndarray
    xdot: np.ndarray


@dataclass(frozen=True, eq=False)
class StepResult:
    """Immutable result of applying the constant control ``u`` for one step.

    ``x`` and ``xdot`` are the state and velocity at the *end* of the step, the velocity
    measured under the applied ``u`` -- the (state, velocity, control) triple Algorithm 2
    regresses on.
    """

    t: float
    x: np.ndarray
    xdot: np.ndarray
    u: np.ndarray


class RolloutReason(enum.StrEnum):
    """Why a closed-loop run ended (a closed vocabulary; a ``str`` so logs stay plain JSON)."""

    EXITED = "exited"  #: the state left the region (the intended outcome of a segment)
    TIME = "time"  #: ``t_max`` passed
    DIVERGED = "diverged"  #: the simulation blew up (worlds raise instead; kept for logs)
    LEFT_DOMAIN = "left_domain"  #: the state left the problem's state box
    FELL = "fell"  #: a MuJoCo robot left the surface (thrown off, or sunk into it)
    STUCK = "stuck"  #: the robot did not move although its commands asked it to


@dataclass(frozen=True, eq=False)
class Rollout:
    """A closed-loop run of a feedback policy until the state leaves a region or time ends.

    ``t`` (k,), ``x`` (k, n), ``u`` (k, m) are the recorded samples (the first is the start);
    ``exited`` tells whether the state left the region, ``reason`` why the run ended
    (a :class:`RolloutReason`; it compares equal to its string value).
    ``exit_row`` is the row of the region's ``H x <= h`` that the state crossed (the exit
    facet), or ``None`` when it did not exit or the world cannot tell.
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    exited: bool
    reason: RolloutReason
    exit_row: int | None = None

    @property
    def final_state(self) -> np.ndarray:
        """The state at the end of the rollout."""
        return self.x[-1]

    @property
    def duration(self) -> float:
        """Simulated duration of the rollout."""
        return float(self.t[-1] - self.t[0])


@runtime_checkable
class Environment(Protocol):
    """A world the planner can act in.

    Implementations: :class:`prts_verify.envs.ode_world.ODEWorld`,
    :class:`prts_verify.envs.mujoco_world.MuJoCoWorld`.
    """

    @property
    def state_dim(self) -> int:
        """Number of states ``n``."""
        ...

    @property
    def control_dim(self) -> int:
        """Number of controls ``m``."""
        ...

    @property
    def time(self) -> float:
        """Simulated time since the last ``reset``."""
        ...

    @property
    def state(self) -> np.ndarray:
        """The current state (a copy)."""
        ...

    def reset(self, x0: np.ndarray, *, seed: int | None = None) -> Observation:
        """Place the system at ``x0`` (time 0); ``seed`` fixes every random choice of the world."""
        ...

    def step(self, u: np.ndarray, dt: float) -> StepResult:
        """Apply the constant control ``u`` for ``dt`` seconds."""
        ...

    def run_feedback(
        self,
        policy: Policy,
        *,
        t_max: float,
        region: tuple[np.ndarray, np.ndarray],
        record_dt: float = 0.05,
    ) -> Rollout:
        """Run ``u = policy(x)`` until the state leaves ``region = (H, h)`` (``H x <= h``) or
        ``t_max`` seconds pass. Raises :class:`~prts_verify.errors.SimulationDivergedError`
        when the simulation blows up.

        Parameters
        ----------
        record_dt : float
            Interval in seconds between recorded samples of the rollout.
        """
        ...


class BoxWorld:
    """What every shipped world states the same way: its dimensions and its state box.

    A world sets ``_n`` and ``_m`` (state and control dimensions) and ``_lower``, ``_upper``
    (float arrays, the corners of its state box); the properties below then follow, so the
    ODE world, the terrain world and the MJCF world do not each retype them.
    """

    _n: int
    _m: int
    _lower: np.ndarray
    _upper: np.ndarray

    @property
    def state_dim(self) -> int:
        """Number of states ``n``."""
        return self._n

    @property
    def control_dim(self) -> int:
        """Number of controls ``m``."""
        return self._m

    @property
    def lower(self) -> np.ndarray:
        """Lower corner of the state box (a copy)."""
        return self._lower.copy()

    @property
    def upper(self) -> np.ndarray:
        """Upper corner of the state box (a copy)."""
        return self._upper.copy()

    @property
    def domain(self) -> tuple[np.ndarray, np.ndarray]:
        """The state box ``(lower, upper)`` (copies)."""
        return self._lower.copy(), self._upper.copy()


class StatedVelocityBound:
    """A world whose velocity measurements carry a *stated* error bound (``[world] velocity_error``).

    A MuJoCo world bounds nothing about its measurements itself: the control-affine abstraction
    is the user's. With a stated bound (:meth:`state_velocity_error`) the world offers
    ``velocity_errors(X, U, Xdot)``, the per-sample bounds the data-driven model bounds need
    (:mod:`prts_verify.dynamics.data_bounds`); without one it offers none (``velocity_errors``
    is ``None``), and identified models carry no data bound there. A world with a bound of its own
    (the ODE world: the rounding of ``f + g u``) overrides ``velocity_errors`` and adds the stated
    bound to it.
    """

    _stated_velocity_error: float | None = None

    def state_velocity_error(self, eps: float) -> None:
        """Take ``eps >= 0`` as the bound of every velocity measurement's 2-norm error."""
        e = float(eps)
        if not math.isfinite(e) or e < 0:
            raise DimensionError(f"velocity error bound must be finite and >= 0, got {eps!r}")
        self._stated_velocity_error = e

    @property
    def velocity_errors(self) -> Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray] | None:
        """``velocity_errors(X, U, Xdot)`` -> the stated bound per sample, or None when none was stated."""
        if self._stated_velocity_error is None:
            return None
        eps = self._stated_velocity_error
        return lambda X, U, Xdot: np.full(np.asarray(X).shape[0], eps)
