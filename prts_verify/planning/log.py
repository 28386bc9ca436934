"""Mission logs: everything needed to replay and plot a mission, saved as JSON + NPZ.

A log directory holds

- ``mission.json`` -- the summary of docs/specification.md#section-4 (``status``, ``cells``,
  ``identifications``, ``unintended_transitions``, ``final_distance``, ``sim_time``,
  ``wall_time``, ``log``) plus the iterations (planned paths, graph snapshots, timings),
  the identified models with their diagnostics, flips and conflicts, and the ground truth;
- ``trajectory.npz`` -- the arrays ``t`` (k,), ``x`` (k, n), ``u`` (k, m);
- ``problem.toml`` -- a copy of the problem file, so figures can be redrawn from the log
  alone (``prts-verify figures --log DIR``).

``mission.json`` also records the ``software`` that computed it (:func:`software_versions`):
trajectories and mission paths are floating-point results and depend on the numpy, BLAS and
simulator versions (docs/dependencies.md); the record says which ones made a figure.

Open formats only (JSON, NPZ, TOML); :func:`load_log` reads one back with one call.
"""

from __future__ import annotations

import functools
import json
import time
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from prts_verify.cells import cell_from_json, cell_to_json
from prts_verify.errors import LogFormatError, PrtsError

__all__ = [
    "IdentificationRecord",
    "IterationRecord",
    "MissionLog",
    "graph_record_json",
    "iteration_record",
    "load_log",
    "problem_text",
    "software_versions",
]

#: The distributions whose versions decide a mission's floating-point results (the lock pins them).
_NUMERIC_DISTRIBUTIONS = ("prts_verify", "numpy", "scipy", "mujoco", "cvxpy", "clarabel", "highspy", "pycddlib",
                          "sympy", "networkx")


def software_versions() -> dict[str, str]:
    """The Python, machine and package versions this process computes with (for a log's record).

    Versions are read from the installed distributions' metadata (nothing is imported); a
    distribution that is not installed is recorded as ``"absent"``. Read once per process (a
    sweep builds a log per mission; the metadata scan costs ~10 ms), returned as a fresh dict.
    """
    return dict(_software_versions())


@functools.cache
def _software_versions() -> tuple[tuple[str, str], ...]:
    import platform
    from importlib import metadata

    out = [("python", platform.python_version()), ("machine", platform.machine())]
    for name in _NUMERIC_DISTRIBUTIONS:
        try:
            out.append((name, metadata.version(name)))
        except metadata.PackageNotFoundError:
            out.append((name, "absent"))
    return tuple(out)


@dataclass(frozen=True)
class IdentificationRecord:
    """One run of Algorithm 2 in one cell."""

    cell: Any
    center: list[float]
    A: list[list[float]]
    B: list[list[float]]
    c: list[float]
    diagnostics: dict[str, Any]
    model_error: dict[str, float] | None = None  # vs the true linearization, when the world knows it

    def to_json(self) -> dict[str, Any]:
        """The record as a JSON object."""
        return {
            "cell": cell_to_json(self.cell),
            "center": self.center,
            "A": self.A,
            "B": self.B,
            "c": self.c,
            "diagnostics": self.diagnostics,
            "model_error": self.model_error,
        }

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> IdentificationRecord:
        """The record from :meth:`to_json`.

        Parameters
        ----------
        d : dict
            A JSON object with the keys of :meth:`to_json` (``model_error`` may be missing).
        """
        return cls(cell_from_json(d["cell"]), d["center"], d["A"], d["B"], d["c"], d["diagnostics"], d.get("model_error"))


@dataclass(frozen=True)
class IterationRecord:
    """One pass of Algorithm 1's loop."""

    index: int
    cell: Any
    path: list[Any] | None
    next_cell: Any
    entered: Any
    edge_class: str | None
    certified: bool
    segment_time: float
    exit_reason: str
    counts: dict[str, int]
    snapshot: dict[str, str]
    timings: dict[str, float]
    move_kind: str | None = None  # the planner's MoveKind value ("navigate", "explore", ...)
    reason: str | None = None  # why the planner chose this move (or why there was none)

    def to_json(self) -> dict[str, Any]:
        """The record as a JSON object."""
        return {
            "move_kind": self.move_kind,
            "reason": self.reason,
            "index": self.index,
            "cell": cell_to_json(self.cell),
            "path": None if self.path is None else [cell_to_json(c) for c in self.path],
            "next_cell": cell_to_json(self.next_cell) if self.next_cell is not None else None,
            "entered": cell_to_json(self.entered) if self.entered is not None else None,
            "edge_class": self.edge_class,
            "certified": self.certified,
            "segment_time": self.segment_time,
            "exit_reason": self.exit_reason,
            "counts": self.counts,
            "snapshot": self.snapshot,
            "timings": self.timings,
        }

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> IterationRecord:
        """The record from :meth:`to_json`.

        Parameters
        ----------
        d : dict
            A JSON object with the keys of :meth:`to_json` (``move_kind`` and ``reason`` may be
            missing, as in logs written before they existed).
        """
        return cls(
            d["index"],
            cell_from_json(d["cell"]),
            None if d["path"] is None else [cell_from_json(c) for c in d["path"]],
            cell_from_json(d["next_cell"]) if d["next_cell"] is not None else None,
            cell_from_json(d["entered"]) if d["entered"] is not None else None,
            d["edge_class"],
            d["certified"],
            d["segment_time"],
            d["exit_reason"],
            d["counts"],
            d["snapshot"],
            d["timings"],
            d.get("move_kind"),
            d.get("reason"),
        )


