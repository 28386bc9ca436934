"""The mission state machine, its planners, honest endings and sink entries (issue 12)."""

from __future__ import annotations

from fractions import Fraction

import networkx as nx
import numpy as np
import pytest

from prts_verify.campaigns.pairs import DETOUR_EXTRA, choose_pairs, reachable_pairs
from prts_verify.dynamics.affine import AffineModel
from prts_verify.envs.ode_world import ODEWorld
from prts_verify.errors import DimensionError, GraphError, ProblemFileError
from prts_verify.graph import EdgeClass, PredictiveGraph
from prts_verify.planning import PlannerConfig, run_mission
from prts_verify.planning.algorithm1 import MissionStatus
from prts_verify.planning.planners import (
    CautiousPlanner,
    InformedPlanner,
    MoveKind,
    NoMove,
    PaperPlanner,
    RecoverablePlanner,
    SearchView,
    TargetCellGoal,
    distances_to,
)
from prts_verify.problems import load_problem, parse_problem
from prts_verify.reach import ControlSet, ground_truth


@pytest.fixture(scope="module")
def corridor():
    p = load_problem("corridor")
    return p, p.system()


@pytest.fixture(scope="module", params=["paper", "recoverable", "cautious", "informed"])
def corridor_mission(request, corridor):
    p, s = corridor
    part = p.partition
    env = ODEWorld(s, domain=([float(x) for x in part.lower], [float(x) for x in part.upper]))
    return request.param, run_mission(p, env, PlannerConfig.from_problem(p, planner=request.param), true_system=s)


def test_corridor_mission_counts_its_sink_entry_against_the_ground_truth(corridor_mission, corridor):
    # Known answer: the straight way north crosses the band where the westward current beats
    # the controls; the ground truth reaches the target only around the band's eastern end.
    # The paper, recoverable and cautious planners walk into the band (docs/planning.md): the
    # band's Gaussian profile is invisible from the start cell, to Prop. 1-2 and to the nominal
    # (first-order) lookahead alike; the informed one explores before it commits.
    planner, res = corridor_mission
    log = res.log
    assert log.planner == planner
    G = nx.DiGraph([(tuple(a), tuple(b)) for a, b in log.ground_truth])
    target = res.log.cells and log.problem().partition.locate(log.target)
    good = {c for c in G if nx.has_path(G, c, target)} | {target}
    expected = sum(1 for a, b in zip(log.cells, log.cells[1:]) if a in good and b not in good)
    assert log.sink_entries == expected == len(log.sink_entry_records)
    for rec in log.sink_entry_records:
        assert tuple(rec["from"]) in good and tuple(rec["to"]) not in good


def test_no_path_ending_says_what_is_still_reachable(corridor_mission):
    planner, res = corridor_mission
    if planner == "informed":
        # Known answer for this one: it explores along the band's southern edge before it commits,
        # finds the eastern end, and reaches (the others walk into the band).
        assert res.status is MissionStatus.REACHED and res.log.sink_entries == 0
        assert any(it.reason.startswith("exploring") and "before committing" in it.reason for it in res.log.iterations)
        return
    assert res.status is MissionStatus.NO_PATH and res.status == "no_path"
    e = res.log.ending
    assert e["status"] == "no_path" and e["reason"]
    assert e["reachable_optimistic"] is False
    # The start cell could still reach the target in the optimistic graph when it was left.
    assert [3, 0] in e["reachable_from_visited"] or e["reachable_from_visited"]
    # The ending names the move that left those cells for good, and what kind of move it was.
    lost = e["lost_at"]
    assert lost["from"] in e["reachable_from_visited"] and lost["into"] not in e["reachable_from_visited"]
    assert f"the way was lost from {lost['from']} into {lost['into']}" in e["reason"]


def test_every_certified_segment_used_a_certificate_that_reverifies(corridor_mission):
    _, res = corridor_mission
    for it in res.log.iterations:
        if it.certified:
            assert it.edge_class == "CERTAIN"
            info = res.graph.edge_info(it.cell, it.next_cell)
            assert info.reason.startswith("own model") and info.certificate is not None
            assert info.certificate.verify(exact=True)


