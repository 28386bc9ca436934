"""The paper's mission in the MuJoCo world (terrain only, the default of `make mission`)."""

from __future__ import annotations

import pytest

from prts_verify.planning import PlannerConfig, run_mission
from prts_verify.planning.worlds import make_world
from prts_verify.problems import builtin_problem


@pytest.mark.slow
@pytest.mark.mujoco
def test_paper_mission_in_mujoco_reaches_the_target():
    problem = builtin_problem("paper")
    setup = make_world(problem, "mujoco", seed=0, probe_grid=3)
    # The world states its assumptions: probed Lipschitz constants with a safety factor.
    assert setup.true_system is None and setup.L_df > 0 and any("estimated by probing" in n for n in setup.notes)
    cfg = PlannerConfig.from_problem(
        problem, L_df=setup.L_df, L_g=setup.L_g, sysid_dt=setup.sysid_dt, sysid_ridge=setup.sysid_ridge, sysid_hold=True
    )
    res = run_mission(problem, setup.env, cfg, env_name="mujoco")
    assert res.status == "reached", (res.log.summary(), res.log.notes)
    assert res.log.final_distance < 0.1
    assert res.log.cells[-1] == problem.partition.locate(problem.mission.target)
