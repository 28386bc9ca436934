"""Mission sweeps: Algorithm 1 on many (start, target) pairs, seeds and bound settings.

The pairs come from :mod:`prts_verify.campaigns.pairs` (reachable in the ground truth at the
sweep's soundness level; random, detour, or start cells under a specification), each (pair,
seed, planner, bounds, soundness) is one :class:`~prts_verify.campaigns.tasks.MissionTask`
(:mod:`prts_verify.campaigns.tasks`), and this module runs them (in-process, a process pool or
Dask), resumes an interrupted sweep from its rows (checked against the sweep's stamp) and
builds the table (:class:`SweepResult`). A problem with a ``[specification]`` (or a ``formula``
given to :func:`run_sweep`) runs every mission under that formula
(:class:`prts_verify.specs.SpecGoal`), its label ``target`` read as the cell of the mission's
own ``x*``.
"""

from __future__ import annotations

import enum
import hashlib
import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from prts_verify.campaigns.pairs import (
    choose_pairs,
    sweep_specification,
)
from prts_verify.campaigns.tasks import MissionTask, _run_task
from prts_verify.errors import DimensionError, LogFormatError, OptionError
from prts_verify.planning.log import read_log_json

__all__ = ["SweepResult", "run_sweep"]


def _sweep_stamp(problem: Any, pairs_kind: Any, env: str, spec: Any, seed: int) -> dict:
    """What a sweep's rows depend on besides their names: checked by ``resume``."""
    f = Path(problem.source)  # the file load_problem resolved (a path, or a shipped problem's)
    digest = hashlib.sha256(f.read_bytes()).hexdigest()[:16] if f.is_file() else None
    kind = pairs_kind.value if isinstance(pairs_kind, enum.Enum) else str(pairs_kind)
    return {"problem": problem.name, "problem_sha256": digest, "pairs_kind": kind, "env": str(env),
            "formula": spec.formula if spec is not None else None, "seed": int(seed)}