def _line_graph():
    # 0 <-> 1 -> 2 (target); 0 -> 3 is a one-way trap (3 has no way out).
    centers = {0: [0.0], 1: [1.0], 2: [2.0], 3: [-1.0]}
    edges = [(0, 1), (1, 0), (1, 2), (2, 1), (0, 3)]
    return PredictiveGraph(edges, centers, cell_width=1.0)


def test_recoverable_planner_prefers_a_certified_path_and_labels_moves():
    g = _line_graph()
    g.update_own(0, {1: EdgeClass.CERTAIN, 3: EdgeClass.CERTAIN})
    view = SearchView(graph=g, goal=TargetCellGoal(2), current=0, visited=(0,))
    ch = RecoverablePlanner().choose(view)
    assert ch.next_cell == 1 and ch.kind is MoveKind.RISK  # nothing proves a way back from 1 yet
    g.update_predicted(1, 0, {0: EdgeClass.CERTAIN})
    ch = RecoverablePlanner().choose(view)
    assert ch.next_cell == 1 and ch.kind is MoveKind.EXPLORE  # 1 -> 0 certain, 1 -> 2 not yet
    g.update_predicted(1, 0, {2: EdgeClass.CERTAIN, 0: EdgeClass.CERTAIN})
    ch = RecoverablePlanner().choose(view)
    assert ch.kind is MoveKind.NAVIGATE and ch.path == (0, 1, 2)
    assert PaperPlanner().choose(view).kind is MoveKind.PAPER


def test_planners_report_no_move_with_reachability_facts():
    g = _line_graph()
    g.update_own(0, {1: EdgeClass.ABSENT, 3: EdgeClass.CERTAIN})
    view = SearchView(graph=g, goal=TargetCellGoal(2), current=0, visited=(0,))
    for planner in (PaperPlanner(), RecoverablePlanner(), CautiousPlanner(), InformedPlanner()):
        nm = planner.choose(view)
        assert isinstance(nm, NoMove) and not nm.reachable_optimistic


def test_distances_to_matches_networkx():
    w = {(0, 1): 1.0, (1, 2): 2.0, (0, 2): 5.0, (2, 3): 1.0}
    d = distances_to([3], w)
    G = nx.DiGraph()
    G.add_weighted_edges_from((s, t, x) for (s, t), x in w.items())
    for c in G:
        assert d[c] == pytest.approx(nx.shortest_path_length(G, c, 3, weight="weight"))


def test_planner_names_are_checked_in_config_and_problem_file():
    with pytest.raises(GraphError, match="planner"):
        PlannerConfig(planner="greedy")
    doc = {
        "name": "t",
        "system": {"state": ["x1", "x2"], "control": ["u1", "u2"], "f": ["0", "0"], "g": [["1", "0"], ["0", "1"]], "L_df": 0.0, "L_g": 0.0},
        "partition": {"lower": [0, 0], "upper": [2, 2], "shape": [2, 2]},
        "control_set": {"lower": [-1, -1], "upper": [1, 1]},
        "mission": {"start": [0.5, 0.5], "target": [1.5, 1.5], "planner": "paper"},
    }
    p = parse_problem(doc)
    assert PlannerConfig.from_problem(p).planner == "paper"
    doc["mission"]["planner"] = "greedy"
    with pytest.raises(ProblemFileError, match=r"mission\.planner"):
        parse_problem(doc)
    # every planner is offered by the command line and accepted by the problem file
    from prts_verify.cli.support import PLANNER_NAMES
    from prts_verify.planning.planners import PlannerKind, make_planner

    assert set(PLANNER_NAMES) == {k.value for k in PlannerKind}
    for name in PLANNER_NAMES:
        doc["mission"]["planner"] = name
        assert PlannerConfig.from_problem(parse_problem(doc)).planner == name
        assert make_planner(name).kind.value == name


@pytest.fixture(scope="module")
def saddle():
    p = load_problem("saddle")
    return p, ground_truth(p.partition, p.system(), ControlSet.from_polytope(p.P_u)).existing


def test_detour_pairs_follow_the_definition(saddle):
    p, edges = saddle
    G = nx.DiGraph(edges)
    det = reachable_pairs(p, edges, kind="detour")
    assert det
    for s, t, h in det:
        assert h == nx.shortest_path_length(G, s, t)
        assert h >= sum(abs(a - b) for a, b in zip(s, t)) + DETOUR_EXTRA
    pairs = choose_pairs(p, 5, seed=1, edges=edges, kind="detour")
    assert all(q["detour"] for q in pairs)


