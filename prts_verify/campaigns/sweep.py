"""Mission sweeps: Algorithm 1 on many (start, target) pairs, seeds and bound settings.

Pairs are drawn so that the target is reachable in the ground-truth graph (the CERTAIN edges
under the true centre linearizations, :func:`prts_verify.reach.ground_truth`, checked with
``networkx.has_path``): a mission that fails there fails because of the method, not because
no certified path exists. Start and target states are random points in the inner half of
their cells. Every mission runs on a fresh ODE world of the problem's true system.

Each (pair, seed, bounds) is one task for the executor (in-process or Dask); tasks depend
only on their own arguments, so the table is the same for any executor.
"""

from __future__ import annotations

import enum
import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from prts_verify.errors import DimensionError

__all__ = ["DETOUR_EXTRA", "PairsKind", "SweepResult", "choose_pairs", "reachable_pairs", "run_sweep"]


def _problem(source: str) -> Any:
    from prts_verify.problems import builtin_problem, load_problem

    if Path(source).suffix == ".toml" or Path(source).exists():
        return load_problem(source)
    return builtin_problem(source)


class PairsKind(enum.Enum):
    """Which (start, target) pairs a sweep draws: any reachable pair, or detour pairs only (SPEC section 4)."""

    RANDOM = "random"
    DETOUR = "detour"


DETOUR_EXTRA = 4
"""A detour pair's shortest ground-truth path has at least Manhattan distance + this many moves."""


def _manhattan(s: Any, t: Any) -> int:
    if isinstance(s, tuple) and isinstance(t, tuple):
        return int(sum(abs(a - b) for a, b in zip(s, t)))
    return 1


def reachable_pairs(problem: Any, edges: list, *, kind: str | PairsKind = "random") -> list[tuple[Any, Any, int]]:
    """Every (start cell, target cell, ground-truth hops) with the target reachable, in cell order.

    ``kind="detour"`` keeps the detour pairs: hops >= Manhattan distance + :data:`DETOUR_EXTRA`.
    """
    import networkx as nx

    k = kind if isinstance(kind, PairsKind) else PairsKind(kind)
    G = nx.DiGraph()
    G.add_nodes_from(problem.partition.cells)
    G.add_edges_from(edges)
    out = []
    for s in problem.partition.cells:
        for t, h in sorted(nx.single_source_shortest_path_length(G, s).items(), key=lambda kv: problem.partition.cells.index(kv[0])):
            if t == s:
                continue
            if k is PairsKind.DETOUR and h < _manhattan(s, t) + DETOUR_EXTRA:
                continue
            out.append((s, t, int(h)))
    return out


def choose_pairs(problem: Any, k: int, seed: int = 0, *, edges: list | None = None,
                 kind: str | PairsKind = "random") -> list[dict[str, Any]]:
    """``k`` distinct (start, target) pairs whose target cell is reachable in the ground truth.

    Returns a list of ``{"start": x0, "target": x*, "start_cell", "target_cell", "hops",
    "manhattan", "detour"}`` (``hops``: the ground-truth shortest path length in cells;
    ``detour``: a detour pair of SPEC section 4).

    Raises
    ------
    DimensionError
        More pairs asked than exist (the message says how many do).
    """
    from prts_verify.reach import ControlSet, ground_truth

    pk = kind if isinstance(kind, PairsKind) else PairsKind(kind)
    part = problem.partition
    if edges is None:
        edges = ground_truth(part, problem.system(), ControlSet.from_polytope(problem.P_u)).existing
    pool = reachable_pairs(problem, edges, kind=pk)
    if k > len(pool):
        raise DimensionError(
            f"{k} pairs asked, but the ground truth of {problem.name!r} has only {len(pool)} "
            f"{'detour' if pk is PairsKind.DETOUR else 'reachable'} (start, target) cell pairs"
        )
    hops = {(s, t): h for s, t, h in pool}
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x5EE9]))
    cells = list(part.cells)
    seen: set = set()
    out: list[dict[str, Any]] = []

    def point(c: Any) -> list[float]:
        V = part.cell(c).vertices_float
        lo, hi = V.min(axis=0), V.max(axis=0)
        return (lo + (hi - lo) * rng.uniform(0.25, 0.75, len(lo))).tolist()

    def add(s: Any, t: Any) -> None:
        seen.add((s, t))
        out.append({"start": point(s), "target": point(t), "start_cell": list(s), "target_cell": list(t),
                    "hops": hops[(s, t)], "manhattan": _manhattan(s, t),
                    "detour": hops[(s, t)] >= _manhattan(s, t) + DETOUR_EXTRA})

    # Random pairs are drawn cell by cell as before (the same pairs as earlier sweeps); detour
    # pairs, and random ones when the draws run dry, come from the pool in a seeded order.
    if pk is PairsKind.RANDOM:
        for _ in range(200 * max(1, k)):
            if len(out) >= k:
                break
            s = cells[int(rng.integers(len(cells)))]
            t = cells[int(rng.integers(len(cells)))]
            if s == t or (s, t) in seen or (s, t) not in hops:
                continue
            add(s, t)
    for idx in rng.permutation(len(pool)):
        if len(out) >= k:
            break
        s, t, _h = pool[int(idx)]
        if (s, t) not in seen:
            add(s, t)
    return out


