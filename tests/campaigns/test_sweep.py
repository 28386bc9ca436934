"""Mission sweeps: reachable pairs, one real mission through the sweep, the table, JSON and plot."""

from __future__ import annotations

import json
import shutil

import networkx as nx
import pytest

from prts_verify.campaigns.pairs import choose_pairs
from prts_verify.campaigns.sweep import SweepResult, run_sweep
from prts_verify.problems import builtin_problem
from prts_verify.reach import ControlSet, ground_truth

needs_mona = pytest.mark.skipif(shutil.which("mona") is None, reason="the mona program is not installed")


@pytest.fixture(scope="module")
def paper():
    p = builtin_problem("paper")
    gt = ground_truth(p.partition, p.system(), ControlSet.from_polytope(p.P_u))
    return p, gt.existing


def test_pairs_are_reachable_in_the_ground_truth(paper):
    p, edges = paper
    pairs = choose_pairs(p, 6, seed=4, edges=edges)
    G = nx.DiGraph(edges)
    assert len({(tuple(q["start_cell"]), tuple(q["target_cell"])) for q in pairs}) == 6
    for q in pairs:
        s, t = tuple(q["start_cell"]), tuple(q["target_cell"])
        assert s != t and nx.has_path(G, s, t)
        assert p.partition.locate(q["start"]) == s and p.partition.locate(q["target"]) == t
        assert q["hops"] == nx.shortest_path_length(G, s, t)
    assert pairs == choose_pairs(p, 6, seed=4, edges=edges)


def test_one_mission_sweep_table_json_and_plot(tmp_path):
    res = run_sweep("paper", pairs=1, seeds=1, seed=2, bounds=("tight",), out=tmp_path, progress=False)
    assert len(res.rows) == 1
    row = res.rows[0]
    for key in ("status", "success", "cells_explored", "unintended_transitions", "sim_time", "wall_time"):
        assert key in row
    d = json.loads((tmp_path / "sweep.json").read_text())
    assert d["summary"][0]["runs"] == 1 and "success_rate" in d["summary"][0]
    assert (tmp_path / "missions").is_dir()
    assert "success" in res.table()


def test_summary_and_plot_from_rows(tmp_path):
    rows = [
        {"pair": i, "seed": 0, "bounds": b, "soundness": "pwa", "status": st, "success": st == "reached",
         "hops": 3 + i, "cells_visited": 5 + i, "cells_explored": 4 + i, "identifications": 4 + i,
         "unintended_transitions": i % 2, "sim_time": 10.0, "wall_time": 1.0, "start_cell": [0, 0],
         "target_cell": [1, 1], "final_distance": 0.1, "log": None}
        for i, (b, st) in enumerate([("paper", "no_path"), ("paper", "reached"), ("tight", "reached")])
    ]
    res = SweepResult("paper", [], rows, [0], 1.0)
    summ = {s["bounds"]: s for s in res.summary()}
    assert summ["paper"]["success_rate"] == 0.5 and summ["tight"]["success_rate"] == 1.0
    assert summ["paper"]["mean_cells_explored"] == 4.5
    pytest.importorskip("matplotlib")
    from prts_verify.viz.sweep import plot_sweep

    fig = plot_sweep(res, tmp_path / "sweep.png")
    assert (tmp_path / "sweep.png").stat().st_size > 0 and len(fig.axes) == 2


# A small world for specification sweeps: a gentle drift on a 5 x 4 grid, a wall of two cells
# between the start column and the target.
_SPEC_TOML = """
name = "wall"
[system]
state = ["x1", "x2"]
control = ["u1", "u2"]
f = ["0.1*sin(x2)", "0.1*sin(x1)"]
g = [["1", "0"], ["0", "1"]]
L_df = 0.1
L_g = 0.0
[partition]
lower = [0, 0]
upper = [5, 4]
shape = [5, 4]
[control_set]
lower = [-1, -1]
upper = [1, 1]
[mission]
start = [0.5, 0.5]
target = [4.5, 0.5]
sysid_samples = 60
seed = 0
[labels]
wall = { cells = [[2, 0], [2, 1]] }
[specification]
formula = "G !wall & F target"
"""


