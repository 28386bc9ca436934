"""Control-affine systems (sympy), centre linearizations, affine models, Lipschitz constants,
system identification (paper: eq. (dynamical system), eq. (piecewise affine), Assumption 2,
Algorithm 2)."""

from prts_verify.dynamics.affine import AffineModel
from prts_verify.dynamics.interval import UnsupportedExpressionError
from prts_verify.dynamics.lipschitz import (
    LipschitzReport,
    check_lipschitz,
    rigorous_lipschitz,
    sampled_lipschitz,
)
from prts_verify.dynamics.random_systems import RandomSystemBatch, random_system, random_system_batch
from prts_verify.dynamics.sysid import Identification, fit_affine, identify, velocity_error_bound
from prts_verify.dynamics.system import ControlAffineSystem

__all__ = [
    "AffineModel",
    "ControlAffineSystem",
    "Identification",
    "LipschitzReport",
    "RandomSystemBatch",
    "UnsupportedExpressionError",
    "check_lipschitz",
    "fit_affine",
    "identify",
    "random_system",
    "random_system_batch",
    "rigorous_lipschitz",
    "sampled_lipschitz",
    "velocity_error_bound",
]
