"""Algorithm 1 of the paper: the online exploration--navigation loop (orchestration only).

The loop is an explicit state machine (:class:`Mission`, its state in :class:`MissionState`,
the status a :class:`MissionStatus`). Each iteration: identify the current cell (Algorithm 2, ``N`` samples) unless it is
explored; update the predictive graph -- the cell's own edges from its identified model,
and predictions (Propositions 1-2) for the still-uncertain edges of unexplored cells from
the new reference; ask the planner for the next move (:mod:`prts_verify.planning.planners`:
the paper's Dijkstra and ``Path(1)``, or the default planner that explores only where a
certified way back exists); synthesize a feedback law valid on the
whole current cell toward ``Path(1)`` (in the *current* cell, docs/specification.md#erratum-12); run it in
the world until the state leaves the cell or a time budget derived from ``T0`` runs out;
carry on from the cell actually entered. When the target cell is reached, a final
approach drives the state toward the target *state* ``x*`` (Problem 1, not only
Problem 2).

The loop always ends, with one of the statuses

- ``reached`` -- in the target cell (``final_distance`` reports how close to ``x*``);
- ``no_path`` -- the planner has no move; the log's ``ending`` says whether the target is
  unreachable from the current cell in the optimistic graph (uncertain edges allowed) and
  from which visited cells it was still reachable;
- ``stuck`` -- the identification failed, or ``stuck_limit`` consecutive segments ended
  without leaving the cell (the ``ending`` says which);
- ``budget_exhausted`` -- ``max_iterations`` or the simulated-time budget ran out;
- ``left_domain``, ``diverged``, ``fell`` -- the world ended the run (its log is saved);
- ``violated`` -- the trace can no longer satisfy the problem's specification
  (docs/specification.md#section-5).

This module does no mathematics of its own; it calls ``dynamics.sysid``, ``reach``,
``graph`` and the world. Why one module of about 850 lines: it is one state machine whose
steps (settle, identify, choose, run a segment, enter a cell, the final approach) share one
state (the mission state, the graph, the log) and are read in the order they run; what is not
the loop lives beside it: the settings (``config``), the mission's state (``state``), how a
cell is identified (``identification``), the nominal lookahead (``lookahead``), the goals
(``goals``), the planners (``planners``), the settling law (``laws``), the sink-entry observer
(``observer``), the log records (``log``) and the composition of a mission (``prepare``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict
from typing import Any

import numpy as np

from prts_verify.cells import cell_to_json
from prts_verify.dynamics.affine import AffineModel
from prts_verify.envs.base import Environment
from prts_verify.errors import (
    DimensionError,
    IdentificationError,
    OutsideDomainError,
    SimulationDivergedError,
    WorldError,
)
from prts_verify.graph import EdgeClass, EdgeVerdict, PredictiveGraph
from prts_verify.planning.config import PlannerConfig
from prts_verify.planning.identification import Identifier
from prts_verify.planning.laws import HoldLaw
from prts_verify.planning.log import (
    IdentificationRecord,
    MissionLog,
    graph_record_json,
    iteration_record,
    problem_text,
)
from prts_verify.planning.lookahead import NominalLookahead
from prts_verify.planning.observer import Evaluation, SinkObserver
from prts_verify.planning.planners import (
    Choice,
    Goal,
    NoMove,
    Planner,
    SearchView,
    TargetCellGoal,
    make_planner,
)
from prts_verify.planning.state import _WORLD_ENDINGS, MissionResult, MissionState, MissionStatus
from prts_verify.problems import Problem
from prts_verify.reach import (
    ControlSet,
    approach_law,
    classify_edges,
    predict_edges,
    synthesize_feedback,
    time_bound,
)
from prts_verify.reach.robust import balanced_verdict

__all__ = ["Mission", "MissionResult", "MissionState", "MissionStatus", "run_mission"]


Progress = Callable[[str], None]


def _timed(v: EdgeVerdict, *, bounds: str | None = None) -> EdgeVerdict:
    """The reach verdict with the ``T0`` bound of a CERTAIN edge (eq. (time bound)), the graph's
    ``certain_weight="t0"`` weight; the graph stamps the reference and the iteration."""
    return v.replace(t0=time_bound(v) if v.edge_class is EdgeClass.CERTAIN else None, bounds=bounds)


class Mission:
    """One run of Algorithm 1 as an explicit state machine.

    Each :meth:`step` is one iteration: settle in a freshly entered cell, identify it if it is
    unexplored (:meth:`identify_here`: Algorithm 2, then the graph update), ask the planner for a
    move (:meth:`choose`) and run its segment (:meth:`run_segment`); :meth:`finish` does the final
    approach to ``x*`` and closes the log. Use :func:`run_mission`.

    Parameters
    ----------
    problem, env, config, env_name, progress, start, target, goal, planner
        As in :func:`run_mission`: the problem, the world, the settings, the world's name for the
        log, a per-iteration text callback, the mission points, the goal and the planner.
    evaluation : Evaluation, optional
        What the evaluation knows of the truth (ground-truth edges, the true linearization's
        distance to each identified model), for the log only; the mission never holds the true
        system, and the planner sees none of it.
    """

    def __init__(
        self,
        problem: Problem,
        env: Environment,
        config: PlannerConfig | None = None,
        *,
        env_name: str = "ode",
        evaluation: Evaluation | None = None,
        progress: Progress | None = None,
        start: Any = None,
        target: Any = None,
        goal: Goal | None = None,
        planner: Planner | None = None,
    ) -> None:
        cfg = config or PlannerConfig.from_problem(problem)
        part = problem.partition
        if env.state_dim != problem.n or env.control_dim != problem.m:
            raise DimensionError(
                f"the world has state/control dimensions ({env.state_dim}, {env.control_dim}), "
                f"the problem ({problem.n}, {problem.m})"
            )
        if start is None or target is None:
            if problem.mission is None:
                raise DimensionError("the problem has no [mission] table: give start and target")
        x0 = np.asarray(start if start is not None else problem.mission.start_float, dtype=float)
        xstar = np.asarray(target if target is not None else problem.mission.target_float, dtype=float)
        for name, p in (("start", x0), ("target", xstar)):
            if p.shape != (problem.n,) or not np.all(np.isfinite(p)):
                raise DimensionError(f"{name}: expected {problem.n} finite coordinates, got {p!r}")
        start_cell = part.locate(x0)  # raises OutsideDomainError
        target_cell = part.locate(xstar)
        if np.array_equal(x0, xstar):
            raise OutsideDomainError("start and target are the same point: there is nothing to plan")
        self.problem, self.env, self.cfg, self.part = problem, env, cfg, part
        self.x0, self.xstar = x0, xstar
        self.evaluation = evaluation
        self.goal: Goal = goal if goal is not None else _default_goal(problem, target_cell)
        violation = self.goal.on_enter(start_cell)  # the start cell is the trace's first letter
        self.planner: Planner = planner if planner is not None else make_planner(cfg.planner)
        self.L_df = problem.L_df if cfg.L_df is None else cfg.L_df
        self.L_g = problem.L_g if cfg.L_g is None else cfg.L_g
        if cfg.model_bounds == "on" and not callable(getattr(env, "velocity_errors", None)):
            raise WorldError(f"model_bounds = 'on': the world {env_name!r} does not bound its velocity measurements, "
                             "so an identified model's error cannot be bounded; use 'auto' or 'off'")
        self.max_it = cfg.max_iterations or 2 * len(part.cells)
        # What the planner declares it needs (its lookahead, transit identification); the
        # config overrides either. The loop never asks which planner it runs.
        needs = self.planner.needs
        lookahead_radius = cfg.lookahead_radius if cfg.lookahead_radius is not None else needs.lookahead_radius
        self.transit = bool(cfg.transit if cfg.transit is not None else needs.transit)
        self.say = progress or (lambda _msg: None)
        self.wall0 = time.perf_counter()
        self.log = MissionLog(
            problem_name=problem.name,
            problem_toml=problem_text(problem),
            env=env_name,
            config=asdict(cfg) | {"L_df": self.L_df, "L_g": self.L_g},
            start=x0.tolist(),
            target=xstar.tolist(),
            planner=self.planner.kind.value,
        )
        self.P_u = ControlSet.from_polytope(problem.P_u)
        self.identifier = Identifier(problem, env, cfg, self.P_u, self.L_df, self.L_g)
        gt_pairs = None
        if evaluation is not None:
            gt_pairs = evaluation.ground_truth_edges(part, self.P_u, compute=cfg.ground_truth, soundness=cfg.soundness,
                                                     L_df=self.L_df, L_g=self.L_g, name=problem.name)
        # The evaluation's observer: the ground truth stays out of everything the planner reads.
        self.observer: SinkObserver | None = None
        if gt_pairs is not None:
            # a specification's sink entries are judged in the product with its automaton
            self.observer = SinkObserver(gt_pairs, self.goal.goal_cells(part.cells), spec=getattr(self.goal, "spec", None),
                                         cells=part.cells)
            self.log.ground_truth = [[cell_to_json(s), cell_to_json(t)] for s, t in self.observer.edges]
            self.log.sink_entries = 0
        self.centers = {c: part.center_float(c) for c in part.cells}
        self.graph = PredictiveGraph(
            part.candidate_edges(),
            self.centers,
            cell_width=_cell_width(part),
            certain_weight=cfg.certain_weight,
            gamma=cfg.gamma,
            combine=cfg.combine,
        )
        self.lookahead = NominalLookahead(part, self.centers, self.P_u, problem.P_u.box_float, cfg, L_df=self.L_df,
                                          L_g=self.L_g, radius=lookahead_radius, cell_width=_cell_width(part))
        self.state = MissionState(current=start_cell)
        st = self.state
        st.ts, st.xs, st.us = [np.array([0.0])], [x0[None, :]], [np.zeros((1, problem.m))]
        env.reset(x0, seed=cfg.seed)
        self.log.cells.append(start_cell)
        st.visited.append(start_cell)
        if violation:
            st.end(MissionStatus.VIOLATED, violation)

    # ------------------------------------------------------------------ the loop
    def run(self) -> MissionResult:
        """Step until the status is no longer ``running``, then :meth:`finish`."""
        st = self.state
        try:
            while st.status is MissionStatus.RUNNING:
                if st.iteration >= self.max_it:
                    if self.goal.is_goal(st.current):
                        st.end(MissionStatus.REACHED, "in the goal cell")
                    else:
                        st.end(MissionStatus.BUDGET_EXHAUSTED, f"{self.max_it} iterations without reaching the goal")
                    break
                self.step()
        except SimulationDivergedError as e:
            st.end(MissionStatus.DIVERGED, f"simulation diverged: {e}")
            self.log.notes.append(f"simulation diverged: {e}")
        return self.finish()

    def step(self) -> None:
        """One iteration of Algorithm 1 (ends the mission by setting ``state.status``)."""
        st, cfg = self.state, self.cfg
        if self.goal.is_goal(st.current):
            st.end(MissionStatus.REACHED, "in the goal cell")
            return
        if float(st.ts[-1][-1]) > cfg.sim_time_budget:
            st.end(MissionStatus.BUDGET_EXHAUSTED, f"simulated time over {cfg.sim_time_budget:g} s")
            return
        it = st.iteration
        st.iteration += 1
        t_it = time.perf_counter()
        base = self._transit_law(st.current) if st.just_entered and st.current not in st.models else None
        if base is None and st.just_entered and not self.settle(it):
            return
        st.just_entered = False
        if st.current not in st.models and not self.identify_step(it, base):
            return
        t_upd = time.perf_counter()
        choice = self.choose()
        t_search = time.perf_counter()
        if isinstance(choice, NoMove):
            self._end_no_path(it, choice, t_it, t_upd, t_search)
            return
        self.run_segment(it, choice, t_it, t_upd, t_search)

    # ------------------------------------------------------------------ steps
    def settle(self, it: int) -> bool:
        """Steer a freshly entered state inward; ``False`` when that moved it (or ended the run).

        The state entered on a facet. Leaving from there at once is possible (the drift may carry
        it straight back out during identification, and a certified law only keeps
        ``n^T xdot <= 0`` on the facet, which the true system may violate by a hair, bouncing the
        state between two cells at zero time): steer it inward first, with the cell's own model
        or the neighbour's it came from.
        """
        st, cfg = self.state, self.cfg
        model = st.models.get(st.current, st.models.get(st.prev))
        if model is None or cfg.settle_time <= 0:
            return True
        law: Any = approach_law(model, self.problem.P_u, self.centers[st.current], gain=cfg.final_gain)
        if cfg.settle_law == "hold":
            law = HoldLaw.of(law)
        roll = self.env.run_feedback(law, t_max=cfg.settle_time, region=self._region(st.current))
        _append_rollout(roll, st.ts, st.xs, st.us)
        st.just_entered = False
        if roll.reason in _WORLD_ENDINGS:
            st.end(_WORLD_ENDINGS[roll.reason], f"the world ended the run while settling in {st.current} ({roll.reason})")
            return False
        if roll.exited:
            moved = _entered_cell(self.part, st.current, roll)
            self._drift_into(moved, f"iteration {it}: settling in {st.current} left it into {moved}")
            return False
        return True

    def identify_step(self, it: int, base: Any = None) -> bool:
        """Identify the current cell and update the graph; ``False`` when the state moved or the run ended.

        ``it``: the iteration number (for the log); ``base``: the transit law the excitation is
        added to (``PlannerConfig.transit``).
        """
        st, part = self.state, self.part
        cur = st.current
        try:
            self.identify_here(cur, base)
        except IdentificationError as e:
            if base is None or bool(part.cell(cur).contains_float(self.env.state)):
                self.log.notes.append(f"iteration {it}: identification in {cur} failed: {e}")
                st.end(MissionStatus.STUCK, f"identification in {cur} failed (rank-deficient or unusable data): {e}",
                       cell=cell_to_json(cur))
                return False
            # A transit crossed the cell before it was determined: it stays unexplored.
            _record_world(self.env, st.ts, st.xs, st.us)
            return self._left_during_identification(
                it, base, f"the state left the state box crossing {cur}",
                f"crossing {cur} (too fast to identify it) entered", note_box=False)
        if not bool(part.cell(cur).contains_float(self.env.state)):
            # Identification let the state drift out; carry on from where it is (the model of
            # the cell left stays valid for that cell).
            return self._left_during_identification(
                it, base, f"the drift carried the state out of the state box during identification in {cur}",
                f"identification in {cur} drifted into", note_box=True)
        return True

    def _left_during_identification(self, it: int, base: Any, left_box: str, entered: str, *, note_box: bool) -> bool:
        """The state left the current cell while it was being identified: end the mission if it
        left the state box (a cell lies inside it), else carry on from the cell it entered.
        Always ``False`` (the iteration is over)."""
        st, part = self.state, self.part
        if not bool(part.domain.contains_float(self.env.state)):
            st.end(MissionStatus.LEFT_DOMAIN, left_box)
            if note_box:
                self.log.notes.append(f"iteration {it}: {left_box}")
            return False
        moved = _locate_state(part, self.env.state)
        if base is not None:
            self._transit_outcome(moved)
        self._drift_into(moved, f"iteration {it}: {entered} {moved}")
        return False

    def _transit_outcome(self, moved: Any) -> None:
        """A transit that left its cell elsewhere than toward the plan's next cell is not tried there again.

        The nominal law is a guess: where it sends the state back through the entry facet (at
        ``"pwa"`` a certified law only keeps the velocity off that facet's outside, and the
        true system may push back) or out sideways, the cell is settled and identified at its
        centre the next time, as Algorithm 2 does.
        """
        st = self.state
        if not (len(st.plan) >= 2 and moved == st.plan[1]):
            st.no_transit.add(st.current)

    def choose(self) -> Choice | NoMove:
        """Ask the planner for the next move (it sees the graph, the goal and the history only)."""
        st = self.state
        observe = getattr(self.goal, "observe", None)
        if observe is not None:
            # A specification goal picks its subgoal on the product with the optimistic graph
            # (ABSENT left out; certain 1, uncertain 3 as the recoverable planner weighs them):
            # a hop count, not eq. (unknown weight), whose far uncertain edges are the cheap ones.
            observe({e: (1.0 if self.graph.edge_class(*e) is EdgeClass.CERTAIN else 3.0)
                     for e in self.graph.candidate_edges if self.graph.edge_class(*e) is not EdgeClass.ABSENT},
                    st.current)
        view = SearchView(
            graph=self.graph,
            goal=self.goal,
            current=st.current,
            visited=tuple(st.visited),
            avoided=frozenset(st.avoided),
            tried=tuple(st.tried),
            hints=self.lookahead.hints,
            hint_margins=self.lookahead.hint_margins,
            slips=self.lookahead.slips,
            information=self.expected_decisions if self.planner.needs.information else None,
        )
        return self.planner.choose(view)

    def expected_decisions(self, asked: Mapping[Any, frozenset]) -> dict[Any, frozenset]:
        """Which of the ``asked[u]`` doubtful edges exploring ``u`` is expected to decide (:attr:`SearchView.information`).

        ``u``'s model is taken to be its nominal one (the lookahead's guess): its own edges are
        expected decided where their nominal class is CERTAIN or ABSENT; an edge out of another
        unexplored cell ``s`` where Propositions 1-2 from that guess decide it -- asked only
        where ``u`` would be the nearest reference of ``s`` (farther references were tried, and
        the bounds grow with the distance) within ``predict_radius``. An expectation for ranking
        explorations, never a verdict: nothing here enters the graph.
        """
        st, cfg = self.state, self.cfg
        hints, nominal = self.lookahead.hints, self.lookahead.nominal
        explored = list(st.models)
        ref = np.array([self.centers[r] for r in explored]) if explored else np.zeros((0, self.problem.n))
        out: dict[Any, set] = {u: set() for u in asked}
        pairs: list[tuple[Any, Any]] = []
        models: dict[Any, AffineModel] = {}
        for u, edges in asked.items():
            m_u = nominal.get(u)
            if m_u is None or u in st.models:
                continue
            c_u = self.centers[u]
            for (s, t) in edges:
                if s == u:
                    if hints.get((s, t)) in (EdgeClass.CERTAIN, EdgeClass.ABSENT):
                        out[u].add((s, t))
                    continue
                if s in st.models:
                    continue
                d_u = float(np.linalg.norm(self.centers[s] - c_u))
                if cfg.predict_radius is not None and d_u > cfg.predict_radius:
                    continue
                if len(ref) and d_u >= float(np.min(np.linalg.norm(ref - self.centers[s], axis=1))):
                    continue
                models[u] = m_u
                pairs.append((u, s))
        pairs = list(dict.fromkeys(pairs))
        if pairs:
            pred = predict_edges(self.part, pairs, models, self.P_u, L_df=self.L_df, L_g=self.L_g, bounds=cfg.bounds,
                                 soundness=cfg.soundness, backend=cfg.lp_backend)
            for (u, s, t), v in pred.items():
                if v.edge_class is not EdgeClass.UNCERTAIN and (s, t) in asked[u]:
                    out[u].add((s, t))
        return {u: frozenset(es) for u, es in out.items()}

    def run_segment(self, it: int, choice: Choice, t_it: float, t_upd: float, t_search: float) -> None:
        """Run the feedback toward ``choice.next_cell`` until the state leaves the cell or time runs out.

        A CERTAIN own-model edge runs the synthesized certified feedback
        (docs/specification.md#erratum-8); any other edge (a numerical tie the exact check could
        not settle) runs an approach law, recorded as uncertified. ``it`` is the iteration number;
        ``t_it``, ``t_upd`` and ``t_search`` the wall-clock stamps of the iteration's start, of the
        end of the graph update and of the end of the search (the log's timings).
        """
        st, cfg, part = self.state, self.cfg, self.part
        cur, nxt = st.current, choice.next_cell
        st.tried.append((cur, nxt))
        verdict = self.graph.edge_info(cur, nxt)
        own_v = st.own_verdicts[cur][(cur, nxt)]
        if own_v.edge_class is EdgeClass.CERTAIN:
            # Centre the certified vertex controls away from the side facets (erratum 11).
            own_v = balanced_verdict(own_v) if cfg.balanced_controls else own_v
            law = synthesize_feedback(own_v.certificate)
            t0 = time_bound(own_v, x0=self.env.state)
            certified = True
        else:
            law = approach_law(st.models[cur], self.problem.P_u, part.center_float(nxt), gain=cfg.final_gain)
            t0 = math.inf
            certified = False
        budget = float(np.clip(cfg.segment_factor * (t0 if np.isfinite(t0) else cfg.segment_cap), cfg.segment_floor, cfg.segment_cap))
        roll = self.env.run_feedback(law, t_max=budget, region=self._region(cur))
        _append_rollout(roll, st.ts, st.xs, st.us)
        if certified and roll.reason not in _WORLD_ENDINGS:
            # the certificate promises an exit through this facet within t0
            ok = roll.exited and _entered_cell(part, cur, roll) == nxt and roll.duration <= t0 * (1 + 1e-9)
            if not ok:
                self.log.certified_failures += 1
        entered = None
        if roll.reason in _WORLD_ENDINGS:
            st.end(_WORLD_ENDINGS[roll.reason], f"the world ended the run during the segment {cur} -> {nxt} ({roll.reason})")
        elif roll.exited:
            st.failures = 0
            entered = _entered_cell(part, cur, roll)
            if entered != nxt:
                self.log.unintended_transitions += 1
        else:
            st.failures += 1
            # The model was not good enough where the state now is: learn again from here.
            if st.failures < cfg.stuck_limit:
                st.models.pop(cur, None)
        self.log.iterations.append(
            iteration_record(it, cur, list(choice.path), nxt, entered, verdict.edge_class.name, certified, roll.duration,
                       roll.reason, self.graph, t_it, t_upd, t_search, move_kind=choice.kind.value, reason_text=choice.reason)
        )
        self.say(
            f"[{it:3d}] cell {cur} -> {nxt} ({verdict.edge_class.name.lower()}, {choice.kind.value}"
            f"{'' if certified else ', uncertified law'}): "
            f"{roll.reason} after {roll.duration:.2f} s" + (f", entered {entered}" if entered is not None else "")
            + f" | graph {self.graph.counts()}"
        )
        if st.status is not MissionStatus.RUNNING:
            return
        if st.failures >= cfg.stuck_limit:
            if self.planner.needs.reroutes_stuck_moves and (cur, nxt) not in st.avoided:
                # The state can be held here but not moved toward nxt: plan around that edge
                # (the paper's loop, kept as it was for planner="paper", ends the mission).
                st.avoided.add((cur, nxt))
                st.failures = 0
                self.log.notes.append(f"iteration {it}: {cur} -> {nxt} failed {cfg.stuck_limit} times: avoided from now on")
                return
            st.end(MissionStatus.STUCK,
                   f"the state could not be moved out of {cur} toward {nxt}: {st.failures} segments in a row ended "
                   "inside the cell (re-identified each time)", cell=cell_to_json(cur))
            return
        if entered is not None:
            # The rest of the planned path: the transit law of the cell entered heads for its next cell.
            st.plan = tuple(choice.path[1:]) if entered == nxt else ()
            self._enter(entered, planned=(entered == nxt), note=None)

    def identify_here(self, cell: Any, base: Any = None) -> None:
        """Algorithm 2 in ``cell`` (:class:`~prts_verify.planning.identification.Identifier`),
        then "Update G_s": own-model edges and predictions near it.

        ``base``: the transit law the excitation is added to (``PlannerConfig.transit``), or ``None``.
        """
        st, cfg, part = self.state, self.cfg, self.part
        center = part.center_float(cell)
        t_id = time.perf_counter()
        # A transit's A leans on the previous cell's. With transit_anchor = "held" only on a cell
        # identified while held: the Lipschitz argument bounds the distance between two true A's,
        # and a transit's A is partly copied (down a row that cannot be held, the copy travels).
        anchored = base is not None and st.prev in st.models and (cfg.transit_anchor == "previous"
                                                                  or st.prev not in st.transits)
        found = self.identifier.run(cell, seed=cfg.seed + 7919 * st.ident_count,
                                    next_seed=cfg.seed + 7919 * (st.ident_count + 1), prior=st.models.get(st.prev),
                                    base=base, anchor_ridge=cfg.transit_ridge if anchored else 0.0)
        if base is not None:
            st.transits.add(cell)
        st.ident_count += 1
        st.version += 1
        st.tried.clear()
        ident, model, own, bound_note, decisive = found.ident, found.model, found.own, found.bound_note, found.decisive
        st.models[cell] = model
        err = None if self.evaluation is None else self.evaluation.model_error(center, ident.model)
        self.log.identifications.append(
            IdentificationRecord(
                cell=cell,
                center=center.tolist(),
                A=ident.model.A.tolist(),
                B=ident.model.B.tolist(),
                c=ident.model.c.tolist(),
                diagnostics={
                    "rank": int(ident.rank),
                    "condition_number": float(ident.condition_number),
                    "residual_norm": float(ident.residual_norm),
                    "displacement": float(ident.displacement),
                    "samples": int(ident.samples),
                    # a transit: identified on the way out, under the nominal law toward the plan
                    "transit": base is not None,
                    # the held cell whose A the transit's fit leaned on (transit_ridge), or None
                    "anchor": cell_to_json(st.prev) if anchored else None,
                    "seconds": time.perf_counter() - t_id,
                    # the data-driven error bound (docs/reach.md#identified-models), or why none
                    "bound": bound_note,
                },
                model_error=err,
            )
        )
        _record_world(self.env, st.ts, st.xs, st.us)
        graph = self.graph
        graph.mark_explored(cell)
        st.own_verdicts[cell] = own
        self.lookahead.note_weak_facets(cell, model)
        graph.update_own(cell, {t: _timed(v) for (_s, t), v in own.items()})
        # Predict only what can still change: unexplored sources near the new reference that
        # still have an uncertain edge (Prop. 1-2 weaken with the distance d to the reference).
        c_r = self.centers[cell]
        sources = list(
            dict.fromkeys(
                s
                for (s, t) in graph.edges(EdgeClass.UNCERTAIN)
                if s not in st.models
                and (cfg.predict_radius is None or np.linalg.norm(self.centers[s] - c_r) <= cfg.predict_radius)
            )
        )
        if sources and decisive:
            pred = predict_edges(
                part,
                [(cell, s) for s in sources],
                {cell: model},
                self.P_u,
                L_df=self.L_df,
                L_g=self.L_g,
                bounds=cfg.bounds,
                soundness=cfg.soundness,
                backend=cfg.lp_backend,
            )
            by_source: dict[Any, dict[Any, EdgeVerdict]] = {}
            for (_r, s, t), v in pred.items():
                by_source.setdefault(s, {})[t] = _timed(v, bounds=cfg.bounds)
            for s, vs in by_source.items():
                graph.update_predicted(s, cell, vs)
        if self.lookahead.radius > 0:
            # A planner that never reads the hints (the paper's) declares no lookahead: no cost.
            self.lookahead.update(cell, st.models)

    def final_approach(self) -> bool | None:
        """Drive the state toward ``x*`` inside the goal cell (Problem 1,
        docs/specification.md#erratum-12); return whether the state left the state box on the
        way (``None``: the approach failed, the notes say why)."""
        st = self.state
        try:
            if st.current not in st.models:
                self.identify_here(st.current)
            law = approach_law(st.models[st.current], self.problem.P_u, self.xstar, gain=self.cfg.final_gain)
            dom = self.part.domain
            roll = self.env.run_feedback(law, t_max=self.cfg.final_time, region=(np.asarray(dom.A_float), np.asarray(dom.b_float)))
            _append_rollout(roll, st.ts, st.xs, st.us)
        except (IdentificationError, SimulationDivergedError) as e:
            self.log.notes.append(f"final approach failed: {e}")
            return None
        return bool(roll.exited)

    def finish(self) -> MissionResult:
        """Final approach when reached; close the log (ending, trajectory, times)."""
        st, log = self.state, self.log
        approached = st.status is MissionStatus.REACHED and self.cfg.final_approach and self.goal.approach_target(st.current)
        left_box = self.final_approach() if approached else None
        final = np.asarray(self.env.state, dtype=float)
        log.status = st.status.value
        log.ending = dict(st.ending) or {"status": st.status.value, "reason": ""}
        if approached:
            self._say_how_the_approach_ended(final, left_box)
        log.final_state = final.tolist()
        log.final_distance = float(np.linalg.norm(final - self.xstar))
        log.flips = [graph_record_json(f) for f in self.graph.flips]
        log.conflicts = [graph_record_json(c) for c in self.graph.conflicts]
        log.t = np.concatenate(st.ts)
        log.x = np.concatenate(st.xs)
        log.u = np.concatenate(st.us)
        log.sim_time = float(log.t[-1])
        log.wall_time = time.perf_counter() - self.wall0
        return MissionResult(st.status, log, self.graph)

    def _say_how_the_approach_ended(self, final: np.ndarray, left_box: bool | None) -> None:
        """The ending says whether the final approach held the state in the goal cell (Problem 1).

        "Reached" means the goal cell was entered; ``x*`` need not be an equilibrium the controls
        can hold, so the approach may end elsewhere: the ending's ``approach_held``,
        ``final_cell`` and reason state what happened, with the distance to ``x*``. ``left_box``
        is :meth:`final_approach`'s outcome.
        """
        log, cell = self.log, self.state.current
        d = float(np.linalg.norm(final - self.xstar))
        inside = left_box is False and self.part.domain.contains(final)
        final_cell = self.part.locate(final) if inside else None
        held = final_cell == cell
        if left_box is None:
            how = f"the final approach failed (see the notes); the state is {d:.3g} from x*"
        elif held:
            how = f"the final approach held the state there, {d:.3g} from x*"
        elif final_cell is None:
            how = f"the final approach did not hold it: the state left the state box, {d:.3g} from x*"
        else:
            how = f"the final approach did not hold it: the state ended in {final_cell}, {d:.3g} from x*"
        log.ending["reason"] = f"{log.ending.get('reason') or 'in the goal cell'}; {how}"
        log.ending["approach_held"] = bool(held)
        log.ending["final_cell"] = None if final_cell is None else cell_to_json(final_cell)

    # ------------------------------------------------------------------ bookkeeping
    def _transit_law(self, cell: Any) -> Any:
        """The nominal model's certified feedback from ``cell`` toward the next cell of the plan, or ``None``.

        Only for an unexplored cell entered along a plan whose next move the nominal model of the
        lookahead certifies, and only where that model can barely hold the state off a facet
        (``_note_weak_facets``; elsewhere the cell is identified at its centre) --
        ``PlannerConfig.transit``. A guess, never a verdict of the graph.
        """
        plan = self.state.plan
        if not self.transit or len(plan) < 2 or plan[0] != cell or cell not in self.lookahead.nominal:
            return None
        if cell not in self.lookahead.unholdable or cell in self.state.no_transit:
            return None  # the state can be held here (or a transit failed): identify at the centre
        e = (cell, plan[1])
        if self.lookahead.hints.get(e) is not EdgeClass.CERTAIN:
            return None
        v = classify_edges(self.part, {cell: self.lookahead.nominal[cell]}, self.P_u, soundness=self.cfg.soundness,
                           L_df=self.L_df, L_g=self.L_g, edges=[e], backend=self.cfg.lp_backend)[e]
        if v.edge_class is not EdgeClass.CERTAIN:
            return None
        v = balanced_verdict(v) if self.cfg.balanced_controls else v
        return synthesize_feedback(v.certificate)

    def _region(self, cell: Any) -> tuple[np.ndarray, np.ndarray]:
        P = self.part.cell(cell)
        return (np.asarray(P.A_float), np.asarray(P.b_float))

    def _drift_into(self, cell: Any, why: str) -> None:
        """Record a move of the state outside a segment (settling, identifying) into ``cell``.

        Into the next cell of the planned path it is the transit the steering headed for
        (``PlannerConfig.transit``): planned, not unintended, and the path goes on from there.
        """
        st = self.state
        if self.transit and len(st.plan) >= 2 and cell == st.plan[1]:
            st.plan = st.plan[1:]
            self._enter(cell, planned=True, note=f"{why} (the planned next cell: a transit)")
            return
        st.plan = ()
        self.log.unintended_transitions += 1
        self._enter(cell, planned=False, note=why)

    def _enter(self, cell: Any, *, planned: bool, note: str | None) -> None:
        st, log = self.state, self.log
        if note is not None:
            log.notes.append(note)
        a = st.current
        st.prev, st.current = a, cell
        if self.goal.forbidden(cell):  # never planned: an unintended entry the formula forbids
            log.safety_violations += 1
        q_before = getattr(self.goal, "q", None)  # a specification's automaton state (the observer's product)
        violation = self.goal.on_enter(cell)
        log.cells.append(cell)
        if violation and st.status is MissionStatus.RUNNING:
            st.end(MissionStatus.VIOLATED, violation, cell=cell_to_json(cell))
        if cell not in st.visited:
            st.visited.append(cell)
        st.just_entered = True
        self._note_bounce(a, cell)
        if self.observer is not None:
            states = None if self.observer.spec is None else (q_before, self.goal.q)
            record = self.observer.entry(a, cell, planned=planned, iteration=st.iteration - 1,
                                         move_kind=log.iterations[-1].move_kind if planned and log.iterations else None,
                                         states=states)
            if record is not None:
                log.sink_entries = (log.sink_entries or 0) + 1
                log.sink_entry_records.append(record)

    def _note_bounce(self, a: Any, b: Any) -> None:
        # Bounces: the state entered b from a and came straight back to a. An edge that bounces
        # `bounce_limit` times is avoided in the search (its class is untouched): it exists for
        # the model, but the state cannot stay in b (e.g. a drift the true system cannot resist).
        st, cells = self.state, self.log.cells
        if len(cells) >= 3 and cells[-3] == b and cells[-2] == a:
            key = (b, a)
            st.bounces[key] = st.bounces.get(key, 0) + 1
            if st.bounces[key] >= self.cfg.bounce_limit and key not in st.avoided:
                st.avoided.add(key)
                self.log.notes.append(f"edge {key[0]} -> {key[1]} bounced back {st.bounces[key]} times: avoided from now on")

    def _end_no_path(self, it: int, nm: NoMove, t_it: float, t_upd: float, t_search: float) -> None:
        st = self.state
        visited_ok = [cell_to_json(c) for c in nm.reachable_from_visited if c != st.current]
        if nm.reachable_optimistic:
            where = "the goal is still reachable from here in the optimistic graph"
        elif nm.reachable_ignoring_avoided:
            where = "the goal is reachable from here only through edges avoided after repeated bounces"
        else:
            where = "the goal is unreachable from here even with every uncertain edge allowed"
        earlier = (f"; it was reachable from {len(visited_ok)} cell(s) visited earlier, e.g. {visited_ok[-1]}"
                   if visited_ok else "; it is unreachable from every visited cell")
        lost = self.log.where_the_way_was_lost(set(nm.reachable_from_visited)) if not nm.reachable_optimistic else None
        why_lost = f"; {lost.pop('text')}" if lost else ""
        st.end(MissionStatus.NO_PATH, f"{nm.reason}: {where}{earlier}{why_lost}",
               reachable_optimistic=nm.reachable_optimistic, reachable_ignoring_avoided=nm.reachable_ignoring_avoided,
               reachable_from_visited=visited_ok, cell=cell_to_json(st.current), **({"lost_at": lost} if lost else {}))
        self.log.iterations.append(
            iteration_record(it, st.current, None, None, None, None, False, 0.0, "no_path", self.graph, t_it, t_upd, t_search,
                       reason_text=st.ending["reason"])
        )
        self.say(f"[{it:3d}] cell {st.current}: {st.ending['reason']}")


def run_mission(
    problem: Problem,
    env: Environment,
    config: PlannerConfig | None = None,
    *,
    env_name: str = "ode",
    true_system: Any = None,
    progress: Progress | None = None,
    start: Any = None,
    target: Any = None,
    ground_truth_edges: Any = None,
    goal: Goal | None = None,
    planner: Planner | None = None,
) -> MissionResult:
    """Run Algorithm 1 on ``env`` for ``problem``; returns the result with its log.

    Parameters
    ----------
    problem : Problem
        Partition, ``P_u``, constants and mission (start ``x_0``, target ``x*``).
    env : Environment
        The world; the planner sees only its states, velocities and time.
    config : PlannerConfig, optional
        Defaults to :meth:`PlannerConfig.from_problem`; ``config.planner`` names the planner.
    env_name : str
        Recorded in the log.
    true_system : ControlAffineSystem, optional
        When given (the ODE world), the ground-truth edge set, the sink entries and the
        identification error against the true linearization are recorded in the log -- never
        used to plan.
    progress : callable, optional
        Called with one line of text per iteration.
    start, target : array_like, optional
        Override the problem's mission points.
    ground_truth_edges : list of (s, t), optional
        A ground-truth edge set to record in the log (for worlds without analytic ``f, g``,
        e.g. :func:`prts_verify.planning.worlds.identified_ground_truth`).
    goal : Goal, optional
        What to reach; default: the cell containing ``x*`` (:class:`TargetCellGoal`).
    planner : Planner, optional
        Overrides ``config.planner`` (e.g. a :class:`RecoverablePlanner` with other options).

    Raises
    ------
    DimensionError
        The world's dimensions do not match the problem.
    OutsideDomainError
        A start or target outside the state box.

    Notes
    -----
    Paper: Algorithm 1; docs/specification.md#erratum-12 (controller in the current cell, the cell
    actually entered becomes current, a status when there is no path, a final approach to ``x*``).
    """
    evaluation = None
    if true_system is not None or ground_truth_edges is not None:
        evaluation = Evaluation(system=true_system, edges=ground_truth_edges)
    return Mission(
        problem, env, config, env_name=env_name, evaluation=evaluation, progress=progress, start=start,
        target=target, goal=goal, planner=planner,
    ).run()


def _default_goal(problem: Problem, target_cell: Any) -> Goal:
    """``F target`` unless the problem file states a ``[specification]`` (docs/specification.md#section-5)."""
    spec = getattr(problem, "specification", None)
    if spec is not None and spec.explicit:
        from prts_verify.specs import SpecGoal

        return SpecGoal(spec, problem.partition.cells)
    return TargetCellGoal(target_cell)


# ------------------------------------------------------------------------------- helpers


def _cell_width(part: Any) -> float:
    h = getattr(part, "h", None)
    if h is not None:
        return float(min(h))
    V = part.cell(part.cells[0]).vertices_float
    return float(np.min(np.ptp(V, axis=0)))


def _record_world(env: Environment, ts: list, xs: list, us: list) -> None:
    ts.append(np.array([env.time]))
    xs.append(np.asarray(env.state, dtype=float)[None, :])
    us.append(np.zeros((1, us[0].shape[1])))


def _append_rollout(roll: Any, ts: list, xs: list, us: list) -> None:
    ts.append(np.asarray(roll.t, dtype=float))
    xs.append(np.asarray(roll.x, dtype=float))
    us.append(np.asarray(roll.u, dtype=float))


def _entered_cell(part: Any, current: Any, roll: Any) -> Any:
    """The cell across the facet the state crossed (the world tells which row), else locate."""
    if roll.exit_row is not None:
        nb = part.neighbor(current, int(roll.exit_row))
        if nb is not None:
            return nb
    x = np.asarray(roll.final_state, dtype=float)
    P = part.cell(current)
    # Nudge along the crossed normal so a point on the shared facet lands in the new cell.
    slack = np.asarray(P.A_float) @ x - np.asarray(P.b_float)
    i = int(np.argmax(slack))
    n = np.asarray(P.unit_normals_float)[i]
    return part.locate(np.clip(x + 1e-9 * n, *part.domain.box_float))


def _locate_state(part: Any, x: Any) -> Any:
    lo, hi = part.domain.box_float
    return part.locate(np.clip(np.asarray(x, dtype=float), lo, hi))
