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

import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from prts_verify.errors import DimensionError

__all__ = ["SweepResult", "choose_pairs", "run_sweep"]


def _problem(source: str) -> Any:
    from prts_verify.problems import builtin_problem, load_problem

    if Path(source).suffix == ".toml" or Path(source).exists():
        return load_problem(source)
    return builtin_problem(source)


def choose_pairs(problem: Any, k: int, seed: int = 0, *, edges: list | None = None) -> list[dict[str, Any]]:
    """``k`` distinct (start, target) pairs whose target cell is reachable in the ground truth.

    Returns a list of ``{"start": x0, "target": x*, "start_cell", "target_cell", "hops"}``
    (``hops``: the ground-truth shortest path length in cells).
    """
    import networkx as nx

    from prts_verify.reach import ControlSet, ground_truth

    part = problem.partition
    if edges is None:
        edges = ground_truth(part, problem.system(), ControlSet.from_polytope(problem.P_u)).existing
    G = nx.DiGraph()
    G.add_nodes_from(part.cells)
    G.add_edges_from(edges)
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x5EE9]))
    cells = list(part.cells)
    seen: set = set()
    out: list[dict[str, Any]] = []
    for _ in range(200 * max(1, k)):
        if len(out) >= k:
            break
        s = cells[int(rng.integers(len(cells)))]
        t = cells[int(rng.integers(len(cells)))]
        if s == t or (s, t) in seen or not nx.has_path(G, s, t):
            continue
        seen.add((s, t))

        def point(c: Any) -> list[float]:
            V = part.cell(c).vertices_float
            lo, hi = V.min(axis=0), V.max(axis=0)
            return (lo + (hi - lo) * rng.uniform(0.25, 0.75, len(lo))).tolist()

        out.append({"start": point(s), "target": point(t), "start_cell": list(s), "target_cell": list(t),
                    "hops": int(nx.shortest_path_length(G, s, t))})
    if len(out) < k:
        raise DimensionError(f"only {len(out)} of {k} reachable (start, target) pairs found in the ground truth")
    return out


def run_mission_task(source: str, pair_index: int, pair: dict[str, Any], seed: int, bounds: str, soundness: str,
                     out_dir: str | None) -> dict[str, Any]:
    """One mission (picklable task); returns its table row."""
    from prts_verify.envs.ode_world import ODEWorld
    from prts_verify.planning import PlannerConfig, run_mission

    problem = _problem(source)
    system = problem.system()
    part = problem.partition
    env = ODEWorld(system, domain=([float(x) for x in part.lower], [float(x) for x in part.upper]))
    cfg = PlannerConfig.from_problem(problem, bounds=bounds, soundness=soundness, seed=int(seed))
    t0 = time.perf_counter()
    res = run_mission(problem, env, cfg, true_system=system, start=pair["start"], target=pair["target"])
    wall = time.perf_counter() - t0
    log = res.log
    log.wall_time = wall
    path = None
    if out_dir is not None:
        path = str(log.save(Path(out_dir) / "missions" / f"pair{pair_index:03d}_seed{seed}_{bounds}_{soundness}"))
    explored = {json.dumps(r.to_json()["cell"]) for r in log.identifications}
    return {
        "pair": pair_index, "seed": int(seed), "bounds": bounds, "soundness": soundness, "status": res.status,
        "success": res.status == "reached", "start_cell": pair["start_cell"], "target_cell": pair["target_cell"],
        "hops": pair["hops"], "cells_visited": len(log.cells), "cells_explored": len(explored),
        "identifications": len(log.identifications), "unintended_transitions": int(log.unintended_transitions),
        "final_distance": log.final_distance, "sim_time": float(log.sim_time), "wall_time": wall, "log": path,
    }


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
        """Per (bounds, soundness): runs, success rate, means of the numeric columns."""
        groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
        for r in self.rows:
            groups.setdefault((r["bounds"], r["soundness"]), []).append(r)
        out = []
        for (b, s), rows in sorted(groups.items()):
            d: dict[str, Any] = {"bounds": b, "soundness": s, "runs": len(rows),
                                 "success_rate": sum(r["success"] for r in rows) / len(rows),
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
        head = (f"{'bounds':7s} {'sound':9s} {'runs':>4s} {'success':>8s} {'explored':>9s} {'visited':>8s} "
                f"{'unint.':>7s} {'sim s':>7s} {'wall s':>7s}")
        lines = [head, "-" * len(head)]
        for d in self.summary():
            lines.append(f"{d['bounds']:7s} {d['soundness']:9s} {d['runs']:4d} {d['success_rate']:8.0%} "
                         f"{d['mean_cells_explored']:9.1f} {d['mean_cells_visited']:8.1f} "
                         f"{d['mean_unintended_transitions']:7.2f} {d['mean_sim_time']:7.1f} {d['mean_wall_time']:7.1f}")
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
    workers: int | None = None,
    scheduler: str | None = None,
    out: str | Path | None = None,
    progress: bool | None = None,
    executor: Any = None,
) -> SweepResult:
    """Run Algorithm 1 for ``pairs`` reachable (start, target) pairs x ``seeds`` seeds x settings.

    Parameters
    ----------
    source : str
        A problem file path or a shipped problem name.
    pairs, seeds : int
        Number of pairs (:func:`choose_pairs`) and of planner seeds ``seed .. seed+seeds-1``.
    bounds, soundness : str or tuple
        Settings swept (every combination).
    workers, scheduler, executor : see :func:`prts_verify.campaigns.run_soundness_campaign`.
    out : path, optional
        Directory: ``sweep.json`` and ``missions/*/mission.json`` are written there.

    Returns
    -------
    SweepResult
        ``table()`` prints the summary; :func:`prts_verify.viz.sweep.plot_sweep` draws it.
    """
    from tqdm import tqdm

    from prts_verify.campaigns.distributed import make_executor

    def tup(x: Any) -> tuple:
        return (x,) if isinstance(x, str) else tuple(x)

    t0 = time.perf_counter()
    problem = _problem(source)
    chosen = choose_pairs(problem, pairs, seed)
    seed_list = [seed + i for i in range(int(seeds))]
    out_dir = str(out) if out is not None else None
    tasks = [(source, i, p, sd, b, s, out_dir) for i, p in enumerate(chosen) for sd in seed_list
             for b in tup(bounds) for s in tup(soundness)]
    show = sys.stderr.isatty() if progress is None else progress
    own = executor is None
    ex = executor if executor is not None else make_executor(workers, scheduler)
    rows = []
    try:
        with tqdm(total=len(tasks), disable=not show, unit="mission", desc="sweep") as bar:
            for row in ex.imap_unordered(run_mission_task, tasks):
                rows.append(row)
                bar.update(1)
    finally:
        if own:
            ex.close()
    rows.sort(key=lambda r: (r["bounds"], r["soundness"], r["pair"], r["seed"]))
    res = SweepResult(problem.name, chosen, rows, seed_list, time.perf_counter() - t0,
                      {"source": source, "pairs": pairs, "seeds": seeds, "seed": seed, "bounds": list(tup(bounds)),
                       "soundness": list(tup(soundness))})
    if out is not None:
        Path(out).mkdir(parents=True, exist_ok=True)
        (Path(out) / "sweep.json").write_text(json.dumps(res.to_json(), indent=1) + "\n", encoding="utf-8")
    return res