def _row_name(pair_index: int, seed: int, planner: str, bounds: str, soundness: str) -> str:
    return f"pair{pair_index:03d}_seed{seed}_{planner}_{bounds}_{soundness}"


def run_mission_task(source: str, pair_index: int, pair: dict[str, Any], seed: int, bounds: str, soundness: str,
                     out_dir: str | None, planner: str = "recoverable", env_name: str = "ode") -> dict[str, Any]:
    """One mission (picklable task); returns its table row (also written to ``out_dir/rows/``)."""
    from prts_verify.planning import PlannerConfig, run_mission
    from prts_verify.planning.worlds import make_world

    problem = _problem(source)
    setup = make_world(problem, env_name, seed=int(seed))
    overrides: dict[str, Any] = {"bounds": bounds, "soundness": soundness, "seed": int(seed), "planner": planner,
                                 "sysid_dt": setup.sysid_dt}
    gt_edges = None
    if setup.name != "ode":
        overrides = {**setup.planner_overrides, **overrides}  # the world's overrides; the sweep's settings win
        gt_edges = setup.ground_truth(problem, seed=int(seed))
    cfg = PlannerConfig.from_problem(problem, **overrides)
    t0 = time.perf_counter()
    res = run_mission(problem, setup.env, cfg, env_name=setup.name, true_system=setup.true_system,
                      ground_truth_edges=gt_edges, start=pair["start"], target=pair["target"])
    wall = time.perf_counter() - t0
    log = res.log
    log.wall_time = wall
    name = _row_name(pair_index, seed, planner, bounds, soundness)
    path = None
    if out_dir is not None:
        path = str(log.save(Path(out_dir) / "missions" / name))
    explored = {json.dumps(r.to_json()["cell"]) for r in log.identifications}
    kinds = [it.move_kind for it in log.iterations if it.move_kind]
    row = {
        "pair": pair_index, "seed": int(seed), "planner": planner, "bounds": bounds, "soundness": soundness,
        "env": setup.name, "status": str(res.status), "success": res.status == "reached",
        "start_cell": pair["start_cell"], "target_cell": pair["target_cell"], "hops": pair["hops"],
        "detour": bool(pair.get("detour", False)), "cells_visited": len(log.cells), "cells_explored": len(explored),
        "identifications": len(log.identifications), "unintended_transitions": int(log.unintended_transitions),
        "sink_entries": log.sink_entries, "ending": log.ending.get("reason", ""),
        "moves": {k: kinds.count(k) for k in sorted(set(kinds))},
        "final_distance": log.final_distance, "sim_time": float(log.sim_time), "wall_time": wall, "log": path,
    }
    if out_dir is not None:
        rows_dir = Path(out_dir) / "rows"
        rows_dir.mkdir(parents=True, exist_ok=True)
        (rows_dir / f"{name}.json").write_text(json.dumps(row) + "\n", encoding="utf-8")
    return row


