"""Result values and the table printer of ``proofs_check``."""

from __future__ import annotations

import enum
from dataclasses import dataclass

__all__ = ["Status", "CheckKind", "CheckResult", "format_table"]


class Status(enum.Enum):
    """Outcome of one check."""

    PASS = "PASS"
    FAIL = "FAIL"


class CheckKind(enum.Enum):
    """How a step is checked: an identity or integral (sympy), an inequality (random
    systems), or a finding about the paper (an erratum confirmed by a counterexample)."""

    SYMBOLIC = "symbolic"
    NUMERIC = "numeric"
    FINDING = "finding"


@dataclass(frozen=True)
class CheckResult:
    """One checked lemma or derivation step.

    Attributes
    ----------
    name : str
        Named after the step (``appendix_a_eps_c``, ``erratum4_identity``, ...).
    lemma : str
        Where it is in the paper or in docs/specification.md.
    kind : CheckKind
    status : Status
    detail : str
        What was checked and what was seen.
    samples : int
        Random systems (or cases) drawn; 0 for symbolic checks.
    worst_ratio : float or None
        Largest observed ``actual / bound`` (<= 1 means the bound held; near 1 means tight).
    errata : tuple of int
        Errata of docs/specification.md#section-2 that this check confirms.
    """

    name: str
    lemma: str
    kind: CheckKind
    status: Status
    detail: str
    samples: int = 0
    worst_ratio: float | None = None
    errata: tuple[int, ...] = ()

    @property
    def passed(self) -> bool:
        return self.status is Status.PASS


def format_table(results: list[CheckResult]) -> str:
    """The PASS/FAIL table printed by ``python -m proofs_check``."""
    w_name = max(len("check"), *(len(r.name) for r in results))
    w_lemma = max(len("paper step"), *(len(r.lemma) for r in results))
    head = f"{'status':6s}  {'check':{w_name}s}  {'kind':8s}  {'paper step':{w_lemma}s}  {'samples':>7s}  {'worst ratio':>11s}"
    lines = [head, "-" * len(head)]
    for r in results:
        ratio = "" if r.worst_ratio is None else f"{r.worst_ratio:.6f}"
        lines.append(
            f"{r.status.value:6s}  {r.name:{w_name}s}  {r.kind.value:8s}  {r.lemma:{w_lemma}s}  "
            f"{r.samples:>7d}  {ratio:>11s}"
        )
    lines.append("")
    for r in results:
        lines.append(f"[{r.status.value}] {r.name}: {r.detail}")
    errata = sorted({e for r in results if r.passed for e in r.errata})
    lines.append("")
    lines.append("Errata confirmed (docs/specification.md#section-2): " + (", ".join(str(e) for e in errata) if errata else "none"))
    n_fail = sum(not r.passed for r in results)
    lines.append(f"{len(results) - n_fail} passed, {n_fail} failed")
    return "\n".join(lines)
