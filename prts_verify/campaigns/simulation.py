"""Closed loops of the TRUE dynamics for nonlinear CERTAIN verdicts (the ODE world)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from prts_verify.campaigns.settings import CampaignSettings
from prts_verify.envs.ode_world import ODEWorld
from prts_verify.errors import PrtsError
from prts_verify.geometry import Polytope
from prts_verify.numeric import SIM_EVENT_TOL, T0_ABS_TOL, T0_REL_TOL
from prts_verify.partition import GridPartition
from prts_verify.reach import (
    synthesize_feedback,
    time_bound,
)

#: Recording step floor (seconds) of a closed loop, so a tiny ``T0`` does not ask for
#: millions of samples.
_MIN_RECORD_DT = 1e-6


class _World:
    """The TRUE system behind ODEWorld, one per case (the integrator is the project's)."""

    def __init__(self, truth: Any, part: GridPartition) -> None:
        lo = np.array([float(x) for x in part.lower])
        hi = np.array([float(x) for x in part.upper])
        pad = np.maximum(hi - lo, 1.0)
        self.env = ODEWorld(truth, domain=(lo - pad, hi + pad))


def _simulate(world: _World, verdict: Any, P: Polytope, x0: np.ndarray, t_cap: float) -> dict[str, Any]:
    """One closed loop from ``x0``: returns {"ok", "inconclusive", details}."""
    law = synthesize_feedback(verdict.certificate)
    T0 = time_bound(verdict, x0)
    horizon = min(T0 * (1.0 + T0_REL_TOL) + T0_ABS_TOL, t_cap)
    env = world.env
    env.reset(x0, seed=0)
    region = (P.A_float, P.b_float)
    rec = max(horizon / 40.0, _MIN_RECORD_DT)
    try:
        roll = env.run_feedback(law, t_max=horizon, region=region, record_dt=rec)
    except PrtsError as e:
        return {"ok": False, "inconclusive": False, "why": f"simulation error: {e}", "T0": T0}
    xf = roll.final_state
    e = verdict.facet
    on_e = (P.A_float[e] @ xf - P.b_float[e]) / np.linalg.norm(P.A_float[e]) >= -10 * SIM_EVENT_TOL
    t_exit = float(roll.duration)
    info = {"T0": T0, "t_exit": t_exit, "exit_row": roll.exit_row, "reason": roll.reason, "x0": x0.tolist(),
            "x_final": xf.tolist()}
    if roll.exited and (roll.exit_row == e or on_e) and t_exit <= T0 * (1.0 + T0_REL_TOL) + T0_ABS_TOL:
        return {"ok": True, "inconclusive": False, **info}
    if roll.reason == "time" and T0 > t_cap:
        return {"ok": True, "inconclusive": True, **info}
    why = "no exit within T0" if roll.reason == "time" else f"left through facet {roll.exit_row}, not {e}"
    return {"ok": False, "inconclusive": False, "why": why, **info}


def _sim_verdict(settings: CampaignSettings, rng: np.random.Generator, world: _World, part: GridPartition,
                 key: tuple, v: Any, bounds: str, sound: str, checks: dict[str, int],
                 record: Callable[..., None]) -> None:
    _r, s, _t = key
    P = part.cell(s)
    lo, hi = P.box_float
    for _ in range(settings.starts):
        x0 = lo + (hi - lo) * rng.uniform(0.02, 0.98, len(lo))
        out = _simulate(world, v, P, x0, settings.t_cap)
        checks["trajectories"] += 1
        if out["inconclusive"]:
            checks["trajectories_inconclusive"] += 1
        if not out["ok"]:
            record("closed_loop", bounds, sound, key, v, {k2: out[k2] for k2 in out if k2 not in ("ok",)}
                   | {"controls": np.asarray(v.certificate.controls).tolist()})