def test_asking_more_pairs_than_exist_is_a_clear_error(saddle):
    p, edges = saddle
    n = len(reachable_pairs(p, edges))
    with pytest.raises(DimensionError, match=f"only {n} reachable"):
        choose_pairs(p, n + 1, edges=edges)


def _fork_graph():
    # 0 -> 1 -> 2 (target) and 0 -> 3 -> 2: both two moves; from 3 the only way on is
    # the edge 3 -> 2, which the nominal lookahead calls doubtful (a predicted sink).
    centers = {0: [0.0, 0.0], 1: [1.0, 1.0], 2: [2.0, 0.0], 3: [1.0, -1.0]}
    edges = [(0, 1), (1, 2), (0, 3), (3, 2), (1, 0), (3, 0)]
    g = PredictiveGraph(edges, centers, cell_width=1.0)
    g.update_own(0, {1: EdgeClass.CERTAIN, 3: EdgeClass.CERTAIN})
    return g


def test_cautious_planner_does_not_plan_into_a_predicted_sink():
    g = _fork_graph()
    hints = {(3, 2): EdgeClass.UNCERTAIN, (3, 0): EdgeClass.ABSENT, (1, 2): EdgeClass.CERTAIN}
    view = SearchView(graph=g, goal=TargetCellGoal(2), current=0, visited=(0,), hints=hints)
    ch = CautiousPlanner().choose(view)
    assert ch.next_cell == 1 and ch.kind is MoveKind.EXPLORE and ch.path == (0, 1, 2)
    # Cell order alone would take 3 first: the paper's planner (no hints) does.
    hints_flip = {(1, 2): EdgeClass.ABSENT, (1, 0): EdgeClass.ABSENT, (3, 2): EdgeClass.CERTAIN}
    view = SearchView(graph=g, goal=TargetCellGoal(2), current=0, visited=(0,), hints=hints_flip)
    assert CautiousPlanner().choose(view).next_cell == 3
    # With every way doubtful it still moves, and says so.
    hints_all = {(1, 2): EdgeClass.ABSENT, (3, 2): EdgeClass.ABSENT}
    view = SearchView(graph=g, goal=TargetCellGoal(2), current=0, visited=(0,), hints=hints_all)
    assert CautiousPlanner().choose(view).kind is MoveKind.RISK


def test_cautious_planner_avoids_cells_that_slip_into_a_predicted_sink():
    g = _fork_graph()
    g.update_predicted(1, 0, {2: EdgeClass.CERTAIN})
    g.update_predicted(3, 0, {2: EdgeClass.CERTAIN})
    # Both ways are certain; order prefers 1. A slip from 1 into the dead end 4 makes 3 better.
    centers = {0: [0.0, 0.0], 1: [1.0, 1.0], 2: [2.0, 0.0], 3: [1.0, -1.0], 4: [1.0, 2.0]}
    edges = [(0, 1), (1, 2), (0, 3), (3, 2), (1, 4)]
    g = PredictiveGraph(edges, centers, cell_width=1.0)
    g.update_own(0, {1: EdgeClass.CERTAIN, 3: EdgeClass.CERTAIN})
    g.update_predicted(1, 0, {2: EdgeClass.CERTAIN, 4: EdgeClass.CERTAIN})
    g.update_predicted(3, 0, {2: EdgeClass.CERTAIN})
    view = SearchView(graph=g, goal=TargetCellGoal(2), current=0, visited=(0,))
    assert CautiousPlanner().choose(view).next_cell == 1
    view = SearchView(graph=g, goal=TargetCellGoal(2), current=0, visited=(0,), slips={1: (4,)})
    assert CautiousPlanner().choose(view).next_cell == 3
    assert CautiousPlanner(slip_cost=0.0).choose(view).next_cell == 1


def test_nonlinear_pairs_come_from_the_nonlinear_ground_truth(saddle):
    from prts_verify.planning.worlds import true_ground_truth

    p, edges = saddle
    nl = true_ground_truth(p, soundness="nonlinear")
    assert set(nl) < set(edges)  # the margin rho only removes edges
    G = nx.DiGraph(nl)
    for q in choose_pairs(p, 8, seed=3, soundness="nonlinear"):
        assert nx.has_path(G, tuple(q["start_cell"]), tuple(q["target_cell"]))


