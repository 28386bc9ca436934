"""Specifications: the LTLf translator against hand-built automata, labels and formulas of a
problem file, the typed errors, the goal the mission loop sees, the product search and the CLI."""

from __future__ import annotations

import copy
import tomllib

import pytest

from prts_verify.cli import main
from prts_verify.errors import ProblemFileError
from prts_verify.problems import BUILTIN_DIR, builtin_problem, parse_problem
from prts_verify.specs import SpecGoal, accepting_run, translate

pytestmark = pytest.mark.skipif(
    __import__("shutil").which("mona") is None, reason="the mona program is not installed (scripts/setup.sh)"
)


def _same_language(A, delta, accepting, q0=0):
    """Bisimulation of a translated DFA with a hand-built one (letters: frozensets over A.atoms)."""
    letters = [frozenset(a for k, a in enumerate(A.atoms) if i >> k & 1) for i in range(1 << len(A.atoms))]
    seen, stack = set(), [(A.initial, q0)]
    while stack:
        p, h = stack.pop()
        if (p, h) in seen:
            continue
        seen.add((p, h))
        assert (p in A.accepting) == (h in accepting), (A.formula, p, h)
        for L in letters:
            stack.append((A.step(p, L), delta(h, L)))
    return True


# Hand-built DFAs: states are small ints; "dead" states reject forever.
def _g_not_a(q, L):
    return 1 if q == 1 or "a" in L else 0


def _f_a(q, L):
    return 1 if q == 1 or "a" in L else 0


def _a_until_b(q, L):  # 0: waiting (a held), 1: accepted, 2: dead
    if q != 0:
        return q
    return 1 if "b" in L else (0 if "a" in L else 2)


def _f_a_then_f_b(q, L):  # 0: before a, 1: a seen, 2: b after a
    if q == 0:
        return 2 if ("a" in L and "b" in L) else (1 if "a" in L else 0)
    if q == 1:
        return 2 if "b" in L else 1
    return 2


@pytest.mark.parametrize(
    ("formula", "delta", "accepting", "states"),
    [
        ("G !a", _g_not_a, {0}, 2),
        ("F a", _f_a, {1}, 2),
        ("a U b", _a_until_b, {1}, 3),
        ("F (a & F b)", _f_a_then_f_b, {2}, 3),
    ],
)
def test_translated_automata_match_hand_built_ones(formula, delta, accepting, states):
    A = translate(formula)
    assert A.num_states == states  # MONA's automata are minimal: so are the hand-built ones
    assert _same_language(A, delta, accepting)


def test_automata_are_cached_per_formula():
    translate.cache_clear()
    a = translate("G !obstacle & F target")
    b = translate("G !obstacle   &   F target")  # the same formula, normalized by the parser
    assert a is b
    assert translate.cache_info().hits == 1


def test_constant_formulas():
    assert translate("true").accepts([frozenset()])
    assert not translate("false").accepts([frozenset()])
    assert translate("false").num_states == 1


# ----------------------------------------------------------------------------- problem files
def _doc(name="paper_reach_avoid"):
    return tomllib.loads((BUILTIN_DIR / f"{name}.toml").read_text(encoding="utf-8"))


def test_labels_from_boxes_and_cells():
    p = builtin_problem("paper_reach_avoid")
    L = p.specification.labelling
    # The box x1 in [-4, -2], x2 in [-10, 3] meets the interiors of the cells (6..7, 0..12) only:
    # the cells (5, j) and (8, j) and (i, 13) only touch it.
    assert L.cells["obstacle"] == {(i, j) for i in (6, 7) for j in range(13)}
    assert L.cells["target"] == {(1, 18)}
    doc = _doc()
    doc["labels"] = {"charger": {"cells": [[3, 4], [3, 5]], "boxes": [[[0, 0], [0.5, 0.5]]]}}
    doc["specification"] = {"formula": "F (charger & F target)"}
    q = parse_problem(doc)
    assert q.specification.labelling.cells["charger"] == {(3, 4), (3, 5), (10, 10)}
    assert q.specification.labelling.letter((3, 4)) == {"charger"}


def test_without_a_specification_nothing_changes():
    assert builtin_problem("paper").specification is None