_NUMERIC = ("cells_explored", "cells_visited", "identifications", "unintended_transitions", "sim_time", "wall_time")


@dataclass(frozen=True, eq=False)
class SweepResult:
    """The rows of a sweep (one per mission) with per-setting summaries."""

    problem: str
    pairs: list[dict[str, Any]]
    rows: list[dict[str, Any]]
    seeds: list[int]
    wall_time: float
    settings: dict[str, Any] = field(default_factory=dict)

    def summary(self) -> list[dict[str, Any]]:
        """Per (planner, bounds, soundness): runs, success rate (all and detour pairs), sink entries, means.

        ``sink_entry_rate`` is the fraction of missions with at least one sink entry (SPEC
        section 4); ``sink_entries`` their total.
        """
        groups: dict[tuple[str, str, str], list[dict[str, Any]]] = {}
        for r in self.rows:
            groups.setdefault((r.get("planner", "paper"), r["bounds"], r["soundness"]), []).append(r)
        out = []
        for (pl, b, s), rows in sorted(groups.items()):
            det = [r for r in rows if r.get("detour")]
            sinks = [r.get("sink_entries") for r in rows if r.get("sink_entries") is not None]
            d: dict[str, Any] = {"planner": pl, "bounds": b, "soundness": s, "runs": len(rows),
                                 "success_rate": sum(r["success"] for r in rows) / len(rows),
                                 "detour_runs": len(det),
                                 "detour_success_rate": (sum(r["success"] for r in det) / len(det)) if det else None,
                                 "sink_entries": int(sum(sinks)) if sinks else None,
                                 "sink_entry_rate": (sum(x > 0 for x in sinks) / len(sinks)) if sinks else None,
                                 "statuses": {st: sum(r["status"] == st for r in rows)
                                              for st in sorted({r["status"] for r in rows})}}
            for k in _NUMERIC:
                d[f"mean_{k}"] = float(np.mean([r[k] for r in rows]))
            ok = [r for r in rows if r["success"]]
            d["mean_cells_explored_success"] = float(np.mean([r["cells_explored"] for r in ok])) if ok else None
            out.append(d)
        return out

    def table(self) -> str:
        """The summary as a fixed-width text table."""
        head = (f"{'planner':11s} {'bounds':6s} {'sound':9s} {'runs':>4s} {'success':>8s} {'detour':>8s} {'sinks':>6s} "
                f"{'explored':>9s} {'visited':>8s} {'unint.':>7s} {'sim s':>7s} {'wall s':>7s}")
        lines = [head, "-" * len(head)]
        for d in self.summary():
            det = "-" if d["detour_success_rate"] is None else f"{d['detour_success_rate']:.0%}"
            sink = "-" if d["sink_entry_rate"] is None else f"{d['sink_entry_rate']:.0%}"
            lines.append(f"{d['planner']:11s} {d['bounds']:6s} {d['soundness']:9s} {d['runs']:4d} {d['success_rate']:8.0%} "
                         f"{det:>8s} {sink:>6s} {d['mean_cells_explored']:9.1f} {d['mean_cells_visited']:8.1f} "
                         f"{d['mean_unintended_transitions']:7.2f} {d['mean_sim_time']:7.1f} {d['mean_wall_time']:7.1f}")
        lines.append("success: ground-truth-reachable pairs reached; detour: the same on detour pairs; "
                     "sinks: missions with a sink entry")
        return "\n".join(lines)

    def deterministic_json(self) -> dict[str, Any]:
        drop = {"wall_time", "log"}
        return {"problem": self.problem, "pairs": self.pairs, "seeds": self.seeds,
                "rows": [{k: v for k, v in r.items() if k not in drop} for r in self.rows]}

    def to_json(self) -> dict[str, Any]:
        return {"problem": self.problem, "pairs": self.pairs, "seeds": self.seeds, "settings": self.settings,
                "summary": self.summary(), "rows": self.rows, "wall_time": self.wall_time}


