"""The campaign's batched checks give the per-verdict answers: the fast HiGHS oracle equals
``scipy.optimize.linprog`` bit for bit, and the batched rigorous float check of the CERTAIN
certificates equals ``Certificate.verify(exact=False)`` one by one, on every call of a campaign."""

from __future__ import annotations

import math

import prts_verify.campaigns.checks as checks
import prts_verify.campaigns.oracles as oracles
from prts_verify.campaigns import run_soundness_campaign


def test_batched_checks_equal_the_reference(monkeypatch):
    seen = {"oracle": 0, "infeasible": 0, "verify": 0}
    bad = []
    fast_oracle, batch_verify = oracles._oracle_vertex_margin_fast, oracles._verify_controls_float_batch

    def oracle(*args):
        x, y = fast_oracle(*args), oracles._oracle_vertex_margin(*args)
        seen["oracle"] += 1
        seen["infeasible"] += x == -math.inf
        if not (x == y or (math.isnan(x) and math.isnan(y))):
            bad.append(("oracle", x, y))
        return x

    def verify(certs, U):
        got, ref = batch_verify(certs, U), [c.verify(exact=False) for c in certs]
        seen["verify"] += len(certs)
        if got != ref:
            bad.append(("verify", got, ref))
        return got

    # patched where one case looks them up
    monkeypatch.setattr(checks, "_oracle_vertex_margin_fast", oracle)
    monkeypatch.setattr(checks, "_verify_controls_float_batch", verify)
    run_soundness_campaign(4, 2, seed=1, dims=(2, 3), soundness=("pwa",), pairs=24, oracle_checks=-1, progress=False)
    assert oracles._fast_highs() is not None
    assert not bad
    assert seen["oracle"] > 100 and seen["infeasible"] > 0 and seen["verify"] > 20


def test_fast_oracle_answers_without_linprog_when_optimal_or_infeasible(monkeypatch):
    calls = []
    ref = oracles._oracle_vertex_margin
    monkeypatch.setattr(oracles, "_oracle_vertex_margin", lambda *a: calls.append(a) or ref(*a))
    res = run_soundness_campaign(2, 1, seed=1, dims=(2,), soundness=("pwa",), pairs=12, oracle_checks=-1,
                                 progress=False)
    assert res.checks["absent_oracle"] > 0 and not calls


def test_fast_oracle_keeps_stdout_clean():
    # highspy.Highs() writes HiGHS's banner to the C stdout unless output is off before its
    # callbacks start; a fresh process is the only place where the banner is still due
    import os
    import pathlib
    import subprocess
    import sys

    code = ("import numpy as np; import prts_verify.campaigns.oracles as o; "
            "x = o._fast_highs().solve(np.array([1.0]), np.array([[1.0]]), np.array([2.0])); print(x.tolist())")
    root = str(pathlib.Path(oracles.__file__).resolve().parents[2])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([root, os.environ.get("PYTHONPATH", "")])}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env)
    assert out.stdout == "[2.0]\n"
