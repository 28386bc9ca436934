"""Algorithm 1 of the paper: the online exploration--navigation loop (orchestration only).

Each iteration: identify the current cell (Algorithm 2, ``N`` samples) unless it is
explored; update the predictive graph -- the cell's own edges from its identified model,
and predictions (Propositions 1-2) for the still-uncertain edges of unexplored cells from
the new reference; search the graph (Dijkstra); synthesize a feedback law valid on the
whole current cell toward ``Path(1)`` (SPEC erratum 12: in the *current* cell); run it in
the world until the state leaves the cell or a time budget derived from ``T0`` runs out;
carry on from the cell actually entered. When the target cell is reached, a final
approach drives the state toward the target *state* ``x*`` (Problem 1, not only
Problem 2).

The loop always ends, with one of the statuses

- ``reached`` -- in the target cell (``final_distance`` reports how close to ``x*``);
- ``no_path`` -- the target is unreachable in the current graph (every path uses an
  ABSENT edge);
- ``stuck`` -- ``stuck_limit`` consecutive segments ended without leaving the cell;
- ``budget_exhausted`` -- ``max_iterations`` or the simulated-time budget ran out;
- ``left_domain``, ``diverged``, ``fell`` -- the world ended the run (its log is saved).

This module does no mathematics of its own; it calls ``dynamics.sysid``, ``reach``,
``graph`` and the world.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from prts_verify.dynamics.affine import AffineModel
from prts_verify.dynamics.sysid import identify
from prts_verify.envs.base import Environment
from prts_verify.errors import (
    DimensionError,
    IdentificationError,
    OutsideDomainError,
    SimulationDivergedError,
)
from prts_verify.graph import EdgeClass, EdgeInfo, PredictiveGraph
from prts_verify.planning.log import IdentificationRecord, IterationRecord, MissionLog, cell_key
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
from prts_verify.reach.robust import balanced_verdict

__all__ = ["PlannerConfig", "MissionResult", "run_mission"]


@dataclass(frozen=True)
class PlannerConfig:
    """Settings of Algorithm 1 (defaults: the paper's experiment where it states them).

    Parameters
    ----------
    bounds : {"paper", "tight"}
        Appendix A bounds for Propositions 1-2 (SPEC erratum 4).
    soundness : {"pwa", "nonlinear"}
        Guarantee level of every verdict (SPEC section 1).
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
        Combine predictions of every explored reference (SPEC) or the paper's latest one.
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
    bounce_limit : int
        After the state has entered a cell and come straight back this many times over one
        edge, the search avoids that edge (SPEC erratum 11: an edge of the model that the true
        system cannot follow; without this the mission chatters until its budget is spent).
    lp_backend : str
        LP backend of the reach layer (``"enumeration"``: batched; ``"clarabel"``: one solver
        call per LP, the naive baseline of ``benchmarks/bench_mission.py``).
    settle_time : float
        On entering an unexplored cell, steer toward its centre for this long with the
        model of the cell the state came from, before identifying (0 disables).
    predict_radius : float or None
        After each identification, predict (Prop. 1-2) the uncertain edges of unexplored
        cells whose centres lie within this distance of the new reference (``None``: all).
        The bounds grow with the distance ``d``, so far cells are rarely decided; this keeps
        each update proportional to a neighbourhood, not to the whole partition.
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

    @classmethod
    def from_problem(cls, problem: Problem, **overrides: Any) -> PlannerConfig:
        """The mission settings of a problem file, with explicit overrides."""
        kw: dict[str, Any] = {}
        M = problem.mission
        if M is not None:
            kw.update(gamma=M.gamma, sysid_samples=M.sysid_samples, seed=M.seed, bounds=M.bounds, soundness=M.soundness)
            if M.sysid_dt is not None:
                kw["sysid_dt"] = M.sysid_dt
            if M.sysid_u_scale is not None:
                kw["sysid_u_scale"] = M.sysid_u_scale
            if M.max_iterations is not None:
                kw["max_iterations"] = M.max_iterations
        kw.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**kw)


@dataclass(frozen=True, eq=False)
class MissionResult:
    """What :func:`run_mission` returns: the status, the log and the final graph."""

    status: str
    log: MissionLog
    graph: PredictiveGraph

    def __repr__(self) -> str:
        return f"MissionResult(status={self.status!r}, cells={len(self.log.cells)}, identifications={len(self.log.identifications)})"


Progress = Callable[[str], None]