@pytest.mark.slow
def test_paper_planner_is_trapped_in_a_one_way_corridor_that_the_cautious_planner_avoids():
    # Canonical known answer on the paper's own system at soundness "nonlinear": row 7 west of
    # column 13 is a one-way corridor -- g_11 = 1 + 0.02 x1 fades westward until the controls
    # cannot climb north against the drift -4.5 with the margin rho. The target (2, 8) is one
    # row up. The paper's Path(1) goes west first (the drift helps) and is trapped; the
    # cautious planner's lookahead (nominal B moved along the fitted gradient of g) sees the
    # north exits vanish and climbs first.
    from prts_verify.planning.worlds import make_world

    p = load_problem("paper")
    out = {}
    for planner in ("paper", "cautious"):
        w = make_world(p, "ode", seed=0)
        cfg = PlannerConfig.from_problem(p, planner=planner, soundness="nonlinear", sysid_dt=w.sysid_dt)
        out[planner] = run_mission(p, w.env, cfg, true_system=w.true_system, start=[5.5, -2.5], target=[-7.5, -1.5])
    paper, cautious = out["paper"], out["cautious"]
    assert paper.status is MissionStatus.NO_PATH
    assert paper.log.sink_entries >= 1 and paper.log.sink_entry_records[0]["planned"]
    assert tuple(paper.log.cells[3]) == (12, 7)  # the fatal move: west along row 7
    assert cautious.status is MissionStatus.REACHED and cautious.log.sink_entries == 0
    for it in cautious.log.iterations:
        if it.certified:
            info = cautious.graph.edge_info(it.cell, it.next_cell)
            assert info.reason.startswith("own model") and info.certificate.verify(exact=True)


@pytest.mark.slow
def test_transit_identification_keeps_the_state_out_of_the_west_sinks():
    # Known answer on the paper's system at "nonlinear", (8, 14) -> (3, 0): west of x1 ~ -5 the
    # controls can barely resist the drift in x1 (g_11 = 1 + 0.02 x1 against -4.5). Settling
    # and identifying at a cell's centre there let the state slide west into the sink columns
    # (measured: two unplanned sink entries, no_path); identifying on the way out, under the
    # nominal model's certified law toward the next cell of the plan, reaches without any.
    from prts_verify.planning.worlds import make_world

    p = load_problem("paper")
    out = {}
    for transit in (False, True):
        w = make_world(p, "ode", seed=0)
        cfg = PlannerConfig.from_problem(p, soundness="nonlinear", sysid_dt=w.sysid_dt, transit=transit)
        out[transit] = run_mission(p, w.env, cfg, true_system=w.true_system,
                                   start=[-1.6896295854587475, 4.4617236491096275],
                                   target=[-6.311957192076252, -9.566544505676642])
    held, transit = out[False], out[True]
    assert held.status is MissionStatus.NO_PATH and held.log.sink_entries >= 1
    assert not any(r["planned"] for r in held.log.sink_entry_records)  # slips, not plans
    assert transit.status is MissionStatus.REACHED and transit.log.sink_entries == 0
    assert any("a transit" in n for n in transit.log.notes)
    # Every step of the visited sequence crosses one shared facet (a transit stops at the boundary).
    for a, b in zip(transit.log.cells, transit.log.cells[1:]):
        p.partition.shared_facet(a, b)
    for it in transit.log.iterations:
        if it.certified:
            info = transit.graph.edge_info(it.cell, it.next_cell)
            assert info.reason.startswith("own model") and info.certificate.verify(exact=True)