@pytest.mark.parametrize(
    ("labels", "formula", "match"),
    [
        ({"wall": {"cells": [[3, 4]]}}, "G !obstacle", "undeclared label.*obstacle"),
        ({"wall": {"cells": [[20, 4]]}}, "G !wall", r"labels\.wall\.cells\[0\].*not a cell"),
        ({"wall": {"boxes": [[[-11, 0], [0, 1]]]}}, "G !wall", r"labels\.wall\.boxes\[0\].*not inside the state box"),
        ({"wall": {"boxes": [[[1, 1], [0, 2]]]}}, "G !wall", "exceeds upper"),
        ({"wall": {"boxes": [[[1, 1], [1, 2]]]}}, "G !wall", "meets the interior of no cell"),
        ({"wall": {"cells": [[3, 4]]}}, "G (!wall", "does not parse"),
        ({"wall": {"cells": [[3, 4]]}}, "G !Wall", "does not parse"),
        ({"wall": {"cells": [[3, 4]]}}, "", "non-empty"),
        ({"Wall": {"cells": [[3, 4]]}}, "G !wall", "label name"),
        ({"true": {"cells": [[3, 4]]}}, "G !wall", "label name"),
        ({"target": {"cells": [[3, 4]]}}, "F target", "predefined"),
        ({"wall": {"cell": [[3, 4]]}}, "G !wall", "cells and/or boxes"),
        ({"wall": {"cells": []}}, "G !wall", "labels no cell"),
    ],
)
def test_bad_labels_and_formulas_are_typed_errors_naming_them(labels, formula, match):
    doc = copy.deepcopy(_doc())
    doc["labels"] = labels
    doc["specification"] = {"formula": formula}
    with pytest.raises(ProblemFileError, match=match):
        parse_problem(doc)


def test_specification_table_is_validated():
    doc = _doc()
    doc["specification"] = {"formula": "F target", "horizon": 3}
    with pytest.raises(ProblemFileError, match="unknown key"):
        parse_problem(doc)
    doc = _doc()
    del doc["mission"]
    doc["specification"] = {"formula": "G !obstacle & F target"}
    with pytest.raises(ProblemFileError, match=r"needs \[mission\]\.target"):
        parse_problem(doc)


# ----------------------------------------------------------------------------- the goal
def test_spec_goal_sequences_subgoals_and_forbids_violations():
    p = builtin_problem("paper_sequence")
    spec = p.specification
    g = SpecGoal(spec, p.partition.cells)
    assert g.on_enter((18, 1)) is None
    charger = spec.labelling.cells["charger"]
    assert set(g.goal_cells(p.partition.cells)) == charger  # first subgoal: the charger
    assert not any(g.forbidden(c) for c in p.partition.cells)  # F-only formula: nothing is ever forbidden
    assert not g.is_goal((1, 18))  # the target before the charger and the dock does not count
    g.on_enter(next(iter(charger)))
    assert set(g.goal_cells(p.partition.cells)) == spec.labelling.cells["dock"]
    g.on_enter(next(iter(spec.labelling.cells["dock"])))
    assert g.goal_cells(p.partition.cells) == [(1, 18)] and g.is_goal((1, 18))
    g.on_enter((1, 18))
    assert g.accepted and g.is_goal((1, 18)) and g.approach_target((1, 18))


def test_spec_goal_reports_a_violation():
    p = builtin_problem("paper_reach_avoid")
    g = SpecGoal(p.specification, p.partition.cells)
    g.on_enter((18, 1))
    wall = p.specification.labelling.cells["obstacle"]
    assert all(g.forbidden(c) for c in wall)
    assert not any(g.forbidden(c) for c in p.partition.cells if c not in wall)
    why = g.on_enter((7, 5))
    assert why is not None and "can no longer be satisfied" in why and g.violated
    assert g.goal_cells(p.partition.cells) == []


def test_until_keeps_the_trace_in_the_corridor():
    doc = _doc()
    doc["labels"] = {"corridor": {"boxes": [[[-10, -10], [10, -8]], [[-10, -10], [-8, 10]]]}}
    doc["specification"] = {"formula": "corridor U target"}
    p = parse_problem(doc)
    g = SpecGoal(p.specification, p.partition.cells)
    g.on_enter((18, 1))
    inside = p.specification.labelling.cells["corridor"] | {(1, 18)}
    assert {c for c in p.partition.cells if not g.forbidden(c)} == inside
    run = accepting_run(p.specification, (18, 1), p.partition.candidate_edges())
    assert run is not None and set(run.cells) <= inside and run.cells[-1] == (1, 18)


