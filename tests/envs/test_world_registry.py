"""The world registry: one construction per world, the mismatch error, one probe per world."""

from __future__ import annotations

import numpy as np
import pytest

from prts_verify.errors import WorldError
from prts_verify.planning.worlds import WORLDS, make_world
from prts_verify.problems import builtin_problem, parse_problem
from prts_verify.problems.loader import BUILTIN_DIR


def _pendulum_without_table():
    import tomllib

    doc = tomllib.loads((BUILTIN_DIR / "pendulum_mujoco.toml").read_text())
    del doc["world"]
    return parse_problem(doc, source=str(BUILTIN_DIR / "pendulum_mujoco.toml"))


def test_registry_names_every_world():
    assert {"ode", "mujoco"} <= set(WORLDS)
    with pytest.raises(WorldError, match="unknown world 'gazebo'"):
        make_world(builtin_problem("paper"), "gazebo")


def test_mujoco_on_a_problem_that_is_not_the_terrain_robots_is_an_error():
    with pytest.raises(WorldError, match=r"no \[world.mujoco\] table"):
        make_world(_pendulum_without_table(), "mujoco")


def test_cli_reports_the_mismatch(capsys, tmp_path):
    from prts_verify.cli import main

    src = (BUILTIN_DIR / "pendulum_mujoco.toml").read_text().split("\n[world.mujoco]")[0]
    f = tmp_path / "pendulum.toml"
    f.write_text(src)
    assert main(["mission", str(f), "--env", "mujoco", "--out", str(tmp_path / "out")]) == 2
    assert "WorldError" in capsys.readouterr().err
    assert main(["lipschitz", str(f), "--env", "mujoco"]) == 2


def test_ode_world_overrides_nothing_but_its_step():
    setup = make_world(builtin_problem("paper"), "ode")
    assert setup.probe is None and dict(setup.planner_overrides) == {"sysid_dt": 0.001}


@pytest.mark.mujoco
def test_probe_is_the_missions_world(capsys):
    """`lipschitz --env mujoco` reports exactly the constants `mission --env mujoco` assumes."""
    from prts_verify.cli import main

    problem = builtin_problem("pendulum_mujoco")
    setup = make_world(problem, "mujoco", seed=3, probe_grid=2)
    assert setup.planner_overrides["L_df"] == setup.L_df == setup.probe.L_df
    assert setup.probe.samples == 4 * 30 and setup.probe.safety == 2.0
    again = make_world(problem, "mujoco", seed=3, probe_grid=2)
    assert again.probe.L_df_estimate == setup.probe.L_df_estimate  # deterministic
    assert main(["lipschitz", "pendulum_mujoco", "--env", "mujoco", "--seed", "3", "--grid", "2"]) == 0
    out = capsys.readouterr().out
    assert f"= {setup.probe.L_df:.4g}" in out and "120 local samples" in out


@pytest.mark.mujoco
def test_terrain_world_construction_is_shared_and_seeded():
    from prts_verify.planning.worlds import WorldOptions, _terrain_world

    p = builtin_problem("paper")
    a, _, _ = _terrain_world(p, WorldOptions(seed=5))
    b, _, _ = _terrain_world(p, WorldOptions(seed=5))
    assert a.mjcf == b.mjcf and a.robot == b.robot
    c, _, _ = _terrain_world(p, WorldOptions(seed=5, robot="servo"))
    assert c.robot.kind.value == "servo"
    with pytest.raises(WorldError, match="robot"):
        _terrain_world(p, WorldOptions(robot="tank"))
    assert np.array_equal(a.terrain_info().heights, b.terrain_info().heights)