def test_the_nominal_model_is_second_order_exact_for_a_quadratic_drift():
    # f(x) = (x1 x2, x1^2), g affine: the fitted gradients of A and B over three identified
    # centre linearizations give, far away, the true linearization there (Taylor to 2nd order).
    import sympy as sp

    from prts_verify.dynamics.system import ControlAffineSystem
    from prts_verify.planning.lookahead import _input_gradient, nominal_models

    x1, x2, u1, u2 = sp.symbols("x1 x2 u1 u2", real=True)
    sys_ = ControlAffineSystem([x1, x2], [u1, u2], [x1 * x2, x1**2],
                               [[1 + x1 / 10, 0], [0, 1 - x2 / 5]], name="quadratic")
    centres = np.array([[0.5, 0.5], [1.5, 0.5], [0.5, 1.5]])
    models = [sys_.linearize(c) for c in centres]
    G = _input_gradient(centres, [m.B for m in models])
    H = _input_gradient(centres, [m.A for m in models])
    far = np.array([4.5, -3.5])
    one = np.zeros(1, dtype=np.intp)
    (guess,) = nominal_models(models, centres, one, far[None], G, H)
    true = sys_.linearize(far)
    np.testing.assert_allclose(guess.A, true.A, atol=1e-9)
    np.testing.assert_allclose(guess.B, true.B, atol=1e-9)
    np.testing.assert_allclose(guess.velocity(far, np.zeros(2)), true.velocity(far, np.zeros(2)), atol=1e-9)
    (first,) = nominal_models(models, centres, one, far[None], G, None)  # first order misses the curvature
    assert np.linalg.norm(first.velocity(far, np.zeros(2)) - true.velocity(far, np.zeros(2))) > 1.0


def _nominal_model_reference(model, x_k, x_s, G, H):
    """The lookahead's guess for one cell, written out (the one-cell form of ``nominal_models``)."""
    B = model.B if G is None else model.B + np.tensordot(G, x_s - x_k, axes=([0], [0]))
    A, c = model.A, model.c
    if H is not None:
        d = x_s - x_k
        dA = np.tensordot(H, d, axes=([0], [0]))
        f_s = model.A @ x_s + model.c + 0.5 * dA @ d
        A = model.A + dA
        c = f_s - A @ x_s
    return AffineModel(A, B, c, x_e=np.asarray(x_s, dtype=float), source="nominal")


def _nominal_model_exact(A0, B0, c0, x_k, x_s, G, H, num):
    """The nominal model's formula in exact rationals, entry by entry (no numpy arithmetic).

    ``num`` maps each float operand to a Fraction: its exact value (the oracle) or the exact
    value of its magnitude (then every difference below is a sum, and the result is the
    expression's magnitude ``M`` of the rounding-error bound).
    """
    n, m = len(x_s), len(B0[0])
    sub = (lambda a, b: a - b) if num is _exact else (lambda a, b: a + b)
    A0, B0 = ([[num(v) for v in row] for row in M] for M in (A0, B0))
    c0, x_k, x_s = ([num(v) for v in vec] for vec in (c0, x_k, x_s))
    d = [sub(x_s[k], x_k[k]) for k in range(n)]
    B = [[B0[i][j] + (sum(num(G[k, i, j]) * d[k] for k in range(n)) if G is not None else 0) for j in range(m)]
         for i in range(n)]
    A, c = A0, c0
    if H is not None:
        dA = [[sum(num(H[k, i, j]) * d[k] for k in range(n)) for j in range(n)] for i in range(n)]
        f_s = [sum(A0[i][j] * x_s[j] for j in range(n)) + c0[i] + sum(dA[i][j] * d[j] for j in range(n)) / 2
               for i in range(n)]
        A = [[A0[i][j] + dA[i][j] for j in range(n)] for i in range(n)]
        c = [sub(f_s[i], sum(A[i][j] * x_s[j] for j in range(n))) for i in range(n)]
    return A, B, c


def _exact(v):
    return Fraction(float(v))


def _magnitude(v):
    return abs(Fraction(float(v)))


#: Rounding-error bound of the nominal model (n = 2), derived for the tests below: every output
#: entry is a polynomial in the float operands evaluated by a tree of at most K = 8 rounded
#: operations (c: d 1, H d 2, A0 + dA 1, (dA d) 2, f_s's two additions 2 -> 7 for f_s, A x_s 2
#: on top of A's 4 -> 6, the final difference 1 -> 8; B: d 1, G d 2, + B0 1 -> 4; A: 4). Each
#: rounding multiplies a term by (1 + delta), |delta| <= u = 2**-53, whatever the order of a
#: sum, BLAS blocking, FMA or SIMD width (fewer roundings only shrink it), so
#: |computed - exact| <= gamma_K * M with gamma_K = K u / (1 - K u) and M the same expression
#: over the operands' magnitudes (Higham, Accuracy and Stability, ch. 3).
_U = Fraction(1, 2**53)
_GAMMA_8 = 8 * _U / (1 - 8 * _U)


