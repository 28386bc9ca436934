"""Mission sweeps: reachable pairs, one real mission through the sweep, the table, JSON and plot."""

from __future__ import annotations

import json

import networkx as nx
import pytest

from prts_verify.campaigns.sweep import SweepResult, choose_pairs, run_sweep
from prts_verify.problems import builtin_problem
from prts_verify.reach import ControlSet, ground_truth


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
