"""Move choice of the mission loop: the paper's Algorithm 1 and a planner that knows what it cannot undo.

A planner looks at the predictive graph, the goal and what the mission has done so far
(:class:`SearchView`) and returns the next move (:class:`Choice`) or why there is none
(:class:`NoMove`). It never moves the state and never changes an edge's class: the
certificate used for a move is the loop's business (:mod:`prts_verify.planning.algorithm1`),
so whatever a planner chooses, a move on a CERTAIN edge runs a certified feedback.

Two planners:

- :class:`PaperPlanner` -- Algorithm 1 as written: Dijkstra on the graph with the weights of
  eq. (unknown weight) and take ``Path(1)``.
- :class:`RecoverablePlanner` -- the default. The paper's planner has no notion of
  irreversibility: a CERTAIN edge into a one-way corridor along the drift looks as good as any,
  and the trap is seen only once the corridor's own models are identified. This planner
  (in the spirit of safe exploration of MDPs) ranks the moves out of the current cell:

  1. *navigate*: when an all-CERTAIN path to the goal exists, follow it;
  2. *explore, recoverable*: otherwise take the cheapest optimistic path (uncertain edges
     allowed) whose first move enters a cell with a CERTAIN way back -- a path of CERTAIN
     edges (predicted by Proposition 1 from the explored models, or own-model) into the
     *goal-connected* visited set (visited cells from which the goal is still reachable in
     the optimistic graph);
  3. *backtrack*: when no path from here reaches the goal (or every recoverable move was
     already tried since the graph last changed), follow CERTAIN edges back to the nearest
     visited cell from which one does;
  4. *explore, irreversible*: only when nothing of the above exists, take the paper's move,
     labelled so in the log.

  A move from a cell is tried at most once per graph version (the graph changes when a cell is
  identified), so the loop cannot cycle without learning.
"""

from __future__ import annotations

import enum
import heapq
import math
from collections.abc import Callable, Hashable, Iterable
from dataclasses import dataclass, field
from typing import Any, Protocol

from prts_verify.errors import GraphError
from prts_verify.graph import EdgeClass, PredictiveGraph

__all__ = [
    "Choice",
    "Goal",
    "MoveKind",
    "NoMove",
    "PaperPlanner",
    "Planner",
    "PlannerKind",
    "RecoverablePlanner",
    "SearchView",
    "TargetCellGoal",
    "make_planner",
]

CellId = Hashable


class PlannerKind(enum.Enum):
    """The planners offered (``[mission] planner`` in a problem file, ``--planner``)."""

    PAPER = "paper"
    RECOVERABLE = "recoverable"


class MoveKind(enum.Enum):
    """Why a move was chosen (recorded for every iteration of the log).

    ``NAVIGATE``: on an all-CERTAIN path to the goal. ``EXPLORE``: on an optimistic path, into
    a cell with a CERTAIN way back to the goal-connected visited set. ``BACKTRACK``: back along
    CERTAIN edges to a visited cell from which the goal is still reachable. ``RISK``: an
    exploration without a certified way back (the paper's choice). ``PAPER``: Algorithm 1's
    ``Path(1)``, no further distinction.
    """

    NAVIGATE = "navigate"
    EXPLORE = "explore"
    BACKTRACK = "backtrack"
    RISK = "risk"
    PAPER = "paper"


class Goal(Protocol):
    """What the mission must reach, as the search sees it.

    ``is_goal(cell)`` ends the navigation (the final approach follows); ``forbidden(cell)``
    cells are never planned into. A specification (SPEC section 5) plugs in here without
    touching the loop.
    """

    def is_goal(self, cell: CellId) -> bool: ...

    def forbidden(self, cell: CellId) -> bool: ...

    def goal_cells(self, cells: Iterable[CellId]) -> list[CellId]: ...

    def describe(self) -> str: ...


@dataclass(frozen=True)
class TargetCellGoal:
    """``F target``: reach the cell containing ``x*`` (then the final approach to ``x*``)."""

    target_cell: CellId

    def is_goal(self, cell: CellId) -> bool:
        return cell == self.target_cell

    def forbidden(self, cell: CellId) -> bool:
        return False

    def goal_cells(self, cells: Iterable[CellId]) -> list[CellId]:
        return [self.target_cell]

    def describe(self) -> str:
        return f"target cell {self.target_cell}"


@dataclass(frozen=True)
class SearchView:
    """What a planner may look at: the graph, the goal, the mission's history (read-only use).

    ``visited``: cells the state has been in, in order of first visit; ``avoided``: edges the
    loop stopped using (repeated bounces); ``tried``: moves ``(cell, next)`` already taken since
    the graph last changed; ``version``: the graph version (changes with every identification).
    """

    graph: PredictiveGraph
    goal: Goal
    current: CellId
    visited: tuple[CellId, ...]
    avoided: frozenset[tuple[CellId, CellId]] = frozenset()
    tried: frozenset[tuple[CellId, CellId]] = frozenset()