@dataclass(eq=False)
class MissionLog:
    """The record of one mission (built by the planner, saved with :meth:`save`)."""

    problem_name: str
    problem_toml: str
    env: str
    config: dict[str, Any]
    start: list[float]
    target: list[float]
    status: str = "running"
    cells: list[Any] = field(default_factory=list)
    identifications: list[IdentificationRecord] = field(default_factory=list)
    iterations: list[IterationRecord] = field(default_factory=list)
    unintended_transitions: int = 0
    # CERTAIN segments that did not do what their certificate says: left through another facet,
    # stayed in the cell, or took longer than the time bound (docs/reach.md#identified-models)
    certified_failures: int = 0
    safety_violations: int = 0  # entries into cells the specification forbade (never planned)
    flips: list[dict[str, Any]] = field(default_factory=list)
    conflicts: list[dict[str, Any]] = field(default_factory=list)
    final_distance: float | None = None
    final_state: list[float] | None = None
    sim_time: float = 0.0
    wall_time: float = 0.0
    ground_truth: list[list[Any]] | None = None  # existing edges [s, t] under the true linearizations
    notes: list[str] = field(default_factory=list)
    planner: str = "paper"
    # Why the mission ended: {"status", "reason", and for no_path the optimistic reachability
    # from the current cell and from earlier cells} (honest endings, docs/specification.md#erratum-12).
    ending: dict[str, Any] = field(default_factory=dict)
    # Moves of the state into a cell from which the goal is unreachable in the ground truth
    # (an evaluation measure, never used to plan; None when no ground truth is known).
    sink_entries: int | None = None
    sink_entry_records: list[dict[str, Any]] = field(default_factory=list)
    t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    x: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    u: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    path_dir: str | None = None
    # The versions that computed this log (software_versions(); {} in logs written before it existed).
    software: dict[str, str] = field(default_factory=software_versions)

    def summary(self) -> dict[str, Any]:
        """The keys of ``mission.json`` (docs/specification.md#section-4)."""
        return {
            "problem": self.problem_name,
            "env": self.env,
            "schema": LOG_SCHEMA,
            "status": self.status,
            "cells": [cell_to_json(c) for c in self.cells],
            "identifications": len(self.identifications),
            "unintended_transitions": self.unintended_transitions,
            "certified_failures": self.certified_failures,
            "safety_violations": self.safety_violations,
            "final_distance": self.final_distance,
            "sim_time": self.sim_time,
            "wall_time": self.wall_time,
            "log": self.path_dir,
            "flips": len(self.flips),
            "conflicts": len(self.conflicts),
            "planner": self.planner,
            "ending": self.ending,
            "sink_entries": self.sink_entries,
        }

    def to_json(self) -> dict[str, Any]:
        """The mission summary (the ``mission`` keys of docs/specification.md#section-4) and the
        iteration records."""
        d = self.summary()
        d.update(
            {
                "config": self.config,
                "start": self.start,
                "target": self.target,
                "final_state": self.final_state,
                "identification_records": [r.to_json() for r in self.identifications],
                "iterations": [r.to_json() for r in self.iterations],
                "flip_records": self.flips,
                "conflict_records": self.conflicts,
                "ground_truth": self.ground_truth,
                "sink_entry_records": self.sink_entry_records,
                "notes": self.notes,
                "software": self.software,
                "trajectory": "trajectory.npz",
                "problem_file": "problem.toml",
            }
        )
        return d

    def save(self, out_dir: str | Path) -> Path:
        """Write ``mission.json``, ``trajectory.npz`` and ``problem.toml`` into ``out_dir``."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        self.path_dir = str(out)
        (out / "problem.toml").write_text(self.problem_toml, encoding="utf-8")
        np.savez_compressed(out / "trajectory.npz", t=self.t, x=self.x, u=self.u)
        (out / "mission.json").write_text(json.dumps(self.to_json(), indent=1, default=_default) + "\n", encoding="utf-8")
        return out / "mission.json"

    def problem(self):  # -> Problem
        """The problem of this mission, reparsed from the saved copy."""
        import tomllib

        from prts_verify.problems import parse_problem

        src = f"{self.path_dir or '.'}/problem.toml"
        try:
            doc = tomllib.loads(self.problem_toml)
        except tomllib.TOMLDecodeError as e:
            raise LogFormatError(f"{src}: the log's copy of the problem is not valid TOML ({e}): edited or truncated") from None
        return parse_problem(doc, source=src)

    def snapshot_at(self, k: int = -1) -> dict[str, str]:
        """Graph snapshot (edge -> class name) after iteration ``k`` (default: the last)."""
        if not self.iterations:
            return {}
        return self.iterations[k].snapshot

    def __repr__(self) -> str:
        return (
            f"MissionLog({self.problem_name!r}, env={self.env!r}, status={self.status!r}, "
            f"cells={len(self.cells)}, identifications={len(self.identifications)})"
        )

    def _repr_html_(self) -> str:
        rows = "".join(f"<tr><td>{k}</td><td>{v}</td></tr>" for k, v in self.summary().items() if k != "cells")
        return f"<b>MissionLog</b><table>{rows}</table>"

    def where_the_way_was_lost(self, ok: set) -> dict | None:
        """The last move that left the cells from which the goal was still reachable, and what kind of move it was.

        ``ok``: the visited cells from which the goal is reachable in the optimistic graph. An
        ending that names this move says which region the mission could not leave again (the
        cells entered after it) and why it went there: an unplanned exit, a commitment (a move
        with no known or expected way back, taken because nothing explored safely was expected
        to decide it), or a planned move into a cell from which the goal looked reachable then.
        """
        cells = self.cells
        k = next((k for k in range(len(cells) - 1, 0, -1) if cells[k - 1] in ok and cells[k] not in ok), None)
        if k is None:
            return None
        a, b = cells[k - 1], cells[k]
        rec = next((r for r in reversed(self.iterations) if r.cell == a and r.entered == b), None)
        if rec is None:
            how = "the state drifted there while it was settled or identified (no move was planned)"
        elif rec.entered != rec.next_cell:
            how = f"an unplanned exit at iteration {rec.index} (the move was planned into {rec.next_cell})"
        elif rec.move_kind == "risk":  # MoveKind.RISK.value: the log keeps move kinds as strings
            how = f"a commitment at iteration {rec.index}: {rec.reason or 'a move without a certified way back'}"
        else:
            how = f"a planned {rec.move_kind} move at iteration {rec.index}, into a cell from which the goal looked reachable then"
        return {"text": f"the way was lost from {cell_to_json(a)} into {cell_to_json(b)}: {how}", "from": cell_to_json(a), "into": cell_to_json(b),
                "iteration": None if rec is None else rec.index, "move_kind": None if rec is None else rec.move_kind}


def _default(obj: object) -> object:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    if isinstance(obj, tuple):
        return list(obj)
    raise TypeError(f"not JSON serializable: {type(obj).__name__}")


def load_log(path: str | Path) -> MissionLog:
    """Read a mission log directory (or its ``mission.json``) back into a :class:`MissionLog`.

    Parameters
    ----------
    path : str or Path
        The log directory, or any file in it (its ``mission.json``, say): the directory must
        hold ``mission.json``, the trajectory NPZ and the problem TOML it names.

    Raises
    ------
    PrtsError
        No ``mission.json`` there.
    """
    p = Path(path)
    d = p if p.is_dir() else p.parent
    js = d / "mission.json"
    if not js.is_file():
        raise PrtsError(f"no mission log at {str(d)!r} (expected {js.name})")
    data = read_log_json(js)
    schema = data.get("schema")
    if schema != LOG_SCHEMA:
        raise LogFormatError(f"{js}: schema {schema!r}; this version reads {LOG_SCHEMA!r} mission logs"
                             + ("" if schema is not None else " (no 'schema' key: not a prts-verify mission log)"))
    if data.get("status") not in _STATUSES:
        raise LogFormatError(f"{js}: status {data.get('status')!r} is none of {', '.join(sorted(_STATUSES))}")
    npz = d / str(data.get("trajectory", "trajectory.npz"))
    try:
        with np.load(npz, allow_pickle=False) as z:
            arrays = {k: np.asarray(z[k]) for k in ("t", "x", "u")}
    except FileNotFoundError:
        raise LogFormatError(f"{npz}: the trajectory that {js.name} names is missing") from None
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as e:
        raise LogFormatError(f"{npz}: not a readable trajectory NPZ with arrays t, x, u ({e})") from None
    toml_path = d / str(data.get("problem_file", "problem.toml"))
    try:
        problem_toml = toml_path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as e:
        raise LogFormatError(f"{toml_path}: the problem file that {js.name} names cannot be read ({e})") from None
    try:
        log = MissionLog(
            problem_name=data["problem"],
            problem_toml=problem_toml,
            env=data["env"],
            config=data["config"],
            start=data["start"],
            target=data["target"],
            status=data["status"],
            cells=[cell_from_json(c) for c in data["cells"]],
            identifications=[IdentificationRecord.from_json(r) for r in data["identification_records"]],
            iterations=[IterationRecord.from_json(r) for r in data["iterations"]],
            unintended_transitions=data["unintended_transitions"],
            certified_failures=data.get("certified_failures", 0),
            safety_violations=data.get("safety_violations", 0),
            flips=data["flip_records"],
            conflicts=data["conflict_records"],
            final_distance=data["final_distance"],
            final_state=data["final_state"],
            sim_time=data["sim_time"],
            wall_time=data["wall_time"],
            ground_truth=data["ground_truth"],
            notes=data["notes"],
            planner=data.get("planner", "paper"),
            ending=data.get("ending", {}),
            sink_entries=data.get("sink_entries"),
            sink_entry_records=data.get("sink_entry_records", []),
            t=arrays["t"],
            x=arrays["x"],
            u=arrays["u"],
            path_dir=str(d),
            software=data.get("software", {}),
        )
    except KeyError as e:
        raise LogFormatError(f"{js}: the field {e} is missing (an edited or truncated log)") from None
    except (TypeError, AttributeError, ValueError, IndexError) as e:
        if isinstance(e, PrtsError):
            raise
        raise LogFormatError(f"{js}: a field has the wrong type ({e}); the log was edited or is from another tool") from None
    return log


#: The schema of ``mission.json`` this version writes and reads.
LOG_SCHEMA = "prts-verify/1"
#: MissionStatus's values (a test keeps them equal; this module is below the mission loop).
_STATUSES = frozenset({"running", "reached", "no_path", "stuck", "budget_exhausted", "left_domain", "diverged", "fell",
                       "violated"})


def read_log_json(path: Path) -> dict:
    """The JSON object saved at ``path`` (a mission log, a sweep's table or row), or a
    :class:`LogFormatError` naming the file and what is wrong with it; a byte-order mark is accepted."""
    try:
        text = path.read_bytes().decode("utf-8-sig")
    except UnicodeDecodeError:
        raise LogFormatError(f"{path}: not a UTF-8 text file") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise LogFormatError(f"{path}: not a readable JSON file ({e.msg} at line {e.lineno}): truncated or edited") from None
    if not isinstance(data, dict):
        raise LogFormatError(f"{path}: expected a JSON object, got {type(data).__name__}")
    return data


def problem_text(problem: Any) -> str:
    """The problem file's text for the log (or its parsed tables as JSON when the file is gone)."""
    if problem.source:
        try:
            with open(problem.source, encoding="utf-8") as fh:
                return fh.read()
        except OSError:
            pass
    return "# reconstructed\n" + json.dumps(problem.raw)


def iteration_record(it, cell, path, nxt, entered, edge_class, certified, seg, reason, graph, t_it, t_upd, t_search, *,
                     move_kind=None, reason_text=None) -> IterationRecord:
    """One iteration of the mission as the log keeps it, with the graph's counts and snapshot now.

    Parameters
    ----------
    it, cell, path, nxt, entered
        The iteration's index, the cell it started in, the planned path, the next cell of the
        plan and the cell actually entered (None: none).
    edge_class, certified, seg, reason
        The class of the edge moved on (its name), whether the move ran a certified law, the
        segment's simulated duration and how the segment ended.
    graph : PredictiveGraph
        The graph now (its counts and snapshot are recorded).
    t_it, t_upd, t_search : float
        ``time.perf_counter()`` at the iteration's start, after the graph update and after the
        search (the record's timings).
    move_kind, reason_text : str, optional
        The planner's kind of move and its reason.
    """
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


def graph_record_json(rec: Any) -> dict[str, Any]:
    """A Flip or Conflict of the graph (``rec``) as plain JSON (edge classes by name, no certificates)."""
    out: dict[str, Any] = {"edge": [cell_to_json(c) for c in rec.edge], "iteration": rec.iteration}
    for name in ("old", "new", "certain", "absent"):
        info = getattr(rec, name, None)
        if info is not None:
            out[name] = {"class": info.edge_class.name, "provenance": info.reason, "margin": info.margin}
    return out