def run_sweep(
    source: str = "paper",
    *,
    pairs: int = 20,
    seeds: int = 1,
    seed: int = 0,
    bounds: tuple[str, ...] | list[str] | str = ("paper", "tight"),
    soundness: tuple[str, ...] | list[str] | str = ("pwa",),
    planners: tuple[str, ...] | list[str] | str = ("recoverable",),
    pairs_kind: str = "random",
    env: str = "ode",
    resume: bool = False,
    workers: int | None = None,
    scheduler: str | None = None,
    out: str | Path | None = None,
    progress: bool | None = None,
    executor: Any = None,
) -> SweepResult:
    """Run missions for ``pairs`` reachable (start, target) pairs x ``seeds`` seeds x settings.

    Parameters
    ----------
    source : str
        A problem file path or a shipped problem name.
    pairs, seeds : int
        Number of pairs (:func:`choose_pairs`) and of planner seeds ``seed .. seed+seeds-1``.
    bounds, soundness, planners : str or tuple
        Settings swept (every combination); planners: ``"recoverable"`` (default), ``"paper"``.
    pairs_kind : {"random", "detour"}
        Any ground-truth-reachable pair, or detour pairs only (SPEC section 4).
    env : {"ode", "mujoco"}
        The world of every mission (:func:`prts_verify.planning.worlds.make_world`); in MuJoCo
        the ground truth is identified at every cell centre, once per mission.
    resume : bool
        Reuse the rows already written to ``out/rows/`` (an interrupted sweep continues).
    workers, scheduler, executor : see :func:`prts_verify.campaigns.run_soundness_campaign`.
    out : path, optional
        Directory: ``sweep.json``, ``rows/*.json`` and ``missions/*/mission.json`` are written there.

    Returns
    -------
    SweepResult
        ``table()`` prints the summary; :func:`prts_verify.viz.sweep.plot_sweep` draws it.

    Raises
    ------
    DimensionError
        More pairs asked than the ground truth has; ``resume`` without ``out``.
    """
    from tqdm import tqdm

    from prts_verify.campaigns.distributed import make_executor

    def tup(x: Any) -> tuple:
        return (x,) if isinstance(x, str) else tuple(x)

    if resume and out is None:
        raise DimensionError("resume: needs the output directory of the interrupted sweep (out=...)")
    t0 = time.perf_counter()
    problem = _problem(source)
    chosen = choose_pairs(problem, pairs, seed, kind=pairs_kind)
    seed_list = [seed + i for i in range(int(seeds))]
    out_dir = str(out) if out is not None else None
    tasks = [(source, i, p, sd, b, s, out_dir, pl, env) for i, p in enumerate(chosen) for sd in seed_list
             for pl in tup(planners) for b in tup(bounds) for s in tup(soundness)]
    rows = []
    if resume:
        todo = []
        for t in tasks:
            f = Path(out_dir) / "rows" / f"{_row_name(t[1], t[3], t[7], t[4], t[5])}.json"
            if f.is_file():
                rows.append(json.loads(f.read_text(encoding="utf-8")))
            else:
                todo.append(t)
        tasks = todo
    show = sys.stderr.isatty() if progress is None else progress
    own = executor is None
    ex = executor if executor is not None else make_executor(workers, scheduler)
    try:
        with tqdm(total=len(tasks), disable=not show, unit="mission", desc="sweep") as bar:
            for row in ex.imap_unordered(run_mission_task, tasks):
                rows.append(row)
                bar.update(1)
    finally:
        if own:
            ex.close()
    rows.sort(key=lambda r: (r.get("planner", ""), r["bounds"], r["soundness"], r["pair"], r["seed"]))
    res = SweepResult(problem.name, chosen, rows, seed_list, time.perf_counter() - t0,
                      {"source": source, "pairs": pairs, "seeds": seeds, "seed": seed, "bounds": list(tup(bounds)),
                       "soundness": list(tup(soundness)), "planners": list(tup(planners)), "pairs_kind": pairs_kind,
                       "env": env})
    if out is not None:
        Path(out).mkdir(parents=True, exist_ok=True)
        (Path(out) / "sweep.json").write_text(json.dumps(res.to_json(), indent=1) + "\n", encoding="utf-8")
    return res