@dataclass(frozen=True)
class Choice:
    """The next move: into ``next_cell`` along the planned ``path`` (``path[0]`` is the current cell)."""

    next_cell: CellId
    path: tuple[CellId, ...]
    kind: MoveKind
    reason: str


@dataclass(frozen=True)
class NoMove:
    """No move is planned, and why (SPEC erratum 12: the mission ends with a status).

    ``reachable_optimistic``: the goal is reachable from the current cell in the optimistic graph
    (uncertain edges allowed, ABSENT and avoided edges not); ``reachable_ignoring_avoided``: the
    same with the avoided edges allowed again; ``reachable_from_visited``: visited cells from
    which the goal was still optimistically reachable (empty when it is unreachable from all).
    """

    reason: str
    reachable_optimistic: bool
    reachable_ignoring_avoided: bool
    reachable_from_visited: tuple[CellId, ...] = ()
    details: dict[str, Any] = field(default_factory=dict)


class Planner(Protocol):
    """Chooses the next move of a mission."""

    kind: PlannerKind

    def choose(self, view: SearchView) -> Choice | NoMove: ...


# ------------------------------------------------------------------------------ searches
Weights = dict[tuple[CellId, CellId], float]


def _usable_weights(view: SearchView, *, certain_only: bool = False, ignore_avoided: bool = False) -> Weights:
    """Finite weights of the edges a search may use (ABSENT, avoided, forbidden targets left out)."""
    g, goal = view.graph, view.goal
    out: Weights = {}
    for (s, t), w in g.edge_weights().items():
        if math.isinf(w) or goal.forbidden(t):
            continue
        if not ignore_avoided and (s, t) in view.avoided:
            continue
        if certain_only and g.edge_class(s, t) is not EdgeClass.CERTAIN:
            continue
        out[(s, t)] = w
    return out


def distances_to(targets: Iterable[CellId], weights: Weights) -> dict[CellId, float]:
    """Dijkstra on the reversed edges: the weighted distance from every cell to the nearest target.

    Cells that reach no target are missing from the result.
    """
    into: dict[CellId, list[tuple[CellId, float]]] = {}
    for (s, t), w in weights.items():
        into.setdefault(t, []).append((s, w))
    dist: dict[CellId, float] = {}
    heap: list[tuple[float, int, CellId]] = []
    counter = 0
    for c in targets:
        heap.append((0.0, counter, c))
        counter += 1
    heapq.heapify(heap)
    while heap:
        d, _, u = heapq.heappop(heap)
        if u in dist:
            continue
        dist[u] = d
        for s, w in into.get(u, ()):
            if s not in dist:
                counter += 1
                heapq.heappush(heap, (d + w, counter, s))
    return dist


def _descend(start: CellId, dist: dict[CellId, float], weights: Weights, out: dict[CellId, list[CellId]],
             first: CellId | None = None) -> tuple[CellId, ...]:
    """The path that follows ``dist`` downhill from ``start`` (optionally through ``first``)."""
    path = [start]
    if first is not None:
        path.append(first)
    seen = set(path)
    while dist.get(path[-1], math.inf) > 0:
        u = path[-1]
        best, best_d = None, math.inf
        for v in out.get(u, ()):
            w = weights.get((u, v))
            if w is None or v in seen or v not in dist:
                continue
            if w + dist[v] < best_d - 1e-12:
                best, best_d = v, w + dist[v]
        if best is None:
            break
        path.append(best)
        seen.add(best)
    return tuple(path)


def _out_lists(weights: Weights) -> dict[CellId, list[CellId]]:
    out: dict[CellId, list[CellId]] = {}
    for s, t in weights:
        out.setdefault(s, []).append(t)
    return out


def _no_move(view: SearchView, reason: str, opt: dict[CellId, float]) -> NoMove:
    """A :class:`NoMove` with the reachability facts the honest ending reports."""
    goals = view.goal.goal_cells(view.graph.nodes)
    loose = distances_to(goals, _usable_weights(view, ignore_avoided=True))
    from_visited = tuple(v for v in dict.fromkeys(view.visited) if v in opt)
    return NoMove(
        reason=reason,
        reachable_optimistic=view.current in opt,
        reachable_ignoring_avoided=view.current in loose,
        reachable_from_visited=from_visited,
    )


