"""Settings of the MuJoCo terrain world as frozen values (numpy only, no mujoco).

One :class:`TerrainSettings` holds every terrain parameter with its single default, read
by :func:`prts_verify.envs.terrain.generate_terrain` and by the world; one
:class:`RobotSettings` chooses the robot. Before these existed the thirteen terrain
parameters were repeated (and their defaults had drifted apart) in two signatures.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass

from prts_verify.errors import DimensionError, NonFiniteError

__all__ = ["RobotKind", "RobotSettings", "TerrainSettings", "ROVER", "SERVO", "DEFAULT_TERRAIN"]


def _finite(name: str, v: float, *, positive: bool = False, nonneg: bool = False) -> float:
    v = float(v)
    if not math.isfinite(v):
        raise NonFiniteError(f"{name} must be finite, got {v!r}")
    if positive and v <= 0:
        raise DimensionError(f"{name} must be positive, got {v!r}")
    if nonneg and v < 0:
        raise DimensionError(f"{name} must be >= 0, got {v!r}")
    return v


@dataclass(frozen=True)
class TerrainSettings:
    """Every parameter of a generated terrain (see :func:`~prts_verify.envs.terrain.generate_terrain`).

    Attributes
    ----------
    bump_height : float
        Largest bump amplitude in metres (amplitudes uniform in ``[0.3, 1]`` times it, random sign).
    bump_count : int
        Number of random bumps (ignored when ``bumps`` is given).
    bump_width : float
        Typical bump standard deviation in metres (uniform in ``[0.6, 1.6]`` times it).
    bumps : tuple of Bump or None
        Explicit bumps replacing the random ones.
    friction_patches : int or tuple of FrictionPatch
        Number of random rectangular patches, or explicit patches.
    base_friction : float
        Friction coefficient outside every patch.
    friction_range : (float, float)
        Range of the random patch coefficients.
    margin : float
        Terrain beyond the state box on every side (m).
    tile_size : float
        Friction-tile edge (m).
    tile_samples : int
        Height samples per tile edge.
    """

    # Forty hills and dips up to 1.2 m over 1-2 m: about a quarter of the cells have a slope
    # component above 0.45, more than the rover's motor can climb. Coefficients are those of rolling resistance
    # (0.05 on firm ground, mud patches up to 0.3), not of a block sliding on the ground.
    bump_height: float = 1.2
    bump_count: int = 40
    bump_width: float = 1.2
    bumps: tuple | None = None
    friction_patches: int | tuple = 6
    base_friction: float = 0.05
    friction_range: tuple[float, float] = (0.02, 0.3)
    margin: float = 2.0
    tile_size: float = 1.0
    tile_samples: int = 9

    def __post_init__(self) -> None:
        # Sequences become tuples so the value is hashable and cannot change under the world.
        if self.bumps is not None and not isinstance(self.bumps, tuple):
            object.__setattr__(self, "bumps", tuple(self.bumps))
        if isinstance(self.friction_patches, Sequence) and not isinstance(self.friction_patches, tuple):
            object.__setattr__(self, "friction_patches", tuple(self.friction_patches))
        object.__setattr__(self, "friction_range", tuple(float(v) for v in self.friction_range))


#: The terrain of ``--env mujoco`` (the rover's default).
DEFAULT_TERRAIN = TerrainSettings()


class RobotKind(enum.Enum):
    """How the robot's commands become motion."""

    ROVER = "rover"  #: bounded motor force against viscous and Coulomb resistance (the default)
    SERVO = "servo"  #: the former stiff velocity servo, kept for comparison


@dataclass(frozen=True)
class RobotSettings:
    """The robot of the terrain world.

    Both kinds are a sphere of ``radius`` and ``mass`` on slide joints ``x, y`` (actuated) and
    ``z`` (free: it rides the terrain under gravity and contact).

    ``ROVER``: each command ``u_k`` (clipped to ``[-u_max, u_max]``) is a motor force
    ``F_k = gain * u_k`` (so ``|F_k| <= gain * u_max``); the planar joints carry viscous
    ``damping`` (N s/m, the drive train and the ground's rolling resistance), and the contact
    adds Coulomb friction with the tile's coefficient. On flat ground the robot settles in
    ``mass / damping`` seconds at ``gain * u / damping`` m/s; a slope ``s`` pushes it
    downhill at ``mass * 9.81 * s / damping`` m/s, and the tile's friction costs
    ``mu * mass * 9.81 / damping`` m/s against the motion. With the defaults the motor force
    is at most 5 N (0.51 of the robot's weight), the time constant 0.1 s and the top speed
    0.5 m/s, while a slope of 0.45 alone pushes downhill at 0.44 m/s: hills and valleys
    decide which moves are possible, and mud (``mu`` near 0.3) costs 0.29 m/s.

    ``SERVO``: velocity actuators ``F = servo_rate * mass * (r - v)`` toward the target
    ``r = u`` (the earlier world; the terrain barely shows through a stiff servo).
    """

    kind: RobotKind = RobotKind.ROVER
    radius: float = 0.15
    mass: float = 1.0
    gain: float = 1.0
    u_max: float = 5.0
    damping: float = 10.0
    servo_rate: float = 50.0

    def __post_init__(self) -> None:
        if not isinstance(self.kind, RobotKind):
            try:
                object.__setattr__(self, "kind", RobotKind(self.kind))
            except ValueError as e:
                raise DimensionError(f"RobotSettings.kind: expected one of {[k.value for k in RobotKind]}, got {self.kind!r}") from e
        for name in ("radius", "mass", "gain", "u_max", "damping", "servo_rate"):
            _finite(f"RobotSettings.{name}", getattr(self, name), positive=True)

    @property
    def time_constant(self) -> float:
        """Seconds for the velocity to settle by a factor e (``mass / damping`` or ``1 / servo_rate``)."""
        return self.mass / self.damping if self.kind is RobotKind.ROVER else 1.0 / self.servo_rate

    @property
    def top_speed(self) -> float:
        """Steady speed on flat frictionless ground at ``|u_k| = u_max`` (m/s)."""
        return self.gain * self.u_max / self.damping if self.kind is RobotKind.ROVER else self.u_max


ROVER = RobotSettings()
SERVO = RobotSettings(kind=RobotKind.SERVO)
