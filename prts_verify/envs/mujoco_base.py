"""What the two MuJoCo worlds share: the clock of a stepped MuJoCo model.

:class:`~prts_verify.envs.mujoco_world.MuJoCoWorld` (the terrain and its robot) and
:class:`~prts_verify.envs.mjcf_world.MJCFWorld` (a user's own model) both step an ``MjData``
in physics steps of ``dt_physics`` and hold each control for ``control_steps`` of them. This
module holds the properties that follow from that, so the two worlds state them once; it does
not import mujoco itself (only the worlds do).
"""

from __future__ import annotations

from typing import Any

__all__ = ["MuJoCoClock"]


class MuJoCoClock:
    """The time properties of a world stepping a MuJoCo model.

    The world sets ``_data`` (its ``mujoco.MjData``), ``_dt`` (the model's physics step, s)
    and ``_control_steps`` (physics steps per control period).
    """

    _data: Any
    _dt: float
    _control_steps: int

    @property
    def time(self) -> float:
        """Simulated time since the last ``reset``."""
        return float(self._data.time)

    @property
    def dt_physics(self) -> float:
        """The physics time step of the model."""
        return self._dt

    @property
    def control_dt(self) -> float:
        """The control period: a control is held this long."""
        return self._control_steps * self._dt
