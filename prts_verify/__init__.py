"""prts_verify: sound motion planning with unknown nonlinear dynamics through predicted reachability.

The public API is re-exported here lazily, so ``import prts_verify`` stays light (no
matplotlib, cvxpy or mujoco at import time).
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

# name -> module that defines it; resolved on first attribute access (PEP 562).
_EXPORTS: dict[str, str] = {
    "errors": "prts_verify.errors",
    "Polytope": "prts_verify.geometry",
    "Facet": "prts_verify.geometry",
    "GridPartition": "prts_verify.partition",
    "PolytopePartition": "prts_verify.partition",
    "AffineModel": "prts_verify.dynamics.affine",
    "ControlAffineSystem": "prts_verify.dynamics.system",
    "EdgeClass": "prts_verify.graph",
    "PredictiveGraph": "prts_verify.graph",
    "ODEWorld": "prts_verify.envs.ode_world",
    "Problem": "prts_verify.problems",
    "load_problem": "prts_verify.problems",
    "builtin_problem": "prts_verify.problems",
    "PlannerConfig": "prts_verify.planning",
    "run_mission": "prts_verify.planning",
    "load_log": "prts_verify.planning",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'prts_verify' has no attribute {name!r}")
    mod = importlib.import_module(module)
    return mod if module.endswith(name) else getattr(mod, name)


def __dir__() -> list[str]:
    return __all__
