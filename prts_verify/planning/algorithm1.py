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
``graph`` and the world.
"""

from __future__ import annotations

import enum
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from prts_verify.cells import cell_to_json
from prts_verify.dynamics.affine import AffineModel
from prts_verify.dynamics.sysid import identify
from prts_verify.envs.base import Environment
from prts_verify.errors import (
    DimensionError,
    IdentificationError,
    NonFiniteError,
    OutsideDomainError,
    SimulationDivergedError,
)
from prts_verify.graph import EdgeClass, EdgeVerdict, PredictiveGraph
from prts_verify.planning.log import IdentificationRecord, IterationRecord, MissionLog
from prts_verify.planning.planners import (
    Choice,
    Goal,
    NoMove,
    Planner,
    PlannerKind,
    SearchView,
    TargetCellGoal,
    make_planner,
)
from prts_verify.problems import Problem
from prts_verify.reach import (
    ControlSet,
    approach_law,
    classify_edges,
    ground_truth,
    predict_edges,
    synthesize_feedback,
    time_bound,
)
from prts_verify.reach.feedback import ApproachLaw
from prts_verify.reach.robust import balanced_verdict

__all__ = ["HoldLaw", "Mission", "MissionResult", "MissionState", "MissionStatus", "PlannerConfig", "run_mission"]


@dataclass(frozen=True)
class PlannerConfig:
    """Settings of Algorithm 1 (defaults: the paper's experiment where it states them).

    Parameters
    ----------
    bounds : {"paper", "tight"}
        Appendix A bounds for Propositions 1-2 (docs/specification.md#erratum-4).
    soundness : {"pwa", "nonlinear"}
        Guarantee level of every verdict (docs/specification.md#soundness-levels).
    gamma : float
        ``gamma`` of eq. (unknown weight); the paper uses 100.
    sysid_samples, sysid_dt, sysid_u_scale : Algorithm 2's ``N``, ``T`` and input size.
    sysid_ridge : float
        Tikhonov weight on ``A`` (:func:`prts_verify.dynamics.sysid.fit_affine`); 0 in the ODE world.
    sysid_hold : bool
        Steer toward the cell centre at every identification step (see ``identify``).
    certain_weight : {"constant", "t0"}
        Weight of CERTAIN edges (the paper's experiment: constant).
    combine : {"all", "latest"}
        Combine predictions of every explored reference (docs/specification.md#edge-classes) or the paper's
        latest one.
    max_iterations : int or None
        Loop budget; default ``2 * number of cells``.
    stuck_limit : int
        Consecutive segments that end without leaving the cell before the status ``stuck``
        (each failed segment re-identifies the cell from where the state is).
    segment_factor, segment_floor, segment_cap : float
        A segment runs for at most ``clip(segment_factor * T0, segment_floor, segment_cap)``
        seconds (``T0`` from eq. (time bound); erratum 9).
    sim_time_budget : float
        Total simulated seconds before ``budget_exhausted``.
    final_approach : bool
        Drive to ``x*`` inside the target cell (Problem 1).
    final_time : float
        Duration of the final approach.
    final_gain : float
        Proportional gain of the final approach (1/s).
    seed : int
        Seeds every random choice of the planner (identification excitation).
    L_df, L_g : float or None
        Lipschitz constants; default: the problem's stated ones.
    ground_truth : bool
        Record the ground-truth edge set in the log when the world's true model is known.
    balanced_controls : bool
        Interpolate re-centred certified vertex controls (:mod:`prts_verify.reach.robust`)
        instead of the classification LP's, whose invariance rows sit at equality.
    planner : {"paper", "cautious", "recoverable"}
        How the next move is chosen (:mod:`prts_verify.planning.planners`): ``"cautious"``
        (default: it reaches more often than Algorithm 1 on every measured problem, see
        docs/planning.md) ranks by a nominal lookahead and never plans into a predicted sink;
        ``"paper"`` is Algorithm 1 as written (Dijkstra, ``Path(1)``) and reproduces the
        paper's numbers; ``"recoverable"`` explores only where a certified way back exists.
    lookahead_radius : float or None
        After each identification, classify the edges of unexplored cells within this many
        cell widths under nominal models (a lookahead for the planner's ranking only, never an
        edge class; 0 disables). ``None``: the planner's own default (``recoverable``: 2, as
        measured in docs/planning.md; ``cautious``: the whole grid, which it needs to see a
        sink coming; ``paper``: none, it never reads the hints).
    bounce_limit : int
        After the state has entered a cell and come straight back this many times over one
        edge, the search avoids that edge (docs/specification.md#erratum-11: an edge of the model that
        the true system cannot follow; without this the mission chatters until its budget is spent).
    lp_backend : str
        LP backend of the reach layer (``"enumeration"``: batched; ``"clarabel"``: one solver
        call per LP, the naive baseline of ``benchmarks/bench_mission.py``).
    settle_time : float
        On entering an unexplored cell, steer toward its centre for this long with the
        model of the cell the state came from, before identifying (0 disables).
    settle_law : {"clip", "hold"}
        The settling law: ``"clip"`` clips the approach law's control coordinatewise (the
        earlier behaviour); ``"hold"`` (:class:`HoldLaw`) cancels the drift first and scales
        the correction toward the centre so the control stays in ``P_u`` without turning its
        direction. Neither is certified.
    predict_radius : float or None
        After each identification, predict (Prop. 1-2) the uncertain edges of unexplored
        cells whose centres lie within this distance of the new reference (``None``: all).
        The bounds grow with the distance ``d``, so far cells are rarely decided; this keeps
        each update proportional to a neighbourhood, not to the whole partition.
    transit : bool or None
        On entering an unexplored cell along a planned path, skip settling and identify it
        under the feedback a *nominal* model certifies toward the next cell of the path (the
        nearest identified model with its input matrix moved along the fitted gradient of
        ``g``, as in the lookahead), with Algorithm 2's excitation added. Where the controls
        can barely hold the state (a drift close to their authority), holding it at the
        centre lets it slide out sideways, often into a sink, while a reach-control law toward
        the exit keeps it off the side facets -- the way the true edge exists (a rush through
        the cell). Not certified: the nominal model is a guess, so this is an exploration,
        and a cell left before it is identified stays unexplored. ``None``: the planner's
        default (``cautious``: on; the others: off, Algorithm 1 as written).
    lookahead_curvature : bool
        The nominal lookahead also extrapolates the drift to second order, with ``dA/dx``
        fitted to the identified ``A`` like the gradient of ``g`` (``False``: the nearest
        model's ``A`` and ``c`` as they are).
    lookahead_soundness : {"pwa", "nonlinear"} or None
        The level at which the lookahead classifies nominal models (default ``"nonlinear"``;
        ``None``: the mission's own). A nominal model is a guess whose error nothing bounds, so
        even a ``"pwa"`` mission asks it for a certificate with the margin ``rho`` before
        calling an edge plausible (measured at ``pwa``: vortex detour pairs 30 % -> 70 %, the
        paper's 20 pairs 85 % -> 90 %, no change at ``"nonlinear"``).
    transit_ridge : float
        Tikhonov weight pulling a transit identification's ``A`` toward the neighbouring
        model's (:func:`~prts_verify.dynamics.sysid.identify` ``anchor_ridge``): the samples of
        a crossing lie near one line and barely determine ``A`` across it.
    """

    bounds: str = "tight"
    soundness: str = "pwa"
    gamma: float = 100.0
    sysid_samples: int = 100
    sysid_dt: float = 0.001
    sysid_u_scale: float = 0.5
    sysid_ridge: float = 0.0
    sysid_hold: bool = False
    certain_weight: str = "constant"
    combine: str = "all"
    max_iterations: int | None = None
    stuck_limit: int = 3
    segment_factor: float = 2.0
    segment_floor: float = 0.5
    segment_cap: float = 30.0
    sim_time_budget: float = 600.0
    final_approach: bool = True
    final_time: float = 3.0
    final_gain: float = 4.0
    seed: int = 0
    L_df: float | None = None
    L_g: float | None = None
    ground_truth: bool = True
    predict_radius: float | None = 6.0
    balanced_controls: bool = True
    settle_time: float = 0.3
    lp_backend: str = "enumeration"
    bounce_limit: int = 3
    planner: str = "cautious"
    lookahead_radius: float | None = None
    settle_law: str = "clip"
    slip_fraction: float = 0.15
    transit: bool | None = None
    transit_ridge: float = 1.0
    lookahead_curvature: bool = True
    lookahead_soundness: str | None = "nonlinear"

    def __post_init__(self) -> None:
        make_planner(self.planner)  # a typo in the planner's name fails here, not mid-mission

    @classmethod
    def from_problem(cls, problem: Problem, defaults: Mapping[str, Any] | None = None, **overrides: Any) -> PlannerConfig:
        """The mission settings of a problem file, with explicit overrides.

        A later source wins: the class defaults, then ``defaults`` (what a world needs, e.g.
        its identification step), then the problem file's ``[mission]`` keys, then
        ``overrides`` (``None`` values are ignored). :func:`prts_verify.planning.prepare.prepare_mission`
        composes a mission this way for the command line and the sweep.

        Parameters
        ----------
        problem : Problem
            Its ``[mission]`` table, when it has one.
        defaults : mapping, optional
            Fields that replace the class defaults but yield to the problem file.
        """
        kw: dict[str, Any] = dict(defaults or {})
        M = problem.mission
        if M is not None:
            kw.update(gamma=M.gamma, sysid_samples=M.sysid_samples, seed=M.seed, bounds=M.bounds, soundness=M.soundness)
            if M.sysid_dt is not None:
                kw["sysid_dt"] = M.sysid_dt
            if M.sysid_u_scale is not None:
                kw["sysid_u_scale"] = M.sysid_u_scale
            if M.max_iterations is not None:
                kw["max_iterations"] = M.max_iterations
            if getattr(M, "planner", None) is not None:
                kw["planner"] = M.planner
        kw.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**kw)


@dataclass(frozen=True, eq=False)
class MissionResult:
    """What :func:`run_mission` returns: the status, the log and the final graph."""

    status: MissionStatus
    log: MissionLog
    graph: PredictiveGraph

    def __repr__(self) -> str:
        return f"MissionResult(status={self.status.value!r}, cells={len(self.log.cells)}, identifications={len(self.log.identifications)})"

    def _repr_html_(self) -> str:
        """The mission at a glance in Jupyter: status, ending, counts, distance and times."""
        import html

        log = self.log
        distinct = len(set(log.cells))
        sinks = "not known (no ground truth)" if log.sink_entries is None else str(log.sink_entries)
        dist = "-" if log.final_distance is None else f"{log.final_distance:.3g}"
        rows = [
            ("status", self.status.value),
            ("ending", log.ending.get("reason", "") or "-"),
            ("planner", log.planner),
            ("cells visited", f"{len(log.cells)} ({distinct} distinct)"),
            ("identifications", str(len(log.identifications))),
            ("unintended transitions", str(log.unintended_transitions)),
            ("sink entries", sinks),
            ("safety violations", str(log.safety_violations)),
            ("final distance", dist),
            ("simulated time", f"{log.sim_time:.1f} s"),
            ("wall time", f"{log.wall_time:.1f} s"),
        ]
        body = "".join(f"<tr><th style='text-align:left'>{k}</th><td style='text-align:left'>{html.escape(v)}</td></tr>"
                       for k, v in rows)
        return f"<b>MissionResult</b> ({html.escape(log.problem_name)}, {html.escape(log.env)})<table>{body}</table>"


Progress = Callable[[str], None]


def _timed(v: EdgeVerdict, *, bounds: str | None = None) -> EdgeVerdict:
    """The reach verdict with the ``T0`` bound of a CERTAIN edge (eq. (time bound)), the graph's
    ``certain_weight="t0"`` weight; the graph stamps the reference and the iteration."""
    return v.replace(t0=time_bound(v) if v.edge_class is EdgeClass.CERTAIN else None, bounds=bounds)


class MissionStatus(enum.StrEnum):
    """How a mission stands (``status`` in docs/specification.md#section-4); a ``str`` so logs and
    tests read it plainly."""

    RUNNING = "running"
    REACHED = "reached"
    NO_PATH = "no_path"
    STUCK = "stuck"
    BUDGET_EXHAUSTED = "budget_exhausted"
    LEFT_DOMAIN = "left_domain"
    DIVERGED = "diverged"
    FELL = "fell"
    # the trace can no longer satisfy the specification (docs/specification.md#section-5)
    VIOLATED = "violated"


_WORLD_ENDINGS = {"left_domain": MissionStatus.LEFT_DOMAIN, "diverged": MissionStatus.DIVERGED, "fell": MissionStatus.FELL}


@dataclass
class MissionState:
    """The mutable state of one mission's loop (everything that changes between iterations).

    Kept in one object, not in closures, so every step of the loop reads and writes it
    explicitly. ``version`` counts the graph changes that can change a plan (identifications);
    ``tried`` holds the moves taken since the last change (a planner does not repeat them).
    """

    current: Any
    prev: Any = None
    just_entered: bool = False
    status: MissionStatus = MissionStatus.RUNNING
    iteration: int = 0
    failures: int = 0
    ident_count: int = 0
    version: int = 0
    models: dict[Any, AffineModel] = field(default_factory=dict)
    own_verdicts: dict[Any, dict] = field(default_factory=dict)
    bounces: dict[tuple[Any, Any], int] = field(default_factory=dict)
    avoided: set[tuple[Any, Any]] = field(default_factory=set)
    tried: list[tuple[Any, Any]] = field(default_factory=list)
    visited: list[Any] = field(default_factory=list)
    plan: tuple[Any, ...] = ()
    no_transit: set[Any] = field(default_factory=set)
    ending: dict[str, Any] = field(default_factory=dict)
    ts: list = field(default_factory=list)
    xs: list = field(default_factory=list)
    us: list = field(default_factory=list)

    def end(self, status: MissionStatus, reason: str, **details: Any) -> None:
        """End the mission with ``status`` and a one-line ``reason`` (kept for the log's ending);
        ``details`` (cell, reachability flags, ...) are stored beside them."""
        self.status = status
        self.ending = {"status": status.value, "reason": reason, **details}


class Mission:
    """One run of Algorithm 1 as an explicit state machine.

    Each :meth:`step` is one iteration: settle in a freshly entered cell, identify it if it is
    unexplored (:meth:`identify_here`: Algorithm 2, then the graph update), ask the planner for a
    move (:meth:`choose`) and run its segment (:meth:`run_segment`); :meth:`finish` does the final
    approach to ``x*`` and closes the log. Use :func:`run_mission`.

    Parameters
    ----------
    problem, env, config, env_name, true_system, progress, start, target, ground_truth_edges, goal, planner
        As in :func:`run_mission`: the problem, the world, the settings, the world's name for the
        log, the true system (ODE world: ground truth and sink entries, never used to plan), a
        per-iteration text callback, the mission points, a ground-truth edge set to record, the
        goal and the planner.
    """

    def __init__(
        self,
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
        self.true_system = true_system
        self.goal: Goal = goal if goal is not None else _default_goal(problem, target_cell)
        violation = self.goal.on_enter(start_cell)  # the start cell is the trace's first letter
        self.planner: Planner = planner if planner is not None else make_planner(cfg.planner)
        self.L_df = problem.L_df if cfg.L_df is None else cfg.L_df
        self.L_g = problem.L_g if cfg.L_g is None else cfg.L_g
        self.max_it = cfg.max_iterations or 2 * len(part.cells)
        self.lookahead_radius = (cfg.lookahead_radius if cfg.lookahead_radius is not None
                                 else _LOOKAHEAD.get(self.planner.kind, 0.0))
        self.transit = bool(cfg.transit if cfg.transit is not None else self.planner.kind in _TRANSIT)
        self.say = progress or (lambda _msg: None)
        self.wall0 = time.perf_counter()
        self.log = MissionLog(
            problem_name=problem.name,
            problem_toml=_problem_text(problem),
            env=env_name,
            config=asdict(cfg) | {"L_df": self.L_df, "L_g": self.L_g},
            start=x0.tolist(),
            target=xstar.tolist(),
            planner=self.planner.kind.value,
        )
        self.P_u = ControlSet.from_polytope(problem.P_u)
        gt_pairs = None
        if true_system is not None and cfg.ground_truth:
            # At the mission's own soundness level: under "nonlinear" an edge of the pwa ground
            # truth that no nonlinear certificate can cover is not a way out of a sink.
            gt = ground_truth(part, true_system, self.P_u, name=problem.name)
            gt_pairs = gt.existing
            if cfg.soundness != "pwa":
                nl = classify_edges(part, gt.models, self.P_u, soundness=cfg.soundness, L_df=self.L_df, L_g=self.L_g)
                gt_pairs = [e for e, v in nl.items() if v.edge_class is EdgeClass.CERTAIN]
        elif ground_truth_edges is not None:
            gt_pairs = [(s, t) for s, t in ground_truth_edges]
        self._gt_good: set | None = None
        if gt_pairs is not None:
            self.log.ground_truth = [[cell_to_json(s), cell_to_json(t)] for s, t in gt_pairs]
            self._gt_good = _cells_reaching(gt_pairs, self.goal.goal_cells(part.cells))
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
        self.hints: dict[tuple[Any, Any], EdgeClass] = {}
        self.nominal: dict[Any, AffineModel] = {}
        self.hint_margins: dict[tuple[Any, Any], float] = {}
        self.slips: dict[Any, tuple[Any, ...]] = {}
        self.unholdable: set[Any] = set()  # cells with a facet the (own or nominal) model can barely push off
        self._u_box = _box_bounds(problem)
        self._hint_dist: dict[Any, float] = {}
        self._hint_G: np.ndarray | None = None
        self._hint_H: np.ndarray | None = None
        # Facet normals and neighbours per cell, for the slip test (read once, not per model).
        self._facets = {c: (np.asarray(part.cell(c).A_float), part.neighbors(c)) for c in part.cells}
        self._cell_list = list(part.cells)
        self._center_arr = np.array([self.centers[c] for c in self._cell_list])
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
            hints=self.hints,
            hint_margins=self.hint_margins,
            slips=self.slips,
        )
        return self.planner.choose(view)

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
            _it_record(it, cur, list(choice.path), nxt, entered, verdict.edge_class.name, certified, roll.duration,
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
            if self.planner.kind is not PlannerKind.PAPER and (cur, nxt) not in st.avoided:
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
        """Algorithm 2 in ``cell``, then "Update G_s": own-model edges and predictions near it.

        ``base``: the transit law the excitation is added to (``PlannerConfig.transit``), or ``None``.
        """
        st, cfg, part, problem = self.state, self.cfg, self.part, self.problem
        P = part.cell(cell)
        center = part.center_float(cell)
        t_id = time.perf_counter()
        ident = identify(
            self.env,
            center=center,
            samples=cfg.sysid_samples,
            dt=cfg.sysid_dt,
            u_scale=cfg.sysid_u_scale,
            seed=cfg.seed + 7919 * st.ident_count,
            cell=(np.asarray(P.A_float), np.asarray(P.b_float)),
            u_bounds=_box_bounds(problem),
            ridge=cfg.sysid_ridge,
            prior=st.models.get(st.prev),
            hold=cfg.sysid_hold,
            base=base,
            anchor_ridge=cfg.transit_ridge if base is not None else 0.0,
        )
        st.ident_count += 1
        st.version += 1
        st.tried.clear()
        st.models[cell] = ident.model
        err = None
        if self.true_system is not None:
            lin = self.true_system.linearize(center)
            zero = np.zeros(problem.m)
            err = {
                "A": float(np.linalg.norm(ident.model.A - lin.A, 2)),
                "B": float(np.linalg.norm(ident.model.B - lin.B, 2)),
                "c_local": float(np.linalg.norm(ident.model.velocity(center, zero) - lin.velocity(center, zero))),
            }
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
                    "seconds": time.perf_counter() - t_id,
                },
                model_error=err,
            )
        )
        _record_world(self.env, st.ts, st.xs, st.us)
        graph = self.graph
        graph.mark_explored(cell)
        own_edges = [(cell, t) for t in part.neighbors(cell).values()]
        own = classify_edges(
            part, {cell: ident.model}, self.P_u, soundness=cfg.soundness, L_df=self.L_df, L_g=self.L_g, edges=own_edges,
            backend=cfg.lp_backend,
        )
        st.own_verdicts[cell] = own
        self._note_weak_facets(cell, ident.model)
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
        if sources:
            pred = predict_edges(
                part,
                [(cell, s) for s in sources],
                {cell: ident.model},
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
        if self.lookahead_radius > 0:
            # The paper's planner never reads the hints: do not pay for them.
            self._nominal_lookahead(cell, ident.model)

    def _nominal_lookahead(self, cell: Any, model: AffineModel) -> None:
        """Classify the edges of unexplored cells near ``cell`` under *nominal* models (a guess).

        The nominal model of an unexplored cell ``s`` is the nearest explored model ``(A, B, c)``
        with its input matrix moved along the gradient of ``g`` fitted to all identified
        ``B`` so far (:func:`_input_gradient`): an affine model has a constant ``B``, so
        extrapolating it alone cannot see the control authority fade (on the paper's example
        ``g_11 = 1 + 0.02 x_1``: the drift of 4.5 cannot be beaten westward of a certain column,
        and the nearest model's extrapolation called every such edge CERTAIN, measured). Not a
        verdict -- nothing bounds a nominal model's error: the planner only ranks moves with it
        (:class:`~prts_verify.planning.planners.SearchView` ``hints`` and ``hint_margins``).
        Classified at the mission's soundness level, so at ``"nonlinear"`` a nominal UNCERTAIN
        means "no nonlinear certificate expected here".
        """
        st, cfg, part = self.state, self.cfg, self.part
        c_r = self.centers[cell]
        h = _cell_width(part)
        explored = list(st.models)
        X = np.array([self.centers[r] for r in explored])
        G = _input_gradient(X, [st.models[r].B for r in explored])
        # The drift's curvature the same way (dA/dx fitted to the identified A): an affine
        # extrapolation cannot see a flow that strengthens with the distance (a vortex's ring).
        Hc = _input_gradient(X, [st.models[r].A for r in explored]) if cfg.lookahead_curvature else None
        # Incremental (idea 6): redo every cell in the radius only when the fitted gradient moved
        # by more than a fifth since the last full pass; otherwise only the cells whose nearest
        # explored model is now this one (their nominal model changed; the others' hardly).
        full = _moved(self._hint_G, G) or _moved(self._hint_H, Hc)
        # All cells at once (a loop over ~400 cells per identification cost more than its LPs).
        d_all = np.linalg.norm(self._center_arr - c_r, axis=1)
        explored_mask = np.fromiter((c in st.models for c in self._cell_list), dtype=bool, count=len(self._cell_list))
        cand = np.flatnonzero(~explored_mask & (d_all <= self.lookahead_radius * h + 1e-9))
        near_idx = []
        for j in cand.tolist():
            s, d = self._cell_list[j], float(d_all[j])
            closer = d < self._hint_dist.get(s, math.inf)
            if closer:
                self._hint_dist[s] = d
            if full or closer:
                near_idx.append(j)
        if full:
            self._hint_G, self._hint_H = G, Hc
        if not near_idx:
            return
        near = [self._cell_list[j] for j in near_idx]
        Xs = self._center_arr[near_idx]
        nearest = np.argmin(np.linalg.norm(X[None, :, :] - Xs[:, None, :], axis=2), axis=1)
        models = dict(zip(near, nominal_models([st.models[r] for r in explored], X, nearest, Xs, G, Hc)))
        edges = [(s, t) for s in near for t in self._facets[s][1].values()]
        verdicts = classify_edges(part, models, self.P_u, soundness=cfg.lookahead_soundness or cfg.soundness, L_df=self.L_df,
                                  L_g=self.L_g, edges=edges, backend=cfg.lp_backend)
        for e, v in verdicts.items():
            self.hints[e] = v.edge_class
            self.hint_margins[e] = float(v.margin)
        for s, m in models.items():
            self._note_weak_facets(s, m)
            self.nominal[s] = m

    def _note_weak_facets(self, cell: Any, model: AffineModel) -> None:
        """Record the facets of ``cell`` the controls can barely push away from, under ``model``:
        the neighbours across them in ``slips[cell]``, and ``cell`` in ``unholdable`` when there
        is any (the state box's boundary included).

        For each facet ``n_i^T x <= b_i`` of the cell: the largest velocity away from it at the
        centre, ``r_i = max_{u in P_u} -n_i^T (A x_c + B u + c)``, as a fraction of the control
        authority ``max_u |n_i^T B u|``. Below ``slip_fraction`` the state cannot be held off
        that facet for long -- while settling and identifying (Algorithm 2 needs the state to
        stay in the cell), a side exit of the true system there is likely (measured on the
        paper's example: every unplanned sink entry of the cautious planner happened that way).
        A ranking heuristic for the planner (and the transit's trigger), never a verdict.
        """
        H, nbs = self._facets[cell]
        lo, hi = self._u_box
        drift = model.A @ self.centers[cell] + model.c
        a = -(H @ model.B)
        best = -(H @ drift) + np.maximum(a * lo, a * hi).sum(axis=1)
        auth = np.maximum(np.abs(a * lo), np.abs(a * hi)).sum(axis=1)
        weak = (auth > 0) & (best < self.cfg.slip_fraction * auth)
        # A weak facet on the state box's boundary has no neighbour to slip into, but the state
        # slides out of the box there just the same: such a cell is not holdable (transit).
        (self.unholdable.add if bool(np.any(weak)) else self.unholdable.discard)(cell)
        self.slips[cell] = tuple(nb for i, nb in nbs.items() if weak[i])

    def final_approach(self) -> None:
        """Drive the state toward ``x*`` inside the goal cell (Problem 1,
        docs/specification.md#erratum-12)."""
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

    def finish(self) -> MissionResult:
        """Final approach when reached; close the log (ending, trajectory, times)."""
        st, log = self.state, self.log
        if st.status is MissionStatus.REACHED and self.cfg.final_approach and self.goal.approach_target(st.current):
            self.final_approach()
        final = np.asarray(self.env.state, dtype=float)
        log.status = st.status.value
        log.ending = dict(st.ending) or {"status": st.status.value, "reason": ""}
        log.final_state = final.tolist()
        log.final_distance = float(np.linalg.norm(final - self.xstar))
        log.flips = [_jsonable(f) for f in self.graph.flips]
        log.conflicts = [_jsonable(c) for c in self.graph.conflicts]
        log.t = np.concatenate(st.ts)
        log.x = np.concatenate(st.xs)
        log.u = np.concatenate(st.us)
        log.sim_time = float(log.t[-1])
        log.wall_time = time.perf_counter() - self.wall0
        return MissionResult(st.status, log, self.graph)

    # ------------------------------------------------------------------ bookkeeping
    def _transit_law(self, cell: Any) -> Any:
        """The nominal model's certified feedback from ``cell`` toward the next cell of the plan, or ``None``.

        Only for an unexplored cell entered along a plan whose next move the nominal model of the
        lookahead certifies, and only where that model can barely hold the state off a facet
        (``_note_weak_facets``; elsewhere the cell is identified at its centre) --
        ``PlannerConfig.transit``. A guess, never a verdict of the graph.
        """
        plan = self.state.plan
        if not self.transit or len(plan) < 2 or plan[0] != cell or cell not in self.nominal:
            return None
        if cell not in self.unholdable or cell in self.state.no_transit:
            return None  # the state can be held here (or a transit failed): identify at the centre
        e = (cell, plan[1])
        if self.hints.get(e) is not EdgeClass.CERTAIN:
            return None
        v = classify_edges(self.part, {cell: self.nominal[cell]}, self.P_u, soundness=self.cfg.soundness,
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
        violation = self.goal.on_enter(cell)
        log.cells.append(cell)
        if violation and st.status is MissionStatus.RUNNING:
            st.end(MissionStatus.VIOLATED, violation, cell=cell_to_json(cell))
        if cell not in st.visited:
            st.visited.append(cell)
        st.just_entered = True
        self._note_bounce(a, cell)
        if self._gt_good is not None and a in self._gt_good and cell not in self._gt_good:
            log.sink_entries = (log.sink_entries or 0) + 1
            log.sink_entry_records.append(
                {"from": cell_to_json(a), "to": cell_to_json(cell), "planned": planned, "iteration": st.iteration - 1,
                 "move_kind": log.iterations[-1].move_kind if planned and log.iterations else None}
            )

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
        st.end(MissionStatus.NO_PATH, f"{nm.reason}: {where}{earlier}",
               reachable_optimistic=nm.reachable_optimistic, reachable_ignoring_avoided=nm.reachable_ignoring_avoided,
               reachable_from_visited=visited_ok, cell=cell_to_json(st.current))
        self.log.iterations.append(
            _it_record(it, st.current, None, None, None, None, False, 0.0, "no_path", self.graph, t_it, t_upd, t_search,
                       reason_text=st.ending["reason"])
        )
        self.say(f"[{it:3d}] cell {st.current}: {st.ending['reason']}")


@dataclass(frozen=True, eq=False)
class HoldLaw(ApproachLaw):
    """Settling law: cancel the model's drift, then head for the centre as fast as ``P_u`` allows.

    ``u = u_0 + s u_1`` with ``u_0 = B^+(-(A x + c))`` (the model's drift cancelled, clipped to
    the box when even that is out of reach) and ``u_1 = B^+ k (x^* - x)``; ``s in [0, 1]`` is the
    largest step keeping ``u`` in the box. Clipping ``u_0 + u_1`` coordinatewise instead (the
    plain approach law) turns the closed-loop velocity: near a drift the controls can barely
    resist, a saturated coordinate gives up exactly the authority that holds the state off the
    side facet (on the paper's example with ``g``'s cross terms, the state entering a cell of
    column 6 slid into the sink west of it while "settling", measured). Not certified: a
    best-effort law for the few tenths of a second before the cell is identified.
    """

    @classmethod
    def of(cls, law: Any) -> HoldLaw:
        """The hold law with the data (model, target, gain, box) of an :class:`ApproachLaw`."""
        return cls(law.A, law.B_pinv, law.c, law.x_star, law.gain, law.lo, law.hi)

    def __call__(self, x: object) -> np.ndarray:
        xa = np.asarray(x, dtype=np.float64)
        u0 = np.clip(-(xa @ self.A.T + self.c) @ self.B_pinv.T, self.lo, self.hi)
        u1 = (self.gain * (self.x_star - xa)) @ self.B_pinv.T
        s = 1.0
        for k in range(u0.shape[0]):
            if u1[k] > 0:
                s = min(s, (self.hi[k] - u0[k]) / u1[k])
            elif u1[k] < 0:
                s = min(s, (self.lo[k] - u0[k]) / u1[k])
        return u0 + max(s, 0.0) * u1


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
    return Mission(
        problem, env, config, env_name=env_name, true_system=true_system, progress=progress, start=start,
        target=target, ground_truth_edges=ground_truth_edges, goal=goal, planner=planner,
    ).run()


def _default_goal(problem: Problem, target_cell: Any) -> Goal:
    """``F target`` unless the problem file states a ``[specification]`` (docs/specification.md#section-5)."""
    spec = getattr(problem, "specification", None)
    if spec is not None and spec.explicit:
        from prts_verify.specs import SpecGoal

        return SpecGoal(spec, problem.partition.cells)
    return TargetCellGoal(target_cell)


def _cells_reaching(edges: Any, goals: list[Any]) -> set[Any]:
    """Cells from which some goal cell is reachable along ``edges`` (goals included)."""
    into: dict[Any, list[Any]] = {}
    for s, t in edges:
        into.setdefault(t, []).append(s)
    seen = set(goals)
    stack = list(goals)
    while stack:
        u = stack.pop()
        for s in into.get(u, ()):
            if s not in seen:
                seen.add(s)
                stack.append(s)
    return seen


# ------------------------------------------------------------------------------- helpers
#: Lookahead radius (cell widths) per planner when the config leaves it open.
_LOOKAHEAD = {PlannerKind.RECOVERABLE: 2.0, PlannerKind.CAUTIOUS: math.inf, PlannerKind.PAPER: 0.0}
_TRANSIT = {PlannerKind.CAUTIOUS}


def nominal_models(models: list[AffineModel], X: np.ndarray, nearest: np.ndarray, Xs: np.ndarray,
                   G: np.ndarray | None, H: np.ndarray | None) -> list[AffineModel]:
    """The lookahead's guesses: cell ``j`` at ``Xs[j]`` from the identified ``models[nearest[j]]`` at ``X[nearest[j]]``.

    ``G[k] = dB/dx_k`` and ``H[k] = dA/dx_k`` are the gradients fitted over the identified
    models (:func:`_input_gradient`; ``None``: not used). With ``d = Xs[j] - X[nearest[j]]`` the
    input matrix is ``B + G d`` and the drift is taken to second order,
    ``f(x_s) ~ f(x_k) + A d + (H d) d / 2`` with the slope ``A + H d`` -- exact for a quadratic
    drift and an affine ``g``. A guess: nothing bounds its error, it only ranks moves (never a
    verdict). Vectorized over the cells (the lookahead builds ~280 per identification); the
    arrays are checked once for the whole batch.
    """
    A0 = np.stack([m.A for m in models])[nearest]
    B0 = np.stack([m.B for m in models])[nearest]
    c0 = np.stack([m.c for m in models])[nearest]
    D = Xs - X[nearest]
    # Stacked matmuls, not einsum/tensordot over the batch: the same BLAS products per cell as
    # the one-cell formula (tests/planning/test_planners.py), so the guesses are the same to the bit.
    B = B0 if G is None else B0 + _along(G, D)
    A, c = A0, c0
    if H is not None:
        dA = _along(H, D)
        f_s = _mv(A0, Xs) + c0 + 0.5 * _mv(dA, D)
        A = A0 + dA
        c = f_s - _mv(A, Xs)
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B)) and np.all(np.isfinite(c))):
        raise NonFiniteError("nominal model: non-finite entries (a diverging fitted gradient)")
    return [AffineModel.from_checked(A[j], B[j], c[j], Xs[j], "nominal") for j in range(len(Xs))]


def _along(G: np.ndarray, D: np.ndarray) -> np.ndarray:
    """``tensordot(G, d, axes=([0], [0]))`` for every row ``d`` of ``D`` (N, n) -> (N, *G.shape[1:])."""
    n = G.shape[0]
    Gt = G.reshape(n, -1).T.copy()  # what tensordot multiplies: (prod(rest), n), C-contiguous
    return np.matmul(Gt[None], D[:, :, None]).reshape((D.shape[0], *G.shape[1:]))


def _mv(M: np.ndarray, V: np.ndarray) -> np.ndarray:
    """``M[k] @ V[k]`` for every k: (N, n, p) x (N, p) -> (N, n)."""
    return np.matmul(M, V[:, :, None])[:, :, 0]


def _moved(old: np.ndarray | None, new: np.ndarray | None) -> bool:
    """A fitted gradient appeared, vanished or moved by more than a fifth (the lookahead's full-pass rule)."""
    if (old is None) != (new is None):
        return True
    return new is not None and float(np.linalg.norm(new - old)) > 0.2 * max(float(np.linalg.norm(old)), 1e-12)


def _input_gradient(X: np.ndarray, Bs: list[np.ndarray]) -> np.ndarray | None:
    """Least-squares gradient ``G[k] = dB/dx_k`` of the identified input matrices (``None``: too few).

    Fits ``B_i = B_0 + sum_k X[i, k] G[k]`` over the explored centres, the minimum-norm solution:
    along directions the centres do not span (a mission along one row) the gradient is 0, along
    the others it is the data's. Needs two centres (else ``None``: the nearest ``B`` is used as
    it is).
    """
    N, n = X.shape
    if N < 2:
        return None
    R = np.hstack([np.ones((N, 1)), X - X.mean(axis=0)])
    Y = np.stack([np.asarray(B, dtype=float).ravel() for B in Bs])
    coef, *_ = np.linalg.lstsq(R, Y, rcond=None)
    m = np.asarray(Bs[0]).shape
    return coef[1:].reshape((n, *m))


def _problem_text(problem: Problem) -> str:
    if problem.source:
        try:
            with open(problem.source, encoding="utf-8") as fh:
                return fh.read()
        except OSError:
            pass
    import json

    return "# reconstructed\n" + json.dumps(problem.raw)


def _cell_width(part: Any) -> float:
    h = getattr(part, "h", None)
    if h is not None:
        return float(min(h))
    V = part.cell(part.cells[0]).vertices_float
    return float(np.min(np.ptp(V, axis=0)))


def _box_bounds(problem: Problem) -> tuple[np.ndarray, np.ndarray]:
    V = np.asarray(problem.P_u.vertices_float)
    return V.min(axis=0), V.max(axis=0)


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
    return part.locate(np.clip(x + 1e-9 * n, *_domain_box(part)))


def _locate_state(part: Any, x: Any) -> Any:
    lo, hi = _domain_box(part)
    return part.locate(np.clip(np.asarray(x, dtype=float), lo, hi))


def _domain_box(part: Any) -> tuple[np.ndarray, np.ndarray]:
    V = np.asarray(part.domain.vertices_float)
    return V.min(axis=0), V.max(axis=0)


def _it_record(it, cell, path, nxt, entered, edge_class, certified, seg, reason, graph, t_it, t_upd, t_search, *,
               move_kind=None, reason_text=None) -> IterationRecord:
    return IterationRecord(
        index=it,
        cell=cell,
        path=path,
        next_cell=nxt,
        entered=entered,
        edge_class=edge_class,
        certified=bool(certified),
        segment_time=float(seg),
        exit_reason=reason,
        counts=graph.counts(),
        snapshot=graph.snapshot(),
        timings={"identify_and_update": t_upd - t_it, "search": t_search - t_upd, "total": time.perf_counter() - t_it},
        move_kind=move_kind,
        reason=reason_text,
    )


def _jsonable(rec: Any) -> dict[str, Any]:
    """A Flip or Conflict of the graph as plain JSON (edge classes by name, no certificates)."""
    out: dict[str, Any] = {"edge": [cell_to_json(c) for c in rec.edge], "iteration": rec.iteration}
    for name in ("old", "new", "certain", "absent"):
        info = getattr(rec, name, None)
        if info is not None:
            out[name] = {"class": info.edge_class.name, "provenance": info.reason, "margin": info.margin}
    return out
