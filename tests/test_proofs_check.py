"""proofs_check runs inside the suite: all checks PASS, and a check CAN fail."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import proofs_check
from proofs_check.core import Status
from proofs_check.numeric_checks import numeric_checks


def test_all_checks_pass_with_a_small_sample() -> None:
    results = proofs_check.run_all(samples=600, seed=1)
    failed = [r.name for r in results if r.status is not Status.PASS]
    assert not failed, failed
    names = {r.name for r in results}
    for expected in ("appendix_a_eps_c", "erratum4_tight_delta", "erratum4_identity", "prop1_b_part_signs",
                     "narrow_reduces_to_simple", "appendix_a_taylor_integral", "paper_example_lipschitz"):
        assert expected in names
    table = proofs_check.format_table(results)
    assert "Errata confirmed" in table and "0 failed" in table


def test_understated_constants_make_the_bound_checks_fail() -> None:
    results = {r.name: r for r in numeric_checks(samples=600, seed=2, constant_scale=0.5)}
    for name in ("appendix_a_eps_A", "appendix_a_eps_B", "erratum4_tight_delta", "nonlinear_margin"):
        assert results[name].status is Status.FAIL, name
        assert results[name].worst_ratio > 1.0


def test_command_line_exit_code() -> None:
    root = Path(__file__).resolve().parents[1]
    proc = subprocess.run(
        [sys.executable, "-m", "proofs_check", "--samples", "240", "--seed", "3"],
        cwd=root, capture_output=True, text=True, timeout=300,
        env={"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin"},
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "passed, 0 failed" in proc.stdout