#: Off a terminal, the sweep prints a progress line at most this often (seconds).
_LINE_EVERY_S = 5.0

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

        ``sink_entry_rate`` is the fraction of missions with at least one sink entry
        (docs/specification.md#sink-entries); ``sink_entries`` their total.
        ``violated_rate``: missions ended ``violated``
        (the trace can no longer satisfy the formula); ``safety_violations``: entries into
        forbidden cells, summed.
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
                                 # rows written before specifications in sweeps carry neither key
                                 "violated_rate": sum(bool(r.get("violated")) for r in rows) / len(rows),
                                 "safety_violations": int(sum(r.get("safety_violations") or 0 for r in rows)),
                                 # certified moves that did not do what their certificate says (rows
                                 # written before the count carry no key)
                                 "certified_failures": int(sum(r.get("certified_failures") or 0 for r in rows)),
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
                f"{'viol.':>6s} {'safety':>6s} {'c.fail':>6s} {'explored':>9s} {'visited':>8s} {'unint.':>7s} {'sim s':>7s} {'wall s':>7s}")
        lines = [head, "-" * len(head)]
        for d in self.summary():
            det = "-" if d["detour_success_rate"] is None else f"{d['detour_success_rate']:.0%}"
            sink = "-" if d["sink_entry_rate"] is None else f"{d['sink_entry_rate']:.0%}"
            lines.append(f"{d['planner']:11s} {d['bounds']:6s} {d['soundness']:9s} {d['runs']:4d} {d['success_rate']:8.0%} "
                         f"{det:>8s} {sink:>6s} {d['violated_rate']:6.0%} {d['safety_violations']:6d} {d['certified_failures']:6d} "
                         f"{d['mean_cells_explored']:9.1f} {d['mean_cells_visited']:8.1f} "
                         f"{d['mean_unintended_transitions']:7.2f} {d['mean_sim_time']:7.1f} {d['mean_wall_time']:7.1f}")
        lines.append("success: ground-truth-reachable pairs reached; detour: the same on detour pairs; "
                     "sinks: missions with a sink entry; viol.: missions ended violated; safety: entries into "
                     "forbidden cells; c.fail: certified moves that left through another facet, stayed or outlasted their time bound")
        formulas = sorted({r["formula"] for r in self.rows if r.get("formula")})
        if formulas:
            lines.append("formula: " + "; ".join(formulas))
        return "\n".join(lines)

    def deterministic_json(self) -> dict[str, Any]:
        """The part of :meth:`to_json` that depends only on the settings (no timings, paths)."""
        drop = {"wall_time", "log"}
        return {"problem": self.problem, "pairs": self.pairs, "seeds": self.seeds,
                "rows": [{k: v for k, v in r.items() if k not in drop} for r in self.rows]}

    def to_json(self) -> dict[str, Any]:
        """The ``sweep`` object of docs/specification.md#section-4 (summary per setting, rows, pairs)."""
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
    planners: tuple[str, ...] | list[str] | str = ("cautious",),
    pairs_kind: str = "random",
    formula: str | None = None,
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
        Number of pairs (:func:`~prts_verify.campaigns.pairs.choose_pairs`) and of planner seeds ``seed .. seed+seeds-1``.
    bounds, soundness, planners : str or tuple
        Settings swept (every combination); planners: ``"cautious"`` (default), ``"paper"``
        (Algorithm 1 as written), ``"recoverable"``.
    pairs_kind : {"random", "detour", "starts"}
        Any ground-truth-reachable pair, detour pairs only (docs/specification.md#detour-pairs),
        or start cells only toward the problem's ``[mission].target`` (:func:`~prts_verify.campaigns.pairs.choose_pairs`).
    formula : str, optional
        An LTLf formula over the problem's labels to run every mission under; default: the
        problem's ``[specification]``, if any (:func:`~prts_verify.campaigns.pairs.sweep_specification`). Pairs are drawn
        among those with an accepting run in the ground truth.
    env : {"ode", "mujoco"}
        The world of every mission (:func:`prts_verify.planning.worlds.make_world`); in MuJoCo
        the ground truth is identified at every cell centre, once per mission.
    resume : bool
        Reuse the rows already written to ``out/rows/`` (an interrupted sweep continues).
    workers, scheduler, executor : see :func:`prts_verify.campaigns.run_soundness_campaign`.
    out : path, optional
        Directory: ``sweep.json``, ``rows/*.json`` and ``missions/*/mission.json`` are written there.
    progress : bool, optional
        Show a progress bar (default: when stderr is a terminal).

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
    from prts_verify.problems import load_problem

    problem = load_problem(source)  # a file path, or a shipped problem's name
    spec = sweep_specification(problem, formula)
    # Pairs per soundness level: each level is scored on the tasks its own ground truth can solve.
    chosen = {s: choose_pairs(problem, pairs, seed, kind=pairs_kind, soundness=s, spec=spec) for s in tup(soundness)}
    seed_list = [seed + i for i in range(int(seeds))]
    out_dir = str(out) if out is not None else None
    tasks = [MissionTask(source, i, p, sd, b, s, out_dir, pl, env, formula) for s in tup(soundness)
             for i, p in enumerate(chosen[s]) for sd in seed_list for pl in tup(planners) for b in tup(bounds)]
    rows = []
    if out_dir is not None:
        stamp = _sweep_stamp(problem, pairs_kind, env, spec, seed)
        stamp_file = Path(out_dir) / "sweep_settings.json"
        if resume and stamp_file.is_file():
            # rows are named by pair index, seed and axes only: rows of another problem, pair
            # kind, world or formula would be taken for this sweep's
            old = read_log_json(stamp_file)
            changed = [k for k in stamp if old.get(k) != stamp[k]]
            if changed:
                raise OptionError(f"--resume: the sweep in {out_dir} was run with other settings ({', '.join(changed)}: "
                                  f"{', '.join(f'{old.get(k)!r} -> {stamp[k]!r}' for k in changed)}); give another --out "
                                  "or run without --resume")
        stamp_file.parent.mkdir(parents=True, exist_ok=True)
        stamp_file.write_text(json.dumps(stamp, indent=1) + "\n", encoding="utf-8")
    if resume:
        todo = []
        by_index = {(s, i): p for s in tup(soundness) for i, p in enumerate(chosen[s])}
        for t in tasks:
            f = Path(out_dir) / "rows" / f"{t.row_name}.json"
            if not f.is_file():
                todo.append(t)
                continue
            try:
                row = read_log_json(f)
            except LogFormatError as e:
                print(f"sweep: {e}; that mission runs again", file=sys.stderr)
                todo.append(t)
                continue
            pair = by_index[(t.soundness, t.pair_index)]
            if row.get("start_cell") != pair["start_cell"] or row.get("target_cell") != pair["target_cell"]:
                raise OptionError(f"--resume: {f} is the mission {row.get('start_cell')} -> {row.get('target_cell')}, but "
                                  f"this sweep's pair {t.pair_index} is {pair['start_cell']} -> {pair['target_cell']}; give another "
                                  "--out or run without --resume")
            rows.append(row)
        tasks = todo
    show = sys.stderr.isatty() if progress is None else progress
    own = executor is None
    ex = executor if executor is not None else make_executor(workers, scheduler)
    try:
        # off a terminal (a log file, CI) a line every few seconds instead of the bar, unless asked for silence
        lines = progress is None and not show
        t_line = t_loop = time.perf_counter()
        with tqdm(total=len(tasks), disable=not show, unit="mission", desc="sweep") as bar:
            for k, row in enumerate(ex.imap_unordered(_run_task, [(t,) for t in tasks]), start=1):
                rows.append(row)
                bar.update(1)
                now = time.perf_counter()
                if lines and (now - t_line >= _LINE_EVERY_S or k == len(tasks)):
                    t_line = now
                    left = (now - t_loop) / k * (len(tasks) - k)
                    print(f"sweep: {k} of {len(tasks)} missions done, {sum(r['success'] for r in rows)} reached, "
                          f"{now - t_loop:.0f} s elapsed, about {left:.0f} s left", file=sys.stderr, flush=True)
    finally:
        if own:
            ex.close()
    rows.sort(key=lambda r: (r.get("planner", ""), r["bounds"], r["soundness"], r["pair"], r["seed"]))
    flat = [dict(p, soundness=s, index=i) for s in tup(soundness) for i, p in enumerate(chosen[s])]
    res = SweepResult(problem.name, flat, rows, seed_list, time.perf_counter() - t0,
                      {"source": source, "pairs": pairs, "seeds": seeds, "seed": seed, "bounds": list(tup(bounds)),
                       "soundness": list(tup(soundness)), "planners": list(tup(planners)), "pairs_kind": pairs_kind,
                       "env": env, "formula": spec.formula if spec is not None else None})
    if out is not None:
        Path(out).mkdir(parents=True, exist_ok=True)
        (Path(out) / "sweep.json").write_text(json.dumps(res.to_json(), indent=1) + "\n", encoding="utf-8")
    return res
