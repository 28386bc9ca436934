"""The sink-entry observer under a specification: judged in the product with the automaton.

A corridor of four cells whose last edge is one-way; the formula asks for the charger at the
left end first, then the target at the right end. Against the cells alone (the first subgoal
as the goal) the move into the target after the charger would count as a sink entry; in the
product it is the accepting move, and only an entry into the target *before* the charger is one.
"""

from __future__ import annotations

import itertools
from fractions import Fraction

import pytest

from prts_verify.partition import GridPartition
from prts_verify.planning.observer import SinkObserver
from prts_verify.specs import SpecGoal
from prts_verify.specs.labels import parse_specification

pytest.importorskip("ltlf2dfa")

CELLS = [(0, 0), (1, 0), (2, 0), (3, 0)]
# one way into the target cell: from (3, 0) nothing is reachable
EDGES = [((0, 0), (1, 0)), ((1, 0), (0, 0)), ((1, 0), (2, 0)), ((2, 0), (1, 0)), ((2, 0), (3, 0))]


def _spec():
    part = GridPartition([0, 0], [4, 1], [4, 1])
    spec = parse_specification({"charger": {"cells": [[0, 0]]}}, {"formula": "F (charger & F target)"}, part,
                               target=[Fraction(7, 2), Fraction(1, 2)])
    return part, spec


def _walk(trace):
    """Sink entries counted along ``trace`` the way the mission loop counts them."""
    part, spec = _spec()
    goal = SpecGoal(spec, part.cells)
    goal.on_enter(trace[0])
    obs = SinkObserver(EDGES, goal.goal_cells(part.cells), spec=spec, cells=part.cells)
    found = []
    for a, c in itertools.pairwise(trace):
        q_a = goal.q
        goal.on_enter(c)
        rec = obs.entry(a, c, planned=True, iteration=len(found), move_kind="navigate", states=(q_a, goal.q))
        if rec is not None:
            found.append(rec)
    return found, goal


def test_the_accepting_move_after_the_waypoint_is_no_sink_entry():
    found, goal = _walk([(2, 0), (1, 0), (0, 0), (1, 0), (2, 0), (3, 0)])
    assert goal.accepted
    assert found == []
    # what the cells alone say (the first subgoal, the charger, as the goal): a sink entry
    _part, spec = _spec()
    cells_only = SinkObserver(EDGES, spec.labelling.cells["charger"])
    assert cells_only.entry((2, 0), (3, 0), planned=True, iteration=0, move_kind=None) is not None


def test_entering_the_target_before_the_waypoint_is_a_sink_entry():
    found, goal = _walk([(2, 0), (3, 0)])
    assert not goal.accepted
    assert [(r["from"], r["to"]) for r in found] == [([2, 0], [3, 0])]
    assert len(found[0]["automaton"]) == 2


def test_a_specification_observer_needs_the_automaton_states():
    from prts_verify.errors import DimensionError

    part, spec = _spec()
    obs = SinkObserver(EDGES, [], spec=spec, cells=part.cells)
    with pytest.raises(DimensionError, match="automaton states"):
        obs.entry((2, 0), (3, 0), planned=True, iteration=0, move_kind=None)


def test_the_mission_loop_counts_in_the_product():
    # the loop's own wiring: a Mission on the corridor with the edges as its ground truth,
    # entering the cells of the trace by hand (no dynamics involved)
    from prts_verify.envs.ode_world import ODEWorld
    from prts_verify.planning import PlannerConfig
    from prts_verify.planning.algorithm1 import Mission
    from prts_verify.planning.observer import Evaluation
    from prts_verify.problems import parse_problem

    doc = {
        "name": "corridor",
        "system": {"state": ["x1", "x2"], "control": ["u1", "u2"], "f": ["0", "0"], "g": [["1", "0"], ["0", "1"]],
                   "L_df": 0.0, "L_g": 0.0},
        "partition": {"lower": [0, 0], "upper": [4, 1], "shape": [4, 1]},
        "control_set": {"lower": [-1, -1], "upper": [1, 1]},
        "mission": {"start": [2.5, 0.5], "target": [3.5, 0.5]},
        "labels": {"charger": {"cells": [[0, 0]]}},
        "specification": {"formula": "F (charger & F target)"},
    }
    p = parse_problem(doc)
    env = ODEWorld(p.system(), domain=([0.0, 0.0], [4.0, 1.0]))
    m = Mission(p, env, PlannerConfig.from_problem(p), evaluation=Evaluation(edges=EDGES))
    for c in [(1, 0), (0, 0), (1, 0), (2, 0), (3, 0)]:
        m._enter(c, planned=False, note=None)
    assert m.log.sink_entries == 0 and m.goal.accepted
    m2 = Mission(p, ODEWorld(p.system(), domain=([0.0, 0.0], [4.0, 1.0])), PlannerConfig.from_problem(p),
                 evaluation=Evaluation(edges=EDGES))
    m2._enter((3, 0), planned=False, note=None)
    assert m2.log.sink_entries == 1 and len(m2.log.sink_entry_records) == 1
