"""The mission's state: its status, the mutable state of the loop, and what a run returns.

:class:`MissionStatus` names how a mission stands, :class:`MissionState` holds everything that
changes between iterations of Algorithm 1 (:mod:`prts_verify.planning.algorithm1`), and
:class:`MissionResult` is what :func:`~prts_verify.planning.algorithm1.run_mission` returns.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Any

from prts_verify.dynamics.affine import AffineModel
from prts_verify.graph import PredictiveGraph
from prts_verify.planning.log import MissionLog

__all__ = ["MissionResult", "MissionState", "MissionStatus"]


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
    # cells identified in transit: their A is partly their neighbour's, never a prior for another transit
    transits: set[Any] = field(default_factory=set)
    ending: dict[str, Any] = field(default_factory=dict)
    ts: list = field(default_factory=list)
    xs: list = field(default_factory=list)
    us: list = field(default_factory=list)

    def end(self, status: MissionStatus, reason: str, **details: Any) -> None:
        """End the mission with ``status`` and a one-line ``reason`` (kept for the log's ending);
        ``details`` (cell, reachability flags, ...) are stored beside them."""
        self.status = status
        self.ending = {"status": status.value, "reason": reason, **details}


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