def test_product_search_reports_no_accepting_run_honestly():
    doc = _doc()
    # A wall across the whole box between start and target: no run can avoid it.
    doc["labels"] = {"obstacle": {"boxes": [[[-4, -10], [-2, 10]]]}}
    p = parse_problem(doc)
    assert accepting_run(p.specification, (18, 1), p.partition.candidate_edges()) is None
    q = builtin_problem("paper_reach_avoid")
    run = accepting_run(q.specification, (18, 1), q.partition.candidate_edges())
    assert run is not None and not set(run.cells) & q.specification.labelling.cells["obstacle"]


# ----------------------------------------------------------------------------- the CLI
def test_cli_spec_prints_labels_and_automaton(capsys, tmp_path):
    assert main(["spec", "paper_sequence", "--json", str(tmp_path / "spec.json")]) == 0
    out = capsys.readouterr().out
    assert "charger" in out and "automaton 4 states" in out and "accepting {q3}" in out
    assert (tmp_path / "spec.json").is_file()
    assert main(["spec", "paper"]) == 0
    assert "default" in capsys.readouterr().out
    assert main(["spec", "paper_reach_avoid", "--formula", "G !obstacle & F dock"]) == 2
    assert "undeclared label(s) dock" in capsys.readouterr().err


def test_spec_goal_prefers_the_subgoal_from_which_the_later_stages_stay_reachable():
    p = builtin_problem("paper_sequence")
    spec = p.specification
    charger = sorted(spec.labelling.cells["charger"])
    dead, live = charger  # (14, 7) becomes a dead end: it can be entered, never left
    edges = {(s, t): 1.0 for s, t, *_ in p.partition.candidate_edges() if s != dead}
    g = SpecGoal(spec, p.partition.cells)
    g.on_enter((18, 1))
    g.observe(edges, (18, 1))
    assert g.preferred == live and g.goal_cells(p.partition.cells) == [live]
    stages = SpecGoal(spec, p.partition.cells, product_search=False)
    stages.on_enter((18, 1))
    stages.observe(edges, (18, 1))
    assert stages.preferred is None and sorted(stages.goal_cells(p.partition.cells)) == charger
    # no accepting run at all (every charger a dead end): every closer cell is offered, as before
    g.observe({e: w for e, w in edges.items() if e[0] != live}, (18, 1))
    assert g.preferred is None and sorted(g.goal_cells(p.partition.cells)) == charger


def test_accepting_distances_agree_with_accepting_run():
    from prts_verify.specs import accepting_distances

    p = builtin_problem("paper_reach_avoid")
    spec, A = p.specification, p.specification.automaton
    edges = list(p.partition.candidate_edges())
    dist = accepting_distances(spec, edges)
    for c in [(18, 1), (0, 0), (5, 5), (6, 5), (1, 18)]:  # (6, 5): inside the obstacle
        run = accepting_run(spec, c, edges)
        d = dist.get((c, A.delta[A.initial][spec.letter_index(c)]))
        assert (run is None and d is None) or (run is not None and d == len(run.cells) - 1), c


def test_automaton_states_come_with_a_legend():
    # endings and figures name automaton states by what they mean, not by the translator's number
    p = builtin_problem("paper_reach_avoid")
    g = SpecGoal(p.specification, p.partition.cells)
    g.on_enter((18, 1))
    assert "more cell" in g.state_text() and g.state_text().startswith(f"q{g.q} (")
    assert g.state_text() in g.describe()
    obstacle = next(iter(p.specification.labelling.cells["obstacle"]))
    why = g.on_enter(obstacle)
    assert why is not None and "(no accepting continuation)" in why
    target = next(iter(p.specification.labelling.cells["target"]))
    fresh = SpecGoal(p.specification, p.partition.cells)
    fresh.on_enter(target)
    assert fresh.state_text().endswith("(accepting)")