def _edge_info(v: Any, iteration: int, *, bounds: str | None = None) -> EdgeInfo:
    """The graph's record of a reach verdict (with ``T0`` for CERTAIN edges, eq. (time bound))."""
    t0 = None
    if v.edge_class is EdgeClass.CERTAIN:
        t0 = time_bound(v)
    return EdgeInfo(
        edge_class=v.edge_class,
        provenance=v.reason,
        reference=v.reference,
        bounds=bounds,
        margin=float(v.margin),
        certificate=v.certificate,
        t0=t0,
        iteration=iteration,
    )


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
) -> MissionResult:
    """Run Algorithm 1 on ``env`` for ``problem``; returns the result with its log.

    Parameters
    ----------
    problem : Problem
        Partition, ``P_u``, constants and mission (start ``x_0``, target ``x*``).
    env : Environment
        The world; the planner sees only its states, velocities and time.
    config : PlannerConfig, optional
        Defaults to :meth:`PlannerConfig.from_problem`.
    env_name : str
        Recorded in the log.
    true_system : ControlAffineSystem, optional
        When given (the ODE world), the ground-truth edge set and the identification error
        against the true linearization are recorded in the log -- never used to plan.
    progress : callable, optional
        Called with one line of text per iteration.
    start, target : array_like, optional
        Override the problem's mission points.
    ground_truth_edges : list of (s, t), optional
        A ground-truth edge set to record in the log (for worlds without analytic ``f, g``,
        e.g. :func:`prts_verify.planning.worlds.identified_ground_truth`).

    Raises
    ------
    DimensionError
        The world's dimensions do not match the problem.
    OutsideDomainError
        A start or target outside the state box.
    """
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
    L_df = problem.L_df if cfg.L_df is None else cfg.L_df
    L_g = problem.L_g if cfg.L_g is None else cfg.L_g
    max_it = cfg.max_iterations or 2 * len(part.cells)
    say = progress or (lambda _msg: None)
    wall0 = time.perf_counter()

    log = MissionLog(
        problem_name=problem.name,
        problem_toml=_problem_text(problem),
        env=env_name,
        config=asdict(cfg) | {"L_df": L_df, "L_g": L_g},
        start=x0.tolist(),
        target=xstar.tolist(),
    )
    P_u = ControlSet.from_polytope(problem.P_u)
    if true_system is not None and cfg.ground_truth:
        gt = ground_truth(part, true_system, P_u, name=problem.name)
        log.ground_truth = [[cell_key(s), cell_key(t)] for s, t in gt.existing]
    elif ground_truth_edges is not None:
        log.ground_truth = [[cell_key(s), cell_key(t)] for s, t in ground_truth_edges]

    centers = {c: part.center_float(c) for c in part.cells}
    graph = PredictiveGraph(
        part.candidate_edges(),
        centers,
        cell_width=_cell_width(part),
        certain_weight=cfg.certain_weight,
        gamma=cfg.gamma,
        combine=cfg.combine,
    )
    models: dict[Any, AffineModel] = {}
    own_verdicts: dict[Any, dict] = {}
    ts, xs, us = [np.array([0.0])], [x0[None, :]], [np.zeros((1, problem.m))]

    env.reset(x0, seed=cfg.seed)
    current = start_cell
    prev_cell = None
    just_entered = False
    # Bounces: the state entered b from a and came straight back to a. An edge that bounces
    # `bounce_limit` times is avoided in the search (its class is untouched): it exists for
    # the model, but the state cannot stay in b (e.g. a drift the true system cannot resist).
    bounces: dict[tuple[Any, Any], int] = {}
    avoided: set[tuple[Any, Any]] = set()

    def drift_into(cell: Any, why: str) -> None:
        """Record an unintended move of the state (not a planned segment) into ``cell``."""
        nonlocal prev_cell, current, just_entered
        log.unintended_transitions += 1
        log.notes.append(why)
        prev_cell, current = current, cell
        log.cells.append(current)
        note_move(prev_cell, current)
        just_entered = True

    def note_move(a: Any, b: Any) -> None:
        cells = log.cells
        if len(cells) >= 3 and cells[-3] == b and cells[-2] == a:
            key = (b, a)
            bounces[key] = bounces.get(key, 0) + 1
            if bounces[key] >= cfg.bounce_limit and key not in avoided:
                avoided.add(key)
                log.notes.append(f"edge {key[0]} -> {key[1]} bounced back {bounces[key]} times: avoided from now on")

    log.cells.append(current)
    failures = 0
    status = "budget_exhausted"
    ident_count = 0

    def identify_here(cell: Any) -> None:
        nonlocal ident_count
        P = part.cell(cell)
        center = part.center_float(cell)
        t_id = time.perf_counter()
        ident = identify(
            env,
            center=center,
            samples=cfg.sysid_samples,
            dt=cfg.sysid_dt,
            u_scale=cfg.sysid_u_scale,
            seed=cfg.seed + 7919 * ident_count,
            cell=(np.asarray(P.A_float), np.asarray(P.b_float)),
            u_bounds=_box_bounds(problem),
            ridge=cfg.sysid_ridge,
            prior=models.get(prev_cell),
            hold=cfg.sysid_hold,
        )
        ident_count += 1
        models[cell] = ident.model
        err = None
        if true_system is not None:
            lin = true_system.linearize(center)
            err = {
                "A": float(np.linalg.norm(ident.model.A - lin.A, 2)),
                "B": float(np.linalg.norm(ident.model.B - lin.B, 2)),
                "c_local": float(np.linalg.norm(ident.model.velocity(center, np.zeros(problem.m)) - lin.velocity(center, np.zeros(problem.m)))),
            }
        log.identifications.append(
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
        _record_world(env, ts, xs, us)
        graph.mark_explored(cell)
        own_edges = [(cell, t) for t in part.neighbors(cell).values()]
        own = classify_edges(
            part, {cell: ident.model}, P_u, soundness=cfg.soundness, L_df=L_df, L_g=L_g, edges=own_edges,
            backend=cfg.lp_backend,
        )
        own_verdicts[cell] = own
        graph.update_own(cell, {t: _edge_info(v, len(graph.explored)) for (_s, t), v in own.items()})
        # Predict only what can still change: unexplored sources near the new reference that
        # still have an uncertain edge (Prop. 1-2 weaken with the distance d to the reference).
        c_r = centers[cell]
        sources = list(
            dict.fromkeys(
                s
                for (s, t) in graph.candidate_edges
                if s not in models
                and graph.edge_class(s, t) is EdgeClass.UNCERTAIN
                and (cfg.predict_radius is None or np.linalg.norm(centers[s] - c_r) <= cfg.predict_radius)
            )
        )
        if sources:
            pred = predict_edges(
                part,
                [(cell, s) for s in sources],
                {cell: ident.model},
                P_u,
                L_df=L_df,
                L_g=L_g,
                bounds=cfg.bounds,
                soundness=cfg.soundness,
                backend=cfg.lp_backend,
            )
            by_source: dict[Any, dict[Any, EdgeInfo]] = {}
            for (_r, s, t), v in pred.items():
                by_source.setdefault(s, {})[t] = _edge_info(v, len(graph.explored), bounds=cfg.bounds)
            for s, vs in by_source.items():
                graph.update_predicted(s, cell, vs)

    try:
        for it in range(max_it):
            if current == target_cell:
                status = "reached"
                break
            if float(ts[-1][-1]) > cfg.sim_time_budget:
                status = "budget_exhausted"
                break
            t_it = time.perf_counter()
            P = part.cell(current)
            region = (np.asarray(P.A_float), np.asarray(P.b_float))
            settle_model = models.get(current, models.get(prev_cell))
            if just_entered and settle_model is not None and cfg.settle_time > 0:
                # The state entered on a facet. Leaving from there at once is possible (the drift
                # may carry it straight back out during identification, and a certified law only
                # keeps n^T xdot <= 0 on the facet, which the true system may violate by a hair,
                # bouncing the state between two cells at zero time): steer it inward first, with
                # the cell's own model, or the neighbour's it came from.
                law = approach_law(settle_model, problem.P_u, centers[current], gain=cfg.final_gain)
                roll = env.run_feedback(law, t_max=cfg.settle_time, region=region)
                _append_rollout(roll, ts, xs, us)
                just_entered = False
                if roll.reason in ("left_domain", "diverged", "fell"):
                    status = roll.reason
                    break
                if roll.exited:
                    moved = _entered_cell(part, current, roll)
                    drift_into(moved, f"iteration {it}: settling in {current} left it into {moved}")
                    continue
            just_entered = False
            if current not in models:
                try:
                    identify_here(current)
                except IdentificationError as e:
                    log.notes.append(f"iteration {it}: identification in {current} failed: {e}")
                    status = "stuck"
                    break
                if not bool(part.domain.contains_float(env.state)):
                    status = "left_domain"
                    log.notes.append(f"iteration {it}: the drift carried the state out of the state box during identification in {current}")
                    break
                if not bool(P.contains_float(env.state)):
                    # Identification let the state drift out; carry on from where it is (the
                    # model of `current` stays valid for `current`).
                    moved = _locate_state(part, env.state)
                    drift_into(moved, f"iteration {it}: identification in {current} drifted into {moved}")
                    continue
            t_upd = time.perf_counter()
            path = graph.shortest_path(current, target_cell, avoid=avoided)
            t_search = time.perf_counter()
            if path is None or len(path) < 2:
                status = "no_path"
                log.iterations.append(_it_record(it, current, None, None, None, None, False, 0.0, "no_path", graph, t_it, t_upd, t_search))
                say(f"[{it:3d}] cell {current}: no path to the target in the current graph")
                break
            nxt = path[1]
            verdict = graph.edge_info(current, nxt)
            own_v = own_verdicts[current][(current, nxt)]
            if own_v.edge_class is EdgeClass.CERTAIN:
                # Centre the certified vertex controls away from the side facets (erratum 11).
                own_v = balanced_verdict(own_v) if cfg.balanced_controls else own_v
                law = synthesize_feedback(own_v.certificate)
                t0 = time_bound(own_v, x0=env.state)
                certified = True
            else:
                # No certificate in this cell (a numerical tie the exact check could not settle):
                # steer toward the neighbour's centre with the cell's model, flagged as uncertified.
                law = approach_law(models[current], problem.P_u, part.center_float(nxt), gain=cfg.final_gain)
                t0 = math.inf
                certified = False
            budget = float(np.clip(cfg.segment_factor * (t0 if np.isfinite(t0) else cfg.segment_cap), cfg.segment_floor, cfg.segment_cap))
            roll = env.run_feedback(law, t_max=budget, region=region)
            _append_rollout(roll, ts, xs, us)
            entered = None
            if roll.reason in ("left_domain", "diverged", "fell"):
                status = roll.reason
            elif roll.exited:
                failures = 0
                entered = _entered_cell(part, current, roll)
                if entered != nxt:
                    log.unintended_transitions += 1
            else:
                failures += 1
                # The model was not good enough where the state now is: learn again from here.
                if failures < cfg.stuck_limit:
                    models.pop(current, None)
            log.iterations.append(
                _it_record(it, current, path, nxt, entered, verdict.edge_class.name, certified, roll.duration, roll.reason, graph, t_it, t_upd, t_search)
            )
            say(
                f"[{it:3d}] cell {current} -> {nxt} ({verdict.edge_class.name.lower()}{'' if certified else ', uncertified law'}): "
                f"{roll.reason} after {roll.duration:.2f} s" + (f", entered {entered}" if entered is not None else "")
                + f" | graph {graph.counts()}"
            )
            if status in ("left_domain", "diverged", "fell"):
                break
            if failures >= cfg.stuck_limit:
                status = "stuck"
                break
            if entered is not None:
                prev_cell, current = current, entered
                log.cells.append(current)
                note_move(prev_cell, current)
                just_entered = True
        else:
            status = "reached" if current == target_cell else "budget_exhausted"
    except SimulationDivergedError as e:
        status = "diverged"
        log.notes.append(f"simulation diverged: {e}")

    if status == "reached" and cfg.final_approach:
        try:
            if current not in models:
                identify_here(current)
            law = approach_law(models[current], problem.P_u, xstar, gain=cfg.final_gain)
            dom = part.domain
            roll = env.run_feedback(law, t_max=cfg.final_time, region=(np.asarray(dom.A_float), np.asarray(dom.b_float)))
            _append_rollout(roll, ts, xs, us)
        except (IdentificationError, SimulationDivergedError) as e:
            log.notes.append(f"final approach failed: {e}")
    final = np.asarray(env.state, dtype=float)
    log.status = status
    log.final_state = final.tolist()
    log.final_distance = float(np.linalg.norm(final - xstar))
    log.flips = [_jsonable(f) for f in graph.flips]
    log.conflicts = [_jsonable(c) for c in graph.conflicts]
    log.t = np.concatenate(ts)
    log.x = np.concatenate(xs)
    log.u = np.concatenate(us)
    log.sim_time = float(log.t[-1])
    log.wall_time = time.perf_counter() - wall0
    return MissionResult(status, log, graph)


# ------------------------------------------------------------------------------- helpers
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


def _it_record(it, cell, path, nxt, entered, edge_class, certified, seg, reason, graph, t_it, t_upd, t_search) -> IterationRecord:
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
    )


def _jsonable(rec: Any) -> dict[str, Any]:
    """A Flip or Conflict of the graph as plain JSON (edge classes by name, no certificates)."""
    out: dict[str, Any] = {"edge": [cell_key(c) for c in rec.edge], "iteration": rec.iteration}
    for name in ("old", "new", "certain", "absent"):
        info = getattr(rec, name, None)
        if info is not None:
            out[name] = {"class": info.edge_class.name, "provenance": info.provenance, "margin": info.margin}
    return out
