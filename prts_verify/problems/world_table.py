"""The ``[world]`` table of a problem file: the user's own MuJoCo model (``[world.mujoco]``).

.. code-block:: toml

    [world.mujoco]
    model = "pendulum.xml"              # path relative to the problem file
    state = ["qpos:hinge", "qvel:hinge"]  # per state symbol: qpos/qvel of a joint, or sensor:NAME
    control = ["motor"]                 # one actuator per control symbol
    control_period = 0.02               # seconds, a multiple of the model's timestep

Parsed here (plain data, no mujoco) so that a malformed table is a
:class:`~prts_verify.errors.ProblemFileError` at load time; whether the names exist in the
model is checked when the world is built (:class:`~prts_verify.errors.WorldError`).
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from prts_verify.errors import ProblemFileError

__all__ = ["StateKind", "StateSource", "MuJoCoModelSpec", "parse_velocity_error", "parse_world_table"]

_WORLD_KEYS = {"mujoco", "velocity_error"}
_MUJOCO_KEYS = {"model", "state", "control", "control_period"}


class StateKind(enum.Enum):
    """Where a state symbol is read from."""

    QPOS = "qpos"  #: the position of a 1-dof (hinge or slide) joint
    QVEL = "qvel"  #: the velocity of a 1-dof joint
    SENSOR = "sensor"  #: a scalar sensor


@dataclass(frozen=True)
class StateSource:
    """One state symbol's source: ``kind`` and the joint's or sensor's name."""

    kind: StateKind
    name: str

    def __str__(self) -> str:
        return f"{self.kind.value}:{self.name}"


@dataclass(frozen=True)
class MuJoCoModelSpec:
    """A validated ``[world.mujoco]`` table."""

    model: Path
    state: tuple[StateSource, ...]
    control: tuple[str, ...]
    control_period: float


def _source(entry: object, key: str) -> StateSource:
    if not isinstance(entry, str) or ":" not in entry:
        raise ProblemFileError(f"{key}: expected 'qpos:JOINT', 'qvel:JOINT' or 'sensor:NAME', got {entry!r}")
    kind, name = entry.split(":", 1)
    try:
        k = StateKind(kind.strip())
    except ValueError as e:
        raise ProblemFileError(f"{key}: unknown source {kind!r} in {entry!r} (expected qpos, qvel or sensor)") from e
    if not name.strip():
        raise ProblemFileError(f"{key}: {entry!r} names no joint or sensor")
    return StateSource(k, name.strip())


def parse_world_table(value: object, *, source: str, n: int, m: int) -> MuJoCoModelSpec | None:
    """Validate the ``[world]`` table of a problem with ``n`` states and ``m`` controls.

    Returns ``None`` when the table has no ``mujoco`` entry.

    Parameters
    ----------
    value : object
        The ``[world]`` table as parsed from TOML (``None`` when absent).
    source : str
        Where it came from, for error messages.

    Raises
    ------
    ProblemFileError
        Unknown keys, wrong counts, a bad control period.
    """
    if not isinstance(value, Mapping):
        raise ProblemFileError(f"world: expected a table, got {type(value).__name__}")
    unknown = sorted(set(value) - _WORLD_KEYS)
    if unknown:
        raise ProblemFileError(f"[world]: unknown key(s) {', '.join(unknown)} (allowed: {', '.join(sorted(_WORLD_KEYS))})")
    t: Any = value.get("mujoco")
    if t is None:
        return None
    if not isinstance(t, Mapping):
        raise ProblemFileError(f"world.mujoco: expected a table, got {type(t).__name__}")
    unknown = sorted(set(t) - _MUJOCO_KEYS)
    if unknown:
        raise ProblemFileError(f"[world.mujoco]: unknown key(s) {', '.join(unknown)} (allowed: {', '.join(sorted(_MUJOCO_KEYS))})")
    for k in sorted(_MUJOCO_KEYS):
        if k not in t:
            raise ProblemFileError(f"world.mujoco.{k}: missing key")
    model = t["model"]
    if not isinstance(model, str) or not model:
        raise ProblemFileError(f"world.mujoco.model: expected a file name, got {model!r}")
    base = Path(source).resolve().parent if source else Path.cwd()
    # Existence is checked when the world is built (a WorldError): a mission log keeps a copy of
    # the problem file elsewhere, and redrawing its figures must not need the model.
    path = (base / model).resolve()
    st = t["state"]
    if not isinstance(st, list) or len(st) != n:
        got = len(st) if isinstance(st, list) else type(st).__name__
        raise ProblemFileError(f"world.mujoco.state: expected {n} entries (one per state symbol), got {got}")
    state = tuple(_source(e, f"world.mujoco.state[{i}]") for i, e in enumerate(st))
    if len(set(state)) != len(state):
        raise ProblemFileError(f"world.mujoco.state: entries must be distinct, got {st}")
    ct = t["control"]
    if not isinstance(ct, list) or len(ct) != m or not all(isinstance(c, str) and c for c in ct):
        raise ProblemFileError(f"world.mujoco.control: expected {m} actuator names (one per control symbol), got {ct!r}")
    if len(set(ct)) != len(ct):
        raise ProblemFileError(f"world.mujoco.control: actuator names must be distinct, got {ct}")
    cp = t["control_period"]
    if isinstance(cp, bool) or not isinstance(cp, (int, float)) or not math.isfinite(cp) or cp <= 0:
        raise ProblemFileError(f"world.mujoco.control_period: expected a positive number of seconds, got {cp!r}")
    return MuJoCoModelSpec(model=path, state=state, control=tuple(ct), control_period=float(cp))


def parse_velocity_error(value: object) -> float | None:
    """``[world] velocity_error``: a stated bound on every velocity measurement's error, or None.

    The number bounds :math:`\\|\\dot x_k - (f(x_k) + g(x_k) u_k)\\|_2` for every sample a world
    reports, in state units per second. It is an assumption, like ``L_df``: identified models
    then get a data-driven error bound in worlds that bound nothing themselves (MuJoCo), and every
    identification checks its own samples against it (docs/reach.md#identified-models).

    Parameters
    ----------
    value : object
        The ``[world]`` table as parsed from TOML (``None`` when absent).
    """
    if not isinstance(value, Mapping) or "velocity_error" not in value:
        return None
    v = value["velocity_error"]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
        raise ProblemFileError(f"world.velocity_error: expected a number >= 0 (state units per second, the 2-norm "
                               f"bound of each measured velocity's error), got {v!r}")
    return float(v)
