"""One composition of a mission for the command line and the sweep, with one precedence rule:
PlannerConfig's defaults < the world's needs < the problem file's [mission] < the run's settings."""

from __future__ import annotations

import json

import pytest

from prts_verify.campaigns.tasks import run_mission_task
from prts_verify.cli import main
from prts_verify.planning import PlannerConfig, prepare_mission
from prts_verify.problems import parse_problem

# A two-by-two problem that reaches in a few iterations; the file states sysid_dt (the ODE
# world's default is 0.001) and the bounds.
_DOC = """
name = "small"
[system]
state = ["x1", "x2"]
control = ["u1", "u2"]
f = ["-0.5", "-0.5"]
g = [["1", "0"], ["0", "1"]]
L_df = 0.0
L_g = 0.0
[partition]
lower = [0, 0]
upper = [2, 2]
shape = [2, 2]
[control_set]
lower = [-2, -2]
upper = [2, 2]
[mission]
start = [0.5, 0.5]
target = [1.5, 1.5]
sysid_samples = 30
sysid_dt = 0.002
bounds = "paper"
seed = 3
"""


@pytest.fixture
def small(tmp_path):
    path = tmp_path / "small.toml"
    path.write_text(_DOC, encoding="utf-8")
    return path


def _problem(path):
    import tomllib

    return parse_problem(tomllib.loads(path.read_text(encoding="utf-8")), source=str(path))


def test_the_problem_file_wins_over_the_world_and_the_run_over_the_file(small):
    problem = _problem(small)
    prepared = prepare_mission(problem, "ode")
    assert prepared.setup.planner_overrides["sysid_dt"] == 0.001  # what the ODE world would use
    cfg = prepared.config
    assert cfg.sysid_dt == 0.002 and cfg.bounds == "paper" and cfg.seed == 3  # the file's
    assert prepared.ground_truth_edges is None  # the ODE world's comes from its f, g
    stated = prepare_mission(problem, "ode", seed=5, settings={"bounds": "tight", "soundness": None}).config
    assert (stated.bounds, stated.seed, stated.soundness, stated.sysid_dt) == ("tight", 5, cfg.soundness, 0.002)


def test_from_problem_orders_defaults_file_and_overrides(small):
    problem = _problem(small)
    assert PlannerConfig.from_problem(problem, defaults={"sysid_dt": 0.01, "settle_time": 0.7}).sysid_dt == 0.002
    assert PlannerConfig.from_problem(problem, defaults={"settle_time": 0.7}).settle_time == 0.7
    assert PlannerConfig.from_problem(problem, defaults={"sysid_dt": 0.01}, sysid_dt=0.004).sysid_dt == 0.004


def test_the_command_line_and_the_sweep_run_the_file_s_sysid_dt(small, tmp_path):
    # The bug this composition fixes: the command line merged the world's defaults after the
    # file's keys, so [mission] sysid_dt was silently ignored (runs with and without it were
    # bit-identical); the sweep forced the world's step on top of everything.
    out = tmp_path / "run"
    assert main(["mission", str(small), "--env", "ode", "--out", str(out), "--quiet"]) == 0
    cli = json.loads((out / "mission.json").read_text())
    assert cli["config"]["sysid_dt"] == 0.002 and cli["config"]["seed"] == 3
    pair = {"start": [0.5, 0.5], "target": [1.5, 1.5], "start_cell": [0, 0], "target_cell": [1, 1], "hops": 2}
    row = run_mission_task(str(small), 0, pair, 3, "paper", "pwa", str(tmp_path / "sweep"))
    swept = json.loads((tmp_path / "sweep" / "missions" / "pair000_seed3_cautious_paper_pwa" / "mission.json").read_text())
    assert row["status"] == cli["status"] and swept["config"]["sysid_dt"] == 0.002


def test_transit_and_the_lookahead_switch_off_from_the_file_and_the_command_line(small, tmp_path):
    # Issue of a new user's Van der Pol: neither the problem file nor the CLI could turn transit
    # identification off. Now both can, and the lookahead too; an unset key keeps the planner's needs.
    import tomllib

    doc = tomllib.loads(small.read_text(encoding="utf-8"))
    assert PlannerConfig.from_problem(parse_problem(doc)).transit is None  # the planner decides
    doc["mission"].update(transit=False, lookahead_radius=0)
    cfg = PlannerConfig.from_problem(parse_problem(doc))
    assert cfg.transit is False and cfg.lookahead_radius == 0.0
    for bad, match in (({"transit": "no"}, "mission.transit"), ({"lookahead_radius": -1}, "mission.lookahead_radius")):
        d = tomllib.loads(small.read_text(encoding="utf-8"))
        d["mission"].update(bad)
        with pytest.raises(Exception, match=match):
            parse_problem(d)
    out = tmp_path / "run"
    assert main(["mission", str(small), "--env", "ode", "--out", str(out), "--quiet", "--transit", "off",
                 "--lookahead-radius", "0"]) == 0
    cfg_json = json.loads((out / "mission.json").read_text())["config"]
    assert cfg_json["transit"] is False and cfg_json["lookahead_radius"] == 0.0
    with pytest.raises(SystemExit):
        main(["mission", str(small), "--out", str(out), "--lookahead-radius", "-2"])


@pytest.mark.parametrize("drift, held", [("0.4", True), ("1.0", False)])
def test_the_ending_says_whether_the_final_approach_held_the_state(drift, held):
    # "reached" is the goal cell entered; x* need not be an equilibrium the controls can hold.
    # A current of 0.4 against controls of 0.3 drifts the state 0.18 past x* in the 3 s of the
    # approach, still in the goal cell; a current of 1.0 carries it out of the box. The ending
    # says which, instead of "in the goal cell" for both.
    doc = {"name": "t", "system": {"state": ["x1", "x2"], "control": ["u1", "u2"], "f": [drift, "0"],
                                   "g": [["1", "0"], ["0", "1"]], "L_df": 0.0, "L_g": 0.0},
           "partition": {"lower": [0, 0], "upper": [4, 2], "shape": [2, 1]},
           "control_set": {"lower": [-0.3, -1], "upper": [0.3, 1]},
           "mission": {"start": [0.5, 1.0], "target": [2.5, 1.0], "sysid_samples": 30}}
    log = prepare_mission(parse_problem(doc), "ode").mission().run().log
    assert log.status == "reached" and log.ending["approach_held"] is held
    if held:
        assert log.ending["final_cell"] == [1, 0] and "held the state there" in log.ending["reason"]
    else:
        assert log.ending["final_cell"] is None and "left the state box" in log.ending["reason"]
    assert f"{log.final_distance:.3g} from x*" in log.ending["reason"]
