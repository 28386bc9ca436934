"""LP backends behind one small adapter.

Every LP here is a *proposal*: ``maximize c^T x subject to G x <= h``. Its answer becomes a
CERTAIN or ABSENT verdict only after a certificate built from it has been verified
(:mod:`prts_verify.reach.certificates`). Solver statuses map into :class:`LPStatus`, which
keeps "inaccurate" apart from "optimal"; only OPTIMAL answers are used.

Backends
--------
:class:`EnumerationBackend`
    Vectorized vertex enumeration: every ``p``-subset of the rows of each tiny LP is solved
    at once with numpy, infeasible points are dropped, the best remaining one is returned.
    Exact in exact arithmetic for a *pointed* feasible set with a bounded objective (the
    optimum is attained at a vertex) -- true for every LP the reach layer builds (the
    controls live in the bounded ``P_u``). It cannot detect unboundedness. Cost grows like
    ``C(R, p)``, so it is meant for the small ``m`` of this toolbox. For ``p = 2`` a
    closed-form kernel (:meth:`EnumerationBackend._solve_p2`) gives the same answers faster.
:class:`ClarabelBackend`
    One direct Clarabel call per LP (the honest naive baseline).
:class:`CvxpyBackend`
    One cvxpy model per LP, solved by Clarabel (the reference oracle of the tests).

The package: :mod:`~prts_verify.reach.lp.batch` (the adapter types),
:mod:`~prts_verify.reach.lp.enumeration` (the solver-free kernel) and
:mod:`~prts_verify.reach.lp.solvers` (the only importer of clarabel and cvxpy).
"""

from __future__ import annotations

from prts_verify.errors import DimensionError, OptionError
from prts_verify.reach.lp.batch import LPBackend, LPBatch, LPResult, LPStatus
from prts_verify.reach.lp.enumeration import EnumerationBackend
from prts_verify.reach.lp.solvers import ClarabelBackend, CvxpyBackend, clarabel_status, solve_block_diagonal

__all__ = [
    "ClarabelBackend",
    "CvxpyBackend",
    "EnumerationBackend",
    "LPBackend",
    "LPBatch",
    "LPResult",
    "LPStatus",
    "clarabel_status",
    "get_backend",
    "solve_block_diagonal",
]


def get_backend(backend: object) -> LPBackend:
    """Resolve ``"enumeration" | "clarabel" | "cvxpy"`` or pass a backend object through."""
    if isinstance(backend, str):
        table = {"enumeration": EnumerationBackend, "clarabel": ClarabelBackend, "cvxpy": CvxpyBackend}
        if backend not in table:
            raise OptionError(f"unknown LP backend {backend!r}; expected one of {sorted(table)}")
        return table[backend]()
    if not hasattr(backend, "solve"):
        raise DimensionError(f"LP backend must have a solve(batch) method, got {type(backend).__name__}")
    return backend  # type: ignore[return-value]