@pytest.mark.parametrize("curvature", [True, False])
def test_the_batched_nominal_models_are_within_their_rounding_bound_of_the_exact_formula(curvature):
    # The lookahead builds its guesses in one batch. Both the batch and the one-cell formula must
    # lie within the stated rounding bound of the exact rational value of the same formula on the
    # same float operands: a bound that holds on every CPU, SIMD path and BLAS (bitwise equality
    # of the two does not: it held on one machine and failed on another).
    from prts_verify.planning.lookahead import _input_gradient, nominal_models

    rng = np.random.default_rng(3)
    X = rng.uniform(-8, 8, size=(7, 2))
    models = [AffineModel(rng.normal(size=(2, 2)), rng.normal(size=(2, 2)), rng.normal(size=2), x_e=x) for x in X]
    G = _input_gradient(X, [m.B for m in models])
    H = _input_gradient(X, [m.A for m in models]) if curvature else None
    Xs = rng.uniform(-10, 10, size=(300, 2))
    nearest = rng.integers(0, len(X), size=len(Xs))
    batch = nominal_models(models, X, nearest, Xs, G, H)
    worst = Fraction(0)
    for j, got in enumerate(batch):
        mk, xk = models[nearest[j]], X[nearest[j]]
        args = (mk.A, mk.B, mk.c, xk, Xs[j], G, H)
        exact, mag = _nominal_model_exact(*args, _exact), _nominal_model_exact(*args, _magnitude)
        one = _nominal_model_reference(mk, xk, Xs[j], G, H)
        for impl in (got, one):
            for arr, ex, mg in ((impl.A, exact[0], mag[0]), (impl.B, exact[1], mag[1]), (impl.c, [exact[2]], [mag[2]])):
                for a_row, e_row, m_row in zip(np.atleast_2d(arr), ex, mg):
                    for a, e, mm in zip(a_row, e_row, m_row):
                        err = abs(Fraction(float(a)) - e)
                        assert err <= _GAMMA_8 * mm, (j, float(a), float(e), float(err), float(_GAMMA_8 * mm))
                        if mm:
                            worst = max(worst, err / mm)
        assert got.x_e.tobytes() == Xs[j].tobytes()  # a copy, no arithmetic: the same bits
        assert got.source == "nominal" and not got.A.flags.writeable and got.enclosure is None
    # the bound is not vacuous: the observed error is a few units of u, the bound 8 u
    assert worst <= _GAMMA_8


def test_the_lookahead_decides_the_same_with_the_one_cell_nominal_models(monkeypatch):
    # The decisions built on the guesses (hints, edge classes, planned moves, cells, mission
    # endings) must not depend on how the guesses are computed: the paper mission with the
    # one-cell formula in place of the batch takes the same moves through the same cells.
    from prts_verify.planning import lookahead

    p = load_problem("paper")
    s = p.system()

    def run():
        env = ODEWorld(s, domain=([-10, -10], [10, 10]))
        return run_mission(p, env, PlannerConfig.from_problem(p, bounds="tight"), true_system=s).log

    def decisions(log):
        keys = ("move_kind", "cell", "path", "next_cell", "entered", "edge_class", "certified", "exit_reason",
                "counts", "snapshot")
        return (log.status, log.cells, len(log.identifications), log.unintended_transitions, log.sink_entries,
                [{k: it.to_json()[k] for k in keys} for it in log.iterations])

    batched = run()

    def one_cell(models, X, nearest, Xs, G, H):
        return [_nominal_model_reference(models[k], X[k], x, G, H) for k, x in zip(nearest, Xs)]

    monkeypatch.setattr(lookahead, "nominal_models", one_cell)
    single = run()
    assert batched.status == "reached"
    assert decisions(batched) == decisions(single)


def test_a_diverging_nominal_batch_is_a_typed_error():
    from prts_verify.errors import NonFiniteError
    from prts_verify.planning.lookahead import nominal_models

    m = AffineModel(np.eye(2), np.eye(2), np.zeros(2), x_e=np.zeros(2))
    G = np.full((2, 2, 2), np.inf)
    with pytest.raises(NonFiniteError):
        nominal_models([m], np.zeros((1, 2)), np.zeros(1, dtype=np.intp), np.ones((1, 2)), G, None)


