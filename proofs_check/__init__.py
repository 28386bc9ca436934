"""Machine checks of the paper's derivations, one per lemma or step, named after it.

Run ``python -m proofs_check`` (options ``--samples N``, default 10^4 random systems, and
``--seed``); from code, :func:`run_all`. Symbolic checks (sympy) cover the identities and
integrals; randomized checks on systems with Lipschitz constants known by construction
(:mod:`prts_verify.dynamics.random_systems`) cover the inequalities, and report how tight each
bound is (the largest ratio actual / bound). Findings are errata confirmed by a
counterexample (docs/specification.md#section-2). See ``docs/proofs_check.md``.
"""

from __future__ import annotations

from proofs_check.core import CheckKind, CheckResult, Status, format_table
from proofs_check.numeric_checks import numeric_checks
from proofs_check.paper_example import check_paper_constants, check_paper_grid_bounds
from proofs_check.symbolic import SYMBOLIC_CHECKS

__all__ = ["CheckKind", "CheckResult", "Status", "format_table", "run_all"]


def run_all(samples: int = 10_000, seed: int = 0) -> list[CheckResult]:
    """Run every check.

    Parameters
    ----------
    samples : int
        Random systems for the randomized checks (and sample pairs for the paper's
        Lipschitz estimate, at least 2000).
    seed : int

    Returns
    -------
    list of CheckResult
    """
    results = [check() for check in SYMBOLIC_CHECKS]
    results += numeric_checks(samples=samples, seed=seed)
    results.append(check_paper_constants(samples=max(2000, samples), seed=seed))
    results.append(check_paper_grid_bounds())
    return results