# ------------------------------------------------------------------------------ planners
@dataclass(frozen=True)
class PaperPlanner:
    """Algorithm 1 as the paper writes it: Dijkstra to the target, take ``Path(1)``."""

    kind: PlannerKind = PlannerKind.PAPER

    def choose(self, view: SearchView) -> Choice | NoMove:
        g, goal = view.graph, view.goal
        targets = goal.goal_cells(g.nodes)
        avoid = set(view.avoided) | {e for e in g.candidate_edges if goal.forbidden(e[1])}
        best = None
        for t in targets:
            p = g.shortest_path(view.current, t, avoid=avoid)
            if p is not None and len(p) >= 2 and (best is None or g.path_weight(p) < g.path_weight(best)):
                best = p
        if best is None:
            opt = distances_to(targets, _usable_weights(view))
            return _no_move(view, "no path to the goal in the current graph", opt)
        return Choice(best[1], tuple(best), MoveKind.PAPER, "Path(1) of the shortest path")


@dataclass(frozen=True)
class RecoverablePlanner:
    """Navigate on certain paths, explore only where a certified way back exists, backtrack.

    Parameters
    ----------
    allow_risk : bool
        When neither a recoverable exploration nor a backtrack exists, take the paper's move
        (an exploration without a way back, :attr:`MoveKind.RISK`); ``False`` ends the mission
        with ``no_path`` instead.
    backtrack : bool
        Return to a goal-connected visited cell when the goal is unreachable from here.
    """

    allow_risk: bool = True
    backtrack: bool = True
    kind: PlannerKind = PlannerKind.RECOVERABLE

    def choose(self, view: SearchView) -> Choice | NoMove:
        g, c = view.graph, view.current
        targets = view.goal.goal_cells(g.nodes)
        W = _usable_weights(view)
        Wc = {e: w for e, w in W.items() if g.edge_class(*e) is EdgeClass.CERTAIN}
        out, out_c = _out_lists(W), _out_lists(Wc)
        opt = distances_to(targets, W)
        cert = distances_to(targets, Wc)

        def fresh(n: CellId) -> bool:
            return (c, n) not in view.tried

        # 1. A certified path all the way: nothing to explore.
        moves = [n for n in out_c.get(c, ()) if n in cert and fresh(n)]
        if moves:
            n = min(moves, key=lambda v: (Wc[(c, v)] + cert[v], g.nodes.index(v)))
            return Choice(n, _descend(c, cert, Wc, out_c, n), MoveKind.NAVIGATE, "all-CERTAIN path to the goal")

        # 2. Explore, but only into cells with a certified way back to the goal-connected set.
        home = {v for v in view.visited if v in opt} | set(cert)
        back = distances_to(home, Wc)
        cands = [n for n in out.get(c, ()) if n in opt and fresh(n)]
        rec = [n for n in cands if n in back]
        if rec:
            n = min(rec, key=lambda v: (W[(c, v)] + opt[v], g.nodes.index(v)))
            return Choice(n, _descend(c, opt, W, out, n), MoveKind.EXPLORE,
                          "optimistic path; the entered cell has a CERTAIN way back")

        # 3. Backtrack along certain edges to a visited cell from which the goal is reachable.
        if self.backtrack:
            anchors = [v for v in dict.fromkeys(view.visited) if v != c and v in opt and _has_fresh_exit(v, out, opt, view)]
            if anchors:
                to_anchor = distances_to(anchors, Wc)
                moves = [n for n in out_c.get(c, ()) if n in to_anchor and fresh(n)]
                if moves:
                    n = min(moves, key=lambda v: (Wc[(c, v)] + to_anchor[v], g.nodes.index(v)))
                    return Choice(n, _descend(c, to_anchor, Wc, out_c, n), MoveKind.BACKTRACK,
                                  "back along CERTAIN edges to a visited cell with an untried route")

        # 4. Last resort: the paper's move, without a way back.
        if self.allow_risk and cands:
            n = min(cands, key=lambda v: (W[(c, v)] + opt[v], g.nodes.index(v)))
            return Choice(n, _descend(c, opt, W, out, n), MoveKind.RISK,
                          "optimistic path without a certified way back (irreversible exploration)")
        if c in opt:
            why = "every move toward the goal was tried since the graph last changed"
        else:
            why = "no path to the goal from this cell in the optimistic graph"
        return _no_move(view, why, opt)


def _has_fresh_exit(v: CellId, out: dict[CellId, list[CellId]], opt: dict[CellId, float], view: SearchView) -> bool:
    return any(n in opt and (v, n) not in view.tried for n in out.get(v, ()))


_FACTORIES: dict[PlannerKind, Callable[[], Planner]] = {
    PlannerKind.PAPER: PaperPlanner,
    PlannerKind.RECOVERABLE: RecoverablePlanner,
}


def make_planner(kind: str | PlannerKind) -> Planner:
    """The planner named ``kind`` (``"paper"`` or ``"recoverable"``)."""
    try:
        k = kind if isinstance(kind, PlannerKind) else PlannerKind(kind)
    except ValueError as e:
        allowed = ", ".join(repr(m.value) for m in PlannerKind)
        raise GraphError(f"planner: expected one of {allowed}, got {kind!r}") from e
    return _FACTORIES[k]()