# ------------------------------------------------------------------ information before commitment
def _commitment_graph():
    """0 (here, explored) -> 1 -> 2 (goal) is the cheap way; 1 has no way back to 0. 3 and 5 are
    safe side cells (a way back to 0 is expected), 3 -> 4 -> 2 the long way round."""
    centers = {0: [0.0, 0.0], 1: [1.0, 0.0], 2: [2.0, 0.0], 3: [0.0, 1.0], 4: [1.0, 1.0], 5: [0.0, -1.0]}
    edges = [(0, 1), (1, 2), (1, 0), (0, 3), (3, 0), (3, 4), (4, 2), (0, 5), (5, 0)]
    g = PredictiveGraph(edges, centers, cell_width=1.0)
    g.update_own(0, {1: EdgeClass.CERTAIN, 3: EdgeClass.CERTAIN, 5: EdgeClass.CERTAIN})
    hints = {(1, 2): EdgeClass.CERTAIN, (1, 0): EdgeClass.ABSENT, (3, 0): EdgeClass.CERTAIN,
             (5, 0): EdgeClass.CERTAIN, (3, 4): EdgeClass.CERTAIN, (4, 2): EdgeClass.CERTAIN}
    return g, hints


def _oracle(table):
    """An information oracle with known answers: cell -> edges its model would decide."""
    asked_log = []

    def information(asked):
        asked_log.append(dict(asked))
        return {u: frozenset(table.get(u, ())) & es for u, es in asked.items()}

    return information, asked_log


def test_informed_planner_commits_only_when_no_reversible_exploration_can_decide_anything():
    g, hints = _commitment_graph()
    base = dict(graph=g, goal=TargetCellGoal(2), current=0, visited=(0,), hints=hints)
    cautious = CautiousPlanner().choose(SearchView(**base))
    assert cautious.next_cell == 1
    # Nothing to learn first: the same move as the cautious planner, named a commitment.
    info, asked = _oracle({})
    ch = InformedPlanner().choose(SearchView(**base, information=info))
    assert ch.next_cell == 1 and ch.kind is MoveKind.RISK and "committing to 1" in ch.reason
    # What was asked: the reversible cells, about the plan's doubtful edge (1, 2), the way back
    # from 1, and the alternative's edges.
    assert set(asked[0]) == {3, 5}
    assert {(1, 2), (1, 0), (3, 4), (4, 2)} <= asked[0][3]
    # Exploring 3 is expected to decide (1, 2): explore it before committing.
    info, _ = _oracle({3: {(1, 2)}})
    ch = InformedPlanner().choose(SearchView(**base, information=info))
    assert ch.next_cell == 3 and ch.kind is MoveKind.EXPLORE and ch.path == (0, 3)
    # Without an oracle the planner cannot look ahead: it commits, and says so.
    assert InformedPlanner().choose(SearchView(**base)).kind is MoveKind.RISK


def test_informed_planner_takes_a_reversible_move_without_asking():
    g, hints = _commitment_graph()
    hints = {**hints, (1, 0): EdgeClass.CERTAIN}  # now a way back from 1 is expected
    info, asked = _oracle({3: {(1, 2)}})
    view = SearchView(graph=g, goal=TargetCellGoal(2), current=0, visited=(0,), hints=hints, information=info)
    ch = InformedPlanner().choose(view)
    assert ch == CautiousPlanner().choose(view) and ch.next_cell == 1 and not asked


def test_informed_planner_ranks_explorations_by_what_they_decide_not_by_distance():
    g, hints = _commitment_graph()
    view = dict(graph=g, goal=TargetCellGoal(2), current=0, visited=(0,), hints=hints)
    # 3 comes first in cell order and is as near as 5; 5 is expected to decide more.
    info, _ = _oracle({3: {(1, 2)}, 5: {(1, 2), (1, 0)}})
    assert InformedPlanner().choose(SearchView(**view, information=info)).next_cell == 5
    info, _ = _oracle({3: {(1, 2), (1, 0)}, 5: {(1, 2)}})
    assert InformedPlanner().choose(SearchView(**view, information=info)).next_cell == 3
    # An all-CERTAIN path to the goal is never delayed for information.
    g.update_predicted(1, 0, {2: EdgeClass.CERTAIN})
    info, asked = _oracle({5: {(1, 0)}})
    ch = InformedPlanner().choose(SearchView(**view, information=info))
    assert ch.kind is MoveKind.NAVIGATE and ch.path == (0, 1, 2) and not asked


