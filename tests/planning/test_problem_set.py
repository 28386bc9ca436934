"""The problem set's trap sweeps (slow tier): the default planner against Algorithm 1 on the
detour pairs, with the answers measured when the planner was built (docs/planning.md, issue 12c).

Missions are deterministic (seeded worlds, seeded identification, fixed pairs), so the floors
below are the measured success counts; a change that loses a detour the planner used to reach
fails here and has to say why in the docs.
"""

from __future__ import annotations

import pytest

from prts_verify.campaigns.sweep import run_sweep

# (problem, soundness) -> (cautious reached at least, Algorithm 1 reached) on 10 detour pairs, seed 0.
MEASURED = {
    ("vortex", "nonlinear"): (9, 2),
    ("vortex", "pwa"): (7, 0),
    ("saddle", "nonlinear"): (10, 9),
}


@pytest.mark.slow
@pytest.mark.parametrize("problem,soundness", sorted(MEASURED))
def test_the_default_planner_reaches_the_trap_detours_algorithm_1_misses(problem, soundness, tmp_path):
    res = run_sweep(problem, pairs=10, bounds=("tight",), soundness=(soundness,), planners=("cautious", "paper"),
                    pairs_kind="detour", out=tmp_path, progress=False)
    by = {p: [r for r in res.rows if r["planner"] == p] for p in ("cautious", "paper")}
    assert all(len(rows) == 10 for rows in by.values())
    assert all(r["detour"] for rows in by.values() for r in rows)  # detour pairs, as asked
    reached = {p: sum(r["status"] == "reached" for r in rows) for p, rows in by.items()}
    floor, paper = MEASURED[(problem, soundness)]
    assert reached["cautious"] >= floor, (reached, [r["ending"] for r in by["cautious"]])
    assert reached["cautious"] > reached["paper"] or reached["paper"] == 10
    assert reached["paper"] == paper  # Algorithm 1 as written is unchanged by the planner work
    # No default-planner mission ends by exhausting its budget; every row counts its sink entries.
    assert not any(r["status"] == "budget_exhausted" for r in by["cautious"])
    assert all(isinstance(r["sink_entries"], int) for rows in by.values() for r in rows)
