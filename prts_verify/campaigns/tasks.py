"""One mission of a sweep as a task: a frozen description, and the function that runs it.

A task depends only on its own arguments (the problem's source, the pair, the seed and the
axes), so the table is the same for any executor (in-process, a process pool or Dask); it
writes its row (and its mission folder) under the sweep's output directory.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["MissionTask", "run_mission_task"]


def _row_name(pair_index: int, seed: int, planner: str, bounds: str, soundness: str) -> str:
    return f"pair{pair_index:03d}_seed{seed}_{planner}_{bounds}_{soundness}"


@dataclass(frozen=True)
class MissionTask:
    """One mission of a sweep: which pair, under which seed and axes, written where."""

    source: str
    pair_index: int
    pair: dict[str, Any]
    seed: int
    bounds: str
    soundness: str
    out_dir: str | None
    planner: str = "cautious"
    env_name: str = "ode"
    formula: str | None = None

    @property
    def row_name(self) -> str:
        """The name of its row file in ``out_dir/rows`` (and of its mission folder)."""
        return _row_name(self.pair_index, self.seed, self.planner, self.bounds, self.soundness)


def _run_task(task: MissionTask) -> dict[str, Any]:
    return run_mission_task(task.source, task.pair_index, task.pair, task.seed, task.bounds, task.soundness,
                            task.out_dir, task.planner, task.env_name, task.formula)


def run_mission_task(source: str, pair_index: int, pair: dict[str, Any], seed: int, bounds: str, soundness: str,
                     out_dir: str | None, planner: str = "cautious", env_name: str = "ode",
                     formula: str | None = None) -> dict[str, Any]:
    """One mission (picklable task); returns its table row (also written to ``out_dir/rows/``).

    Under a specification (the problem's, or ``formula`` over its labels: :func:`sweep_specification`)
    the goal is a :class:`~prts_verify.specs.SpecGoal` whose ``target`` is the pair's target cell.

    Parameters
    ----------
    source : str
        A problem file path or a shipped problem name.
    pair_index : int
        Index of the pair in the sweep (names the row file).
    seed : int
        Planner seed.
    bounds, soundness : str
        The setting of this mission (``"paper"``/``"tight"``, ``"pwa"``/``"nonlinear"``).
    planner : str
        Planner name (``"cautious"`` by default).
    env_name : str
        World of the mission (``"ode"`` or ``"mujoco"``).
    """
    from prts_verify.campaigns.pairs import sweep_specification
    from prts_verify.planning.prepare import prepare_mission
    from prts_verify.problems import load_problem

    problem = load_problem(source)  # a file path, or a shipped problem's name
    spec = sweep_specification(problem, formula)
    goal = None
    if spec is not None:
        from prts_verify.specs import SpecGoal

        goal = SpecGoal(spec.retarget(problem.partition.locate(pair["target"])), problem.partition.cells)
    # the same composition as `prts-verify mission`; the sweep's axes are the settings stated
    prepared = prepare_mission(problem, env_name, seed=int(seed),
                               settings={"bounds": bounds, "soundness": soundness, "planner": planner})
    setup = prepared.setup
    t0 = time.perf_counter()
    res = prepared.mission(start=pair["start"], target=pair["target"], goal=goal).run()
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
        "certified_failures": int(log.certified_failures),
        "sink_entries": log.sink_entries, "ending": log.ending.get("reason", ""),
        "formula": spec.formula if spec is not None else None, "violated": res.status == "violated",
        "safety_violations": int(log.safety_violations),
        "moves": {k: kinds.count(k) for k in sorted(set(kinds))},
        "final_distance": log.final_distance, "sim_time": float(log.sim_time), "wall_time": wall, "log": path,
    }
    if out_dir is not None:
        rows_dir = Path(out_dir) / "rows"
        rows_dir.mkdir(parents=True, exist_ok=True)
        (rows_dir / f"{name}.json").write_text(json.dumps(row) + "\n", encoding="utf-8")
    return row