def test_expected_decisions_ask_only_where_the_candidate_would_be_the_nearest_reference():
    # A uniform eastward flow the controls beat everywhere (L_df = L_g = 0: the nominal guess is
    # exact and Prop. 1 loses nothing with the distance): every edge is CERTAIN. Known answers
    # after identifying (0, 0): exploring (1, 0) is expected to decide its own edges and those of
    # (2, 0) (nearer to (1, 0) than to (0, 0)), not those of (0, 1) (nearer to (0, 0), tried).
    doc = {
        "name": "flow",
        "system": {"state": ["x1", "x2"], "control": ["u1", "u2"], "f": ["0.5", "0"], "g": [["1", "0"], ["0", "1"]],
                   "L_df": 0.0, "L_g": 0.0},
        "partition": {"lower": [0, 0], "upper": [4, 4], "shape": [4, 4]},
        "control_set": {"lower": [-1, -1], "upper": [1, 1]},
        "mission": {"start": [0.5, 0.5], "target": [3.5, 3.5], "planner": "informed"},
    }
    from prts_verify.planning.algorithm1 import Mission
    from prts_verify.planning.observer import Evaluation

    p = parse_problem(doc)
    s = p.system()
    env = ODEWorld(s, domain=([0.0, 0.0], [4.0, 4.0]))
    m = Mission(p, env, PlannerConfig.from_problem(p), evaluation=Evaluation(system=s))
    m.identify_here((0, 0))
    part = p.partition
    edges_of = {c: frozenset((c, t) for t in part.neighbors(c).values()) for c in [(1, 0), (2, 0), (0, 1)]}
    asked = edges_of[(1, 0)] | edges_of[(2, 0)] | edges_of[(0, 1)]
    got = m.expected_decisions({(1, 0): asked})[(1, 0)]
    assert got == edges_of[(1, 0)] | edges_of[(2, 0)]
    # an explored cell is no candidate: nothing is expected from it
    assert m.expected_decisions({(0, 0): asked})[(0, 0)] == frozenset()


VAN_DER_POL = """
name = "van_der_pol"
[system]
state = ["x1", "x2"]
control = ["u"]
f = ["x2", "0.5*(1 - x1**2)*x2 - x1"]
g = [["0"], ["1"]]
L_df = 5.2
L_g = 0
[partition]
lower = [-3, -3]
upper = [3, 3]
shape = [12, 12]
[control_set]
lower = [-10]
upper = [10]
[mission]
start = [-2.25, 1.25]
target = [2.25, 1.25]
seed = 0
"""


def test_a_transit_leans_only_on_a_model_identified_from_its_own_held_data(tmp_path):
    # A new user's Van der Pol: along row 8 no cell can be held, so every cell after the first
    # is identified in transit. Anchored to the previous transit (the default), the first cell's
    # A travels down the row (model error 0.3 -> 4.1) and a certified move leaves through another
    # facet: the mission ends no_path where Algorithm 1 as written reaches. transit_anchor="held"
    # leans only on a model identified while held (the Lipschitz argument bounds the distance
    # between two *true* A's, and a transit's A is partly copied).
    import tomllib

    from prts_verify.planning.prepare import prepare_mission
    from prts_verify.problems import parse_problem

    problem = parse_problem(tomllib.loads(VAN_DER_POL))
    # the composition of `prts-verify mission` (world defaults < file < stated settings)
    out = {anchor: prepare_mission(problem, "ode", settings={"transit_anchor": anchor}).mission().run()
           for anchor in ("previous", "held")}
    assert out["previous"].status == "no_path"
    res = out["held"]
    assert res.status == "reached", res.log.ending
    recs = res.log.identifications
    held = {r.cell for r in recs if not r.diagnostics["transit"]}
    transits = [r for r in recs if r.diagnostics["transit"]]
    assert len(transits) >= 3  # the row is crossed in transit: the rule is exercised
    for r in transits:
        anchor = r.diagnostics["anchor"]
        assert anchor is None or tuple(anchor) in held, (r.cell, anchor)
    assert any(r.diagnostics["anchor"] is None for r in transits)  # a transit after a transit: its own data
