"""Move choice of the mission loop: the paper's Algorithm 1 and a planner that knows what it cannot undo.

A planner looks at the predictive graph, the goal and what the mission has done so far
(:class:`SearchView`) and returns the next move (:class:`Choice`) or why there is none
(:class:`NoMove`). It never moves the state and never changes an edge's class: the
certificate used for a move is the loop's business (:mod:`prts_verify.planning.algorithm1`),
so whatever a planner chooses, a move on a CERTAIN edge runs a certified feedback.

Four planners:

- :class:`PaperPlanner` -- Algorithm 1 as written: Dijkstra on the graph with the weights of
  eq. (unknown weight) and take ``Path(1)``.
- :class:`CautiousPlanner` -- the default: Dijkstra on weights from the nominal lookahead,
  never a planned move into a predicted sink.
- :class:`InformedPlanner` -- the cautious ranking with a return condition: before a move
  into a cell with no known or expected way back, it explores the safe cells whose models are
  expected to decide what that move rests on (information before commitment).
- :class:`RecoverablePlanner` -- the paper's planner has no notion of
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

Why one module of about 690 lines: the four planners share the search view, the move and no-move
records and the Dijkstra helpers, and each is best read beside the others (they differ in one
ranking rule each); the goals are apart (:mod:`prts_verify.planning.goals`).
"""

from __future__ import annotations

import enum
import heapq
import itertools
import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol

from prts_verify.cells import CellId
from prts_verify.errors import GraphError
from prts_verify.graph import EdgeClass, PredictiveGraph
from prts_verify.planning.goals import Goal, TargetCellGoal

__all__ = [
    "CautiousPlanner",
    "Choice",
    "InformedPlanner",
    "Goal",
    "MoveKind",
    "NoMove",
    "PaperPlanner",
    "Planner",
    "PlannerKind",
    "PlannerNeeds",
    "RecoverablePlanner",
    "SearchView",
    "TargetCellGoal",
    "make_planner",
]



class PlannerKind(enum.Enum):
    """The planners offered (``[mission] planner`` in a problem file, ``--planner``)."""

    PAPER = "paper"
    RECOVERABLE = "recoverable"
    CAUTIOUS = "cautious"
    INFORMED = "informed"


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


@dataclass(frozen=True)
class SearchView:
    """What a planner may look at: the graph, the goal, the mission's history (read-only use).

    ``visited``: cells the state has been in, in order of first visit; ``avoided``: edges the
    loop stopped using (repeated bounces); ``tried``: moves ``(cell, next)`` already taken since
    the graph last changed; ``hints``: *nominal* classes of uncertain edges out of unexplored
    cells, decided under the model of the nearest explored cell as if it held there (a
    lookahead, never a verdict: it only ranks moves, it certifies nothing); ``hint_margins``:
    the slack of those nominal classifications (positive: nominally CERTAIN by that much);
    ``slips``: per cell, the neighbours across facets the (own or nominal) model can barely push
    the state away from -- where a slip of the true system is likely (a heuristic as well).
    ``information``: given candidate cells ``u`` and, per cell, doubtful edges, which of those
    edges the model ``u`` is expected to give would decide -- its own edges by their nominal
    class, the others by Propositions 1-2 from ``u``'s nominal model (``None``: the loop offers
    no such oracle, see :attr:`PlannerNeeds.information`). An expectation, never a verdict.
    """

    graph: PredictiveGraph
    goal: Goal
    current: CellId
    visited: tuple[CellId, ...]
    avoided: frozenset[tuple[CellId, CellId]] = frozenset()
    tried: tuple[tuple[CellId, CellId], ...] = ()
    hints: Mapping[tuple[CellId, CellId], EdgeClass] = field(default_factory=dict)
    hint_margins: Mapping[tuple[CellId, CellId], float] = field(default_factory=dict)
    slips: Mapping[CellId, tuple[CellId, ...]] = field(default_factory=dict)
    information: Callable[[Mapping[CellId, frozenset[tuple[CellId, CellId]]]],
                          dict[CellId, frozenset[tuple[CellId, CellId]]]] | None = None

    def tried_count(self, move: tuple[CellId, CellId]) -> int:
        """How often ``move`` was taken since the graph last changed."""
        return self.tried.count(move)


@dataclass(frozen=True)
class Choice:
    """The next move: into ``next_cell`` along the planned ``path`` (``path[0]`` is the current cell)."""

    next_cell: CellId
    path: tuple[CellId, ...]
    kind: MoveKind
    reason: str