@needs_mona
def test_spec_pairs_have_an_accepting_run_of_that_length_in_the_ground_truth(paper):
    from prts_verify.campaigns.pairs import sweep_specification
    from prts_verify.specs import accepting_run

    _p, edges = paper
    rich = builtin_problem("paper_sequence")  # the paper's grid and dynamics, three goals in order
    spec = sweep_specification(rich)
    for kind in ("starts", "random"):
        pairs = choose_pairs(rich, 4, seed=1, edges=edges, kind=kind, spec=spec)
        for q in pairs:
            s, t = tuple(q["start_cell"]), tuple(q["target_cell"])
            run = accepting_run(spec.retarget(t), s, edges)
            assert run is not None and q["hops"] == len(run.cells) - 1 and q["formula"] == spec.formula
        if kind == "starts":
            assert all(q["target"] == [float(v) for v in rich.mission.target_float] for q in pairs)
    # an unknown label in a sweep formula is the problem file's error, named
    from prts_verify.errors import ProblemFileError

    with pytest.raises(ProblemFileError, match="nowhere"):
        sweep_specification(rich, "F nowhere")


@needs_mona
def test_a_sweep_over_start_cells_runs_every_mission_under_the_formula(tmp_path):
    path = tmp_path / "wall.toml"
    path.write_text(_SPEC_TOML)
    res = run_sweep(str(path), pairs=2, seed=0, bounds=("tight",), soundness=("nonlinear",), pairs_kind="starts",
                    progress=False, out=tmp_path / "out")
    assert len(res.rows) == 2 and res.settings["formula"] == "G !wall & F target"
    for row in res.rows:
        assert row["formula"] == "G !wall & F target" and row["violated"] is (row["status"] == "violated")
        assert tuple(row["start_cell"]) not in {(2, 0), (2, 1)}  # a start in the wall has no accepting run
        log = json.loads(open(row["log"]).read())
        # Known answer: the drift is weak, every start reaches around the wall, never through it.
        assert row["status"] == "reached" and row["safety_violations"] == 0
        assert not {tuple(c) for c in log["cells"]} & {(2, 0), (2, 1)}
    s = res.summary()[0]
    assert "violated_rate" in s and "safety_violations" in s
    assert "viol." in res.table() and "formula: G !wall & F target" in res.table()


@needs_mona
def test_sweep_command_takes_a_formula_and_start_cells(tmp_path, capsys):
    from prts_verify.cli import main

    path = tmp_path / "wall.toml"
    path.write_text(_SPEC_TOML)
    assert main(["sweep", str(path), "--pairs", "1", "--bounds", "tight", "--pairs-kind", "starts",
                 "--formula", "F (wall & F target)", "--out", str(tmp_path / "sw")]) == 0
    d = json.loads((tmp_path / "sw" / "sweep.json").read_text())
    assert d["settings"]["formula"] == "F (wall & F target)" and d["rows"][0]["formula"] == "F (wall & F target)"
    assert "formula: F (wall & F target)" in capsys.readouterr().out


def test_a_sweep_off_a_terminal_prints_progress_lines(capsys) -> None:
    """No bar without a terminal, but not silence either: a line with the count and the time left."""
    from prts_verify.campaigns.sweep import run_sweep

    run_sweep("saddle", pairs=2, seeds=1, seed=0, bounds=("tight",))
    err = capsys.readouterr().err
    assert "sweep: 2 of 2 missions done" in err and "s left" in err
    run_sweep("saddle", pairs=1, seeds=1, seed=0, bounds=("tight",), progress=False)
    assert "sweep:" not in capsys.readouterr().err
