"""A closed-loop rollout shared by the simulated worlds, with event location at the region's facets.

A world that steps a simulator in control periods of ``k`` physics steps implements the small
:class:`Stepper` protocol; :func:`run_feedback` then runs a policy under zero-order hold,
checks the end conditions at every control instant and, when a period ends outside the region
or the domain, replays it one physics step at a time from a snapshot so that the run stops
within one physics step of the boundary (event location without a root finder: the replay is
bitwise the same physics). No mujoco here: the MuJoCo worlds supply the stepper.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from prts_verify.envs.base import Policy, Rollout, RolloutReason
from prts_verify.errors import DimensionError, NonFiniteError
from prts_verify.numeric import STEP_RTOL, readonly

__all__ = ["Stepper", "StuckRule", "run_feedback", "check_region"]


class Stepper(Protocol):
    """What :func:`run_feedback` needs from a simulated world."""

    @property
    def state(self) -> np.ndarray:
        """The current state."""
        ...

    @property
    def time(self) -> float:
        """The current simulated time."""
        ...

    dt_physics: float
    control_steps: int

    def apply(self, u: np.ndarray) -> float:
        """Set the actuators for ``u``; return the speed the command asks for (stuck test)."""
        ...

    def advance(self, k: int) -> None:
        """Advance ``k`` physics steps (raises SimulationDivergedError on a blow-up)."""
        ...

    def snapshot(self) -> Any:
        """The physics state and time, to :meth:`restore` later (event location replays from it)."""
        ...

    def restore(self, snap: Any) -> None:
        """Restore a :meth:`snapshot` (physics state and time).

        Parameters
        ----------
        snap : object
            A state returned by :meth:`snapshot`.
        """
        ...

    def ended(self) -> RolloutReason | None:
        """A world-specific end (``FELL``), or None."""
        ...


class StuckRule:
    """``STUCK`` when over ``window`` seconds the state moved less than ``distance`` while the
    commands asked for at least five times that."""

    def __init__(self, window: float, distance: float) -> None:
        self.window = float(window)
        self.distance = float(distance)


def check_region(region: tuple[np.ndarray, np.ndarray], n: int) -> tuple[np.ndarray, np.ndarray]:
    """Validate ``region = (H, h)`` (``H x <= h``) for an ``n``-dimensional state."""
    H = np.asarray(region[0], dtype=np.float64)
    h = np.asarray(region[1], dtype=np.float64).reshape(-1)
    if H.ndim != 2 or H.shape[1] != n or h.shape != (H.shape[0],):
        raise DimensionError(f"run_feedback: region must be (H (k, {n}), h (k,)), got shapes {H.shape}, {h.shape}")
    if not (np.all(np.isfinite(H)) and np.all(np.isfinite(h))):
        raise NonFiniteError("run_feedback: region (H, h) has non-finite entries")
    return H, h


def run_feedback(
    sim: Stepper,
    policy: Policy,
    *,
    t_max: float,
    region: tuple[np.ndarray, np.ndarray],
    domain: tuple[np.ndarray, np.ndarray],
    m: int,
    record_dt: float = 0.05,
    stuck: StuckRule | None = None,
    locate_events: bool = True,
    call_policy: Callable[[Policy, np.ndarray], np.ndarray] | None = None,
) -> Rollout:
    """Run ``u = policy(x)``, re-evaluated every control period, until an end condition.

    End conditions, checked at every control instant in this order: the state left the
    ``domain`` box (``LEFT_DOMAIN``), left ``region`` (``EXITED``), the world's own end
    (``sim.ended()``, e.g. ``FELL``), no motion (``STUCK``, when ``stuck`` is given), or
    ``t_max`` seconds passed (``TIME``). With ``locate_events`` a period that ends outside the
    region or the domain is replayed one physics step at a time, so the run stops within one
    physics step of the boundary. Samples are recorded at the first control instant past
    every multiple of ``record_dt``, plus the start and the final instant.

    Parameters
    ----------
    call_policy : callable, optional
        ``call_policy(policy, x) -> u``, the world's own way of evaluating the policy; default:
        ``policy(x)`` with its shape and finiteness checked.

    Raises
    ------
    DimensionError, NonFiniteError
        Bad region, times, or a policy output that is not a finite ``m``-vector.
    SimulationDivergedError
        Raised by the stepper.
    """
    x = np.asarray(sim.state, dtype=np.float64)
    n = x.shape[0]
    H, h = check_region(region, n)
    t_max = float(t_max)
    if not math.isfinite(t_max) or t_max <= 0:
        raise DimensionError(f"run_feedback: t_max must be finite and positive, got {t_max!r}")
    record_dt = float(record_dt)
    if not math.isfinite(record_dt) or record_dt <= 0:
        raise DimensionError(f"run_feedback: record_dt must be finite and positive, got {record_dt!r}")
    lo, hi = (np.asarray(v, dtype=np.float64) for v in domain)
    dt = float(sim.dt_physics)
    cs = int(sim.control_steps)
    period = cs * dt

    def _policy(p: Policy, xv: np.ndarray) -> np.ndarray:
        u = np.asarray(p(xv.copy()), dtype=np.float64)
        if u.shape != (m,):
            raise DimensionError(f"run_feedback: policy(x) must return shape ({m},), got {u.shape}")
        if not np.isfinite(u).all():
            raise NonFiniteError(f"run_feedback: policy returned a non-finite command {u.tolist()} at x={xv.tolist()}")
        return u

    call = call_policy or _policy

    def inside(xv: np.ndarray) -> bool:
        return bool(np.all(lo <= xv) and np.all(xv <= hi) and (H @ xv <= h).all())

    steps_total = math.ceil(t_max / dt * (1 - STEP_RTOL))  # 1.0 / 0.002 must not become 501
    win = max(1, round(stuck.window / period)) if stuck is not None else 1
    hist_x: deque[np.ndarray] = deque(maxlen=win + 1)
    hist_cmd: deque[float] = deque(maxlen=win)
    asked = 0.0
    ts, xs, us = [], [], []
    next_rec = sim.time
    done = 0
    reason = RolloutReason.TIME
    u = call(policy, x)
    while True:
        x = np.asarray(sim.state, dtype=np.float64)
        if not (np.all(lo <= x) and np.all(x <= hi)):
            reason = RolloutReason.LEFT_DOMAIN
            break
        if not bool((H @ x <= h).all()):
            reason = RolloutReason.EXITED
            break
        end = sim.ended()
        if end is not None:
            reason = end
            break
        if stuck is not None and len(hist_x) > win:
            moved = float(np.linalg.norm(x - hist_x[0]))
            if moved < stuck.distance and asked > 5 * stuck.distance:
                reason = RolloutReason.STUCK
                break
        if done >= steps_total:
            break
        u = call(policy, x)
        if sim.time >= next_rec - 0.5 * dt:
            ts.append(sim.time)
            xs.append(x)
            us.append(u)
            next_rec += record_dt * max(1, math.ceil((sim.time - next_rec) / record_dt * (1 + STEP_RTOL)))
        ask = sim.apply(u)
        k = min(cs, steps_total - done)
        snap = sim.snapshot() if locate_events else None
        sim.advance(k)
        if locate_events and not inside(np.asarray(sim.state, dtype=np.float64)):
            sim.restore(snap)
            for j in range(1, k + 1):
                sim.advance(1)
                if not inside(np.asarray(sim.state, dtype=np.float64)):
                    k = j
                    break
        done += k
        hist_x.append(x)
        step_ask = float(ask) * period
        if len(hist_cmd) == win:
            asked -= hist_cmd[0]
        hist_cmd.append(step_ask)
        asked += step_ask
    if not ts or ts[-1] < sim.time:
        if ts:
            u = call(policy, x)  # samples pair each state with policy(state)
        ts.append(sim.time)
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