@dataclass(frozen=True)
class NoMove:
    """No move is planned, and why (the mission ends with a status, docs/specification.md#erratum-12).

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


@dataclass(frozen=True)
class PlannerNeeds:
    """What a planner needs the mission loop to run for it (declared by the planner, so the loop
    never asks which planner it runs).

    Attributes
    ----------
    lookahead_radius : float
        How far from each newly identified cell the nominal lookahead guesses models, in cell
        widths (0: no lookahead -- the planner never reads the hints; ``inf``: every cell).
    transit : bool
        Identify an unholdable cell on the way out of it (``PlannerConfig.transit``).
    reroutes_stuck_moves : bool
        A move that failed ``stuck_limit`` times is avoided and the mission goes on (``False``:
        the mission ends ``stuck``, as the paper's loop does).
    information : bool
        Offer :attr:`SearchView.information` (the expected decisions of an exploration; needs
        the lookahead's nominal models).
    """

    lookahead_radius: float = 0.0
    transit: bool = False
    reroutes_stuck_moves: bool = True
    information: bool = False


class Planner(Protocol):
    """Chooses the next move of a mission."""

    kind: PlannerKind
    needs: PlannerNeeds

    def choose(self, view: SearchView) -> Choice | NoMove:
        """The next move out of the current cell, or a :class:`NoMove` saying why there is none.

        ``view`` (:class:`SearchView`) is all the planner may read: graph, goal, history, hints.
        """
        ...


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

    ``targets``: the goal cells; ``weights``: edge ``(s, t)`` -> non-negative weight (absent edges
    left out).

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
    #: Algorithm 1 as written: no lookahead, no transit, a stuck move ends the mission.
    needs: ClassVar[PlannerNeeds] = PlannerNeeds(lookahead_radius=0.0, transit=False, reroutes_stuck_moves=False)

    def choose(self, view: SearchView) -> Choice | NoMove:
        """Algorithm 1's choice: Dijkstra on the paper's weights, take the first edge of the path (``view``: see :class:`SearchView`)."""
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
    uncertain_cost : float
        Weight of an UNCERTAIN edge (a CERTAIN edge weighs 1).
    lookahead : bool
        Use the nominal hints of :class:`SearchView`: an uncertain edge that is nominally
        CERTAIN weighs ``(1 + uncertain_cost) / 2``, nominally ABSENT ``10 uncertain_cost``.
    retries : int
        A move tried this many times since the graph last changed (each ended somewhere
        unplanned) is not planned again until the graph changes.
    """

    allow_risk: bool = True
    retries: int = 3
    uncertain_cost: float = 3.0
    lookahead: bool = True
    kind: PlannerKind = PlannerKind.RECOVERABLE
    #: Hints two cell widths around each identified cell (its exploration ranks by them).
    needs: ClassVar[PlannerNeeds] = PlannerNeeds(lookahead_radius=2.0, transit=False)

    def _weight(self, edge_class: EdgeClass, hint: EdgeClass | None) -> float:
        return _nominal_weight(edge_class, hint if self.lookahead else None, self.uncertain_cost)

    def choose(self, view: SearchView) -> Choice | NoMove:
        """Navigate on an all-CERTAIN path, else explore a frontier cell with a way back, else risk (``view``: see :class:`SearchView`)."""
        g, c = view.graph, view.current
        targets = view.goal.goal_cells(g.nodes)
        # Own weights, not eq. (unknown weight): that one makes uncertain edges far from the
        # explored cells the cheap ones (docs/specification.md#erratum-7) and pulls the search away from known
        # dynamics. Here an uncertain edge costs a fixed multiple of a certain one.
        W = {e: self._weight(g.edge_class(*e), view.hints.get(e))
             for e in _usable_weights(view) if view.tried_count(e) < self.retries}
        Wc = {e: w for e, w in W.items() if g.edge_class(*e) is EdgeClass.CERTAIN}
        out, out_c = _out_lists(W), _out_lists(Wc)
        opt = distances_to(targets, W)
        cert = distances_to(targets, Wc)
        order = {v: k for k, v in enumerate(g.nodes)}

        # 1. A certified path all the way: nothing to explore.
        if c in cert and cert[c] > 0:
            n = min((v for v in out_c.get(c, ()) if v in cert), key=lambda v: (Wc[(c, v)] + cert[v], order[v]))
            return Choice(n, _descend(c, cert, Wc, out_c, n), MoveKind.NAVIGATE, "all-CERTAIN path to the goal")

        # 2. The frontier: unexplored cells entered over CERTAIN edges through explored cells
        #    (the way there may lead back through visited cells: backtracking is part of it).
        explored = set(g.explored)
        approach, parent = _frontier_search(c, Wc, out_c, explored)
        frontier = [u for u in approach if u not in explored and u in opt]
        if not frontier:
            return _no_move(view, "no unexplored cell from which the goal is reachable can be entered over CERTAIN "
                            "edges" if c in opt else "no path to the goal from this cell in the optimistic graph", opt)
        home = {v for v in view.visited if v in opt} | set(cert)
        back = distances_to(home, Wc)
        rec = [u for u in frontier if u in back]
        nominal_back = False
        if not rec:
            # No certified way back: prefer cells whose way back the nominal lookahead predicts.
            Wn = {e: w for e, w in W.items() if g.edge_class(*e) is EdgeClass.CERTAIN
                  or view.hints.get(e) is EdgeClass.CERTAIN}
            back_n = distances_to(home, Wn)
            rec = [u for u in frontier if u in back_n]
            nominal_back = bool(rec)
        pool, kind = (rec, MoveKind.EXPLORE) if rec and not nominal_back else (rec or frontier, MoveKind.RISK)
        if kind is MoveKind.RISK and not self.allow_risk:
            return _no_move(view, "every unexplored cell toward the goal lacks a certified way back", opt)
        u = min(pool, key=lambda v: (approach[v] + opt[v], order[v]))
        path = [u]
        while path[-1] != c:
            path.append(parent[path[-1]])
        path.reverse()
        n = path[1]
        tail = _descend(u, opt, W, out)
        full = tuple(path) + tail[1:]
        if kind is MoveKind.EXPLORE:
            why = f"exploring {u}: it has a CERTAIN way back to the goal-connected visited cells"
        elif nominal_back:
            why = f"exploring {u}: its way back is predicted only nominally, not certified (irreversible exploration)"
        else:
            why = f"exploring {u} without a certified way back (irreversible exploration)"
        if len(path) > 2 and n in view.visited:
            kind, why = MoveKind.BACKTRACK, f"back over CERTAIN edges toward {u}; " + why
        return Choice(n, full, kind, why)


def _nominal_weight(edge_class: EdgeClass, hint: EdgeClass | None, uncertain_cost: float) -> float:
    if edge_class is EdgeClass.CERTAIN:
        return 1.0
    if hint is EdgeClass.CERTAIN:
        return 0.5 * (1.0 + uncertain_cost)
    if hint is EdgeClass.ABSENT:
        return 10.0 * uncertain_cost
    return uncertain_cost


def _frontier_search(c: CellId, Wc: Weights, out_c: dict[CellId, list[CellId]],
                     explored: set[CellId]) -> tuple[dict[CellId, float], dict[CellId, CellId]]:
    """Dijkstra from ``c`` over CERTAIN edges, expanding explored cells only (unexplored ones are leaves)."""
    dist: dict[CellId, float] = {}
    parent: dict[CellId, CellId] = {}
    best: dict[CellId, float] = {c: 0.0}
    heap: list[tuple[float, int, CellId]] = [(0.0, 0, c)]
    counter = 0
    while heap:
        d, _, u = heapq.heappop(heap)
        if u in dist:
            continue
        dist[u] = d
        if u not in explored and u != c:
            continue
        for v in out_c.get(u, ()):
            nd = d + Wc[(u, v)]
            if v not in dist and nd < best.get(v, math.inf):
                best[v] = nd
                parent[v] = u
                counter += 1
                heapq.heappush(heap, (nd, counter, v))
    return dist, parent


@dataclass(frozen=True)
class CautiousPlanner:
    """Dijkstra on nominal weights; never a move into a cell the nominal lookahead marks a sink.

    The paper's failure on its own example at ``soundness="nonlinear"`` is a *planned* move into
    a cell from which the goal is unreachable (measured: most sink entries of the paper planner
    are planned ``Path(1)`` moves along CERTAIN edges): the drift helps moves along it, so the
    shortest optimistic path goes with the drift first and against it later, where the
    controls may no longer beat it. Nothing in the graph warns, because the uncertain edges
    beyond the next cell all weigh alike. This planner

    1. weighs an edge by what is known or expected of it: CERTAIN 1 (own model or Prop. 1),
       UNCERTAIN by the nominal lookahead (the nearest explored model extrapolated to the
       unexplored cell -- a first-order Taylor guess, never a class): nominally CERTAIN
       ``nominal_cost``, no hint ``uncertain_cost``, nominally ABSENT ``absent_cost``;
    2. keeps the goal *plausibly* reachable (idea of irreversibility): among the moves out of the
       current cell, one into a cell from which the goal is reachable over CERTAIN and
       not-nominally-ABSENT edges always beats one into a cell from which it is not, whatever
       the weights say; only when no such move exists does it take the cheapest one (labelled
       :attr:`MoveKind.RISK`);
    3. does not repeat a move more than ``retries`` times per graph version (each ended
       somewhere unplanned), so it cannot cycle without learning.

    Every move it plans leaves the current cell over one of its own-model edges, so the loop
    runs a certified feedback for it (the planner never touches certificates).

    Parameters
    ----------
    nominal_cost, uncertain_cost, absent_cost : float
        Weights of UNCERTAIN edges that the lookahead calls CERTAIN, does not reach, calls ABSENT.
    retries : int
        See :class:`RecoverablePlanner`.
    slip_cost : float
        Extra weight of entering a cell that can slip into a cell reaching the goal only over
        doubtful edges.
    risk_margin_cost : float
        When every way is a risk, each doubtful edge also weighs this much per unit of its
        negative nominal margin: "nearly possible" (-0.01) beats "clearly impossible" (-10).
        Off (0) by default: at 3 it lifts the paper's detour pairs at nonlinear from 80 % to
        90 % (and the seed-1 pairs at pwa from 90 % to 95 %, the paper-bounds ones down from
        90 % to 85 %), but the paper's MuJoCo mission (`make mission`) then ends ``no_path``
        after 34 cells instead of reaching (measured; docs/planning.md).
    """

    nominal_cost: float = 1.5
    uncertain_cost: float = 3.0
    absent_cost: float = 30.0
    slip_cost: float = 10.0
    risk_margin_cost: float = 0.0
    retries: int = 3
    kind: PlannerKind = PlannerKind.CAUTIOUS
    #: Hints everywhere (its sink test needs them for every cell) and transit identification.
    needs: ClassVar[PlannerNeeds] = PlannerNeeds(lookahead_radius=math.inf, transit=True)

    def _weight(self, certain: set[tuple[CellId, CellId]], e: tuple[CellId, CellId], hint: EdgeClass | None) -> float:
        if e in certain:
            return 1.0
        if hint is None:
            return self.uncertain_cost
        # A nominal UNCERTAIN counts as doubtful: at soundness "nonlinear" it means that even
        # the nominal model has no certificate with the margin rho, so the cell's own model
        # will most likely not have one either.
        return self.nominal_cost if hint is EdgeClass.CERTAIN else self.absent_cost

    def choose(self, view: SearchView) -> Choice | NoMove:
        """Dijkstra on nominal weights that never plans into a predicted sink (see the class docstring; ``view``: :class:`SearchView`)."""
        g, c = view.graph, view.current
        targets = view.goal.goal_cells(g.nodes)
        # The classes read once: the weights below look at every candidate edge three times.
        certain = set(g.edges(EdgeClass.CERTAIN))
        W = {e: self._weight(certain, e, view.hints.get(e))
             for e in _usable_weights(view) if view.tried_count(e) < self.retries}
        # Plausible: what is certain or nominally not absent.
        Wp = {e: w for e, w in W.items()
              if e in certain or view.hints.get(e) in (None, EdgeClass.CERTAIN)}
        plaus = distances_to(targets, Wp)
        # A cell from which the state is likely to slip into a cell that reaches the goal only
        # over doubtful edges costs `slip_cost` more to enter: settling and identification
        # need the state to stay put, and a slip there is not a planned move.
        risky = {v for v, nbs in view.slips.items()
                 if not view.goal.is_goal(v) and any(u not in plaus and not view.goal.is_goal(u) for u in nbs)}
        if risky and self.slip_cost > 0:
            W = {e: w + (self.slip_cost if e[1] in risky else 0.0) for e, w in W.items()}
            Wp = {e: w + (self.slip_cost if e[1] in risky else 0.0) for e, w in Wp.items()}
            plaus = distances_to(targets, Wp)
        Wc = {e: w for e, w in W.items() if e in certain}
        opt = distances_to(targets, W)
        cert = distances_to(targets, Wc)
        order = {v: k for k, v in enumerate(g.nodes)}
        out = _out_lists(W)
        moves = [v for v in out.get(c, ()) if v in opt]
        if not moves:
            return _no_move(view, "no path to the goal from this cell in the optimistic graph", opt)

        def key(v: CellId) -> tuple[int, float, int]:
            if v in cert and (c, v) in Wc:
                return (0, W[(c, v)] + cert[v], order[v])
            if v in plaus and (c, v) in Wp:
                return (1, W[(c, v)] + plaus[v], order[v])
            return (2, W[(c, v)] + opt[v], order[v])

        n = min(moves, key=key)
        tier = key(n)[0]
        if tier == 0 and cert.get(c, math.inf) < math.inf and W[(c, n)] + cert[n] <= cert[c] + 1e-9:
            return Choice(n, _descend(c, cert, Wc, _out_lists(Wc), n), MoveKind.NAVIGATE, "all-CERTAIN path to the goal")
        if tier <= 1:
            return Choice(n, _descend(c, plaus, Wp, _out_lists(Wp), n), MoveKind.EXPLORE,
                          "cheapest path over CERTAIN and nominally possible edges")
        if self.risk_margin_cost > 0:
            # A risk: of the optimistic ways, prefer the one whose doubtful edges the nominal
            # lookahead calls nearly possible (a margin of -0.01) over clearly impossible (-10).
            Wr = {e: w + (self.risk_margin_cost * max(0.0, -view.hint_margins.get(e, 0.0))
                          if view.hints.get(e) not in (None, EdgeClass.CERTAIN) and g.edge_class(*e) is not EdgeClass.CERTAIN
                          and math.isfinite(view.hint_margins.get(e, 0.0)) else 0.0)
                  for e, w in W.items()}
            optr = distances_to(targets, Wr)
            outr = _out_lists(Wr)
            cand = [v for v in moves if v in optr]
            if cand:
                n = min(cand, key=lambda v: (Wr[(c, v)] + optr[v], order[v]))
                return Choice(n, _descend(c, optr, Wr, outr, n), MoveKind.RISK,
                              "every way to the goal uses an edge the nominal lookahead calls absent")
        return Choice(n, _descend(c, opt, W, out, n), MoveKind.RISK,
                      "every way to the goal uses an edge the nominal lookahead calls absent")


@dataclass(frozen=True)
class InformedPlanner(CautiousPlanner):
    """The cautious ranking, with information before commitment (a return condition).

    :class:`CautiousPlanner` ranks the moves out of the current cell well where the lookahead's
    guesses are right, and commits where they are wrong: its move may enter a cell from which
    nothing certifies a way back, while a cell that could be explored safely would have decided
    the doubtful edges that made the move look good. The rule here, after the return condition
    of safe exploration (a move is safe when a way back is known):

    1. take the cautious move when it is *reversible*: it follows an all-CERTAIN path to the
       goal, or the cell it enters is a goal-connected visited cell or has a way back to one
       over edges that are CERTAIN (own-model or Prop. 1) or that the lookahead expects
       CERTAIN;
    2. otherwise the move is a *commitment*. Before it, explore a reversible cell -- one reached
       over CERTAIN edges through explored cells, with a way back as in 1 -- whose model is
       expected to decide doubtful edges the commitment depends on (the UNCERTAIN edges of the
       planned path, of the cell entered, and of the best path of every other move). Expected
       decisions come from :attr:`SearchView.information` (the cell's own edges by their nominal
       class, the rest by Propositions 1-2 from its nominal model): the reversible cell that
       would decide most is explored first, the nearest among equals;
    3. only when no reversible exploration is expected to decide any of them, commit, labelled
       :attr:`MoveKind.RISK` and logged with the alternatives it beat.

    Rule 2 ends: every exploration identifies a new cell, and a cell once explored is no longer
    a candidate. The expectations rank explorations and never certify anything; the move out of
    the current cell is always over one of its own-model edges, as for every planner.
    """

    kind: PlannerKind = PlannerKind.INFORMED
    #: The cautious planner's needs, and the oracle of expected decisions.
    needs: ClassVar[PlannerNeeds] = PlannerNeeds(lookahead_radius=math.inf, transit=True, information=True)

    def choose(self, view: SearchView) -> Choice | NoMove:
        """The cautious move when reversible, else the most informative reversible exploration, else the commitment (``view``: :class:`SearchView`)."""
        choice = CautiousPlanner.choose(self, view)
        if isinstance(choice, NoMove) or choice.kind is MoveKind.NAVIGATE:
            return choice
        g, c = view.graph, view.current
        targets = view.goal.goal_cells(g.nodes)
        certain = set(g.edges(EdgeClass.CERTAIN))
        W = {e: self._weight(certain, e, view.hints.get(e))
             for e in _usable_weights(view) if view.tried_count(e) < self.retries}
        Wc = {e: 1.0 for e in W if e in certain}
        opt = distances_to(targets, W)
        # Home: the visited cells from which the goal is still reachable. Not the cells with a
        # certified path to the goal: the way to them from an unexplored cell would rest on
        # the lookahead's guess, and a guess that the goal is near is what traps a planner.
        home = {v for v in view.visited if v in opt}
        # A way back: CERTAIN edges, or edges the lookahead expects CERTAIN (with Lipschitz
        # constants of realistic size Prop. 1 rarely certifies an edge out of an unexplored
        # cell, so a certified way back would make every first entry a commitment).
        Wb = {e: 1.0 for e in W if e in certain or view.hints.get(e) is EdgeClass.CERTAIN}
        back = distances_to(home, Wb)
        # The plan commits at its first cell without a way back; information is gathered
        # before the plan gets there (checked on the whole plan, not only on the next move, so
        # an exploration chosen here is still chosen one step later).
        commit = next((k for k, v in enumerate(choice.path)
                       if k > 0 and v not in home and v not in back and not view.goal.is_goal(v)), None)
        if commit is None:
            return choice
        n = choice.path[commit]
        out = _out_lists(W)
        doubtful: set[tuple[CellId, CellId]] = set()

        def note_path(path: tuple[CellId, ...]) -> None:
            doubtful.update(e for e in itertools.pairwise(path) if e not in certain)

        note_path(choice.path)
        doubtful.update((n, t) for t in out.get(n, ()) if (n, t) not in certain)
        # The plan's doubt and its alternatives': a decided alternative can win over the plan.
        alternatives = [v for v in out.get(c, ()) if v in opt and v != choice.next_cell]
        for v in alternatives:
            note_path(_descend(c, opt, W, out, v))
        explored = set(g.explored)
        approach, parent = _frontier_search(c, Wc, _out_lists(Wc), explored)
        reversible = [u for u in approach if u not in explored and u != c and u in back]
        if doubtful and reversible and view.information is not None:
            asked = frozenset(doubtful)
            expected = view.information({u: asked for u in reversible})
            order = {v: k for k, v in enumerate(g.nodes)}
            u = min(reversible, key=lambda v: (-len(expected.get(v, ())), approach[v], order[v]))
            k = len(expected.get(u, ()))
            if k > 0:
                path = [u]
                while path[-1] != c:
                    path.append(parent[path[-1]])
                path.reverse()
                kind = MoveKind.BACKTRACK if len(path) > 2 and path[1] in view.visited else MoveKind.EXPLORE
                why = (f"exploring {u} (a way back) before committing to {n}: its model is expected to decide "
                       f"{k} of the {len(doubtful)} doubtful edges that commitment rests on")
                return Choice(path[1], tuple(path), kind, why)
        if commit > 1:
            return choice  # the commitment lies further on: nothing to gather before it yet
        beaten = ", ".join(str(v) for v in alternatives[:4]) or "none"
        return Choice(n, choice.path, MoveKind.RISK,
                      f"committing to {n}, from which no way back is known or expected ({choice.reason}); no reversible exploration "
                      f"is expected to decide its {len(doubtful)} doubtful edges; other moves: {beaten}")


_FACTORIES: dict[PlannerKind, Callable[[], Planner]] = {
    PlannerKind.PAPER: PaperPlanner,
    PlannerKind.RECOVERABLE: RecoverablePlanner,
    PlannerKind.CAUTIOUS: CautiousPlanner,
    PlannerKind.INFORMED: InformedPlanner,
}


def make_planner(kind: str | PlannerKind) -> Planner:
    """The planner named ``kind`` (a :class:`PlannerKind` or its value: ``"paper"``, ``"cautious"``, ``"informed"``, ``"recoverable"``)."""
    try:
        k = kind if isinstance(kind, PlannerKind) else PlannerKind(kind)
    except ValueError as e:
        allowed = ", ".join(repr(m.value) for m in PlannerKind)
        raise GraphError(f"planner: expected one of {allowed}, got {kind!r}") from e
    return _FACTORIES[k]()
