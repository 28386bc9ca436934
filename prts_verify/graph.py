"""The predictive reachability-guaranteed graph :math:`G_s = (V_s, E_s, w_s)` (paper Sec. IV-B).

Nodes are cells, edges are the candidate edges ``s -> t`` between cells that share a facet.
Each candidate edge carries the :class:`~prts_verify.verdict.EdgeVerdict` of the reach module
(from the identified model of an explored source, or predicted through Propositions 1-2 from
an explored reference), stored as it is, stamped with its reference and iteration. The graph
combines the verdicts of several references (:func:`prts_verify.verdict.combine`), keeps a
record of every flip and conflict, assigns the weights of the paper (constant or ``T0`` for
certain edges, eq. (unknown weight) for uncertain ones) and finds shortest paths by Dijkstra.

This module knows no polytopes: cell ids are opaque hashables (int tuples for grids, ints
for general partitions) and geometry enters only as the cell centres (for the distance
:math:`d` of eq. (unknown weight)) and one cell width (its floor).

Why one module of about 650 lines: the edge store, the combination of references, the flip and
conflict records, the weights and the searches all read and write the same per-edge table;
split, every part would reach into another's private state.
"""

from __future__ import annotations

import enum
import heapq
import html
import itertools
import json
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from prts_verify.cells import cell_to_json
from prts_verify.errors import DimensionError, GraphError, NonFiniteError
from prts_verify.verdict import CellId, Combination, Combine, EdgeClass, EdgeVerdict, combine

__all__ = [
    "CellId",
    "CertainWeight",
    "Combine",
    "Conflict",
    "EdgeClass",
    "EdgeVerdict",
    "Flip",
    "GraphError",
    "PredictiveGraph",
]


class CertainWeight(enum.Enum):
    """Weight of a CERTAIN edge: ``CONSTANT`` 1 (the paper's experiment) or its ``T0`` bound."""

    CONSTANT = "constant"
    T0 = "t0"


@dataclass(frozen=True)
class Flip:
    """An own-model verdict that reversed a CERTAIN/ABSENT prediction (identification error)."""

    edge: tuple[CellId, CellId]
    old: EdgeVerdict
    new: EdgeVerdict
    iteration: int


@dataclass(frozen=True)
class Conflict:
    """Two references that proved opposite verdicts (CERTAIN and ABSENT) for one edge.

    Every reference's verdict is sound relative to its own model, so a conflict means a model
    (or a bound, or the code) is wrong: the edge is held UNCERTAIN until its source is explored.
    """

    edge: tuple[CellId, CellId]
    certain: EdgeVerdict
    absent: EdgeVerdict
    iteration: int


_UNDECIDED = EdgeVerdict.bare(EdgeClass.UNCERTAIN)


def _coerce_enum(enum_type: type[enum.Enum], value: object, name: str) -> Any:
    if isinstance(value, enum_type):
        return value
    try:
        return enum_type(value)
    except ValueError as e:
        allowed = ", ".join(repr(m.value) for m in enum_type)
        raise GraphError(f"{name}: expected one of {allowed}, got {value!r}") from e


def _positive_finite(value: object, name: str) -> float:
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as e:
        raise GraphError(f"{name}: expected a positive number, got {value!r}") from e
    if not math.isfinite(v):
        raise NonFiniteError(f"{name}: expected a finite number, got {v!r}")
    if v <= 0:
        raise GraphError(f"{name}: expected a positive number, got {v!r}")
    return v


class PredictiveGraph:
    """The predictive reachability-guaranteed graph (paper Sec. IV-B, Algorithm 1 "Update G_s").

    .. math::

        w_u = \\gamma\\, \\bar w_e\\, \\frac{1}{\\#V_{explored}}
              \\sum_{i=1}^{\\#V_{explored}} \\frac{1}{\\max(d(P_t, P^i_{explored}),\\ \\delta)}

    Parameters
    ----------
    candidate_edges : iterable of (s, t)
        Ordered pairs of cells sharing a facet (docs/specification.md#edges); extra items of a tuple (such as
        the facet index of ``Partition.candidate_edges()``) are ignored. Their order fixes the
        adjacency order used for tie-breaking.
    centers : dict[CellId, array_like]
        The centre of every cell (its linearization point ``x_e``), all of one dimension.
        The key order is the node order.
    cell_width : float
        :math:`\\delta`, the floor of the distance ``d`` (docs/specification.md#erratum-7), e.g. the smallest
        side of a grid cell.
    certain_weight : {"constant", "t0"}
        Weight of CERTAIN edges: 1, as in the paper's experiment, or the edge's ``T0`` bound
        (then every CERTAIN verdict must carry ``t0``).
    gamma : float
        :math:`\\gamma > 0` of eq. (unknown weight).
    w_bar_default : float
        :math:`\\bar w_e` before any CERTAIN edge exists (docs/specification.md#erratum-7).
    combine : {"all", "latest"}
        See :class:`Combine`.

    Raises
    ------
    GraphError
        Self-loops, edges between unknown cells, duplicate edges, bad options.
    DimensionError, NonFiniteError
        Centres of different or zero dimension, non-finite centres.

    Notes
    -----
    Paper: Sec. IV-B, eq. (unknown weight), Algorithm 1.

    *Distances.* ``d`` is the Euclidean distance between cell centres, as the paper defines it.
    It is 0 when the target ``t`` is itself explored (about a quarter of the uncertain edges in
    the paper's example), which would make the weight infinite; it is floored at one cell width
    ``delta``, the distance scale of adjacent cells (docs/specification.md#erratum-7).

    *Mean of inverse distances.* The formula averages ``1/d`` over ``V_explored``, so uncertain
    edges whose target lies *near* explored cells are the *expensive* ones; the planner is
    pushed towards targets far from known dynamics. Since ``w_u`` scales with ``gamma`` while
    certain weights do not, a *smaller* ``gamma`` makes uncertain edges cheaper, i.e. makes the
    planner explore more -- the paper's sentence after eq. (unknown weight) says the opposite
    (docs/specification.md#erratum-7).

    *bar w_e* is the mean weight of the CERTAIN edges currently in the graph (1 for constant
    weights), ``w_bar_default`` while there is none.

    *No explored cell.* The mean over an empty ``V_explored`` is undefined; every uncertain edge
    then gets the cap ``gamma * w_bar_e / delta``, so paths minimise the hop count. Algorithm 1
    explores the start cell before the first update, so this case does not arise in a mission.

    *Combining.* The own-model verdict of an explored source always wins over predictions. An
    own-model verdict that reverses a CERTAIN/ABSENT class (either way) is recorded in
    :attr:`flips`: possible with identified models, whose identification error the sound
    verdicts do not cover. Two predictions proving CERTAIN and ABSENT for one edge (in either
    combine mode) are recorded in :attr:`conflicts`, and the edge is held UNCERTAIN -- the
    planner must not rely on either verdict -- until the own model of its source decides it.
    Under ``combine="all"`` a CERTAIN edge proved by several references keeps the verdict
    with the smallest ``t0`` (any certificate serves, the fastest is the best weight), ties
    to the earliest. The rule is :func:`prts_verify.verdict.combine`, the one
    ``reach.predict.combine_verdicts`` uses too.

    Examples
    --------
    >>> g = PredictiveGraph([(0, 1), (1, 2), (0, 2)], {0: [0.0], 1: [1.0], 2: [2.0]}, cell_width=1.0)
    >>> g.update_own(0, {1: EdgeClass.CERTAIN, 2: EdgeClass.ABSENT})
    >>> g.shortest_path(0, 2)
    [0, 1, 2]
    >>> g.counts()
    {'CERTAIN': 1, 'UNCERTAIN': 1, 'ABSENT': 1}
    """

    def __init__(
        self,
        candidate_edges: Iterable[tuple[CellId, CellId]],
        centers: Mapping[CellId, Any],
        *,
        cell_width: float,
        certain_weight: str | CertainWeight = "constant",
        gamma: float = 100.0,
        w_bar_default: float = 1.0,
        combine: str | Combine = "all",
    ) -> None:
        self._certain_weight: CertainWeight = _coerce_enum(CertainWeight, certain_weight, "certain_weight")
        self._combine: Combine = _coerce_enum(Combine, combine, "combine")
        self._gamma = _positive_finite(gamma, "gamma")
        self._w_bar_default = _positive_finite(w_bar_default, "w_bar_default")
        self._cell_width = _positive_finite(cell_width, "cell_width")

        if not isinstance(centers, Mapping) or not centers:
            raise GraphError("centers: expected a non-empty mapping cell id -> centre")
        self._nodes: tuple[CellId, ...] = tuple(centers)
        self._index: dict[CellId, int] = {c: k for k, c in enumerate(self._nodes)}
        try:
            rows = [np.asarray(centers[c], dtype=np.float64) for c in self._nodes]
        except (TypeError, ValueError) as e:
            raise DimensionError(f"centers: expected numeric vectors ({e})") from e
        shapes = {r.shape for r in rows}
        if len(shapes) != 1 or len(next(iter(shapes))) != 1 or next(iter(shapes))[0] == 0:
            raise DimensionError(
                f"centers: expected vectors of one non-zero length, got shapes {sorted(shapes)}"
            )
        self._centers = np.stack(rows)
        self._centers.setflags(write=False)
        if not np.all(np.isfinite(self._centers)):
            raise NonFiniteError("centers: expected finite coordinates")

        self._edges: list[tuple[CellId, CellId]] = []
        self._out: dict[CellId, list[CellId]] = {c: [] for c in self._nodes}
        for item in candidate_edges:
            try:
                s, t = item[0], item[1]
            except (TypeError, IndexError, KeyError) as e:
                raise GraphError(f"candidate_edges: expected (s, t) pairs, got {item!r}") from e
            for c, role in ((s, "source"), (t, "target")):
                if c not in self._index:
                    raise GraphError(f"candidate edge {s!r} -> {t!r}: {role} {c!r} is not a cell of centers")
            if s == t:
                raise GraphError(f"candidate edge {s!r} -> {t!r}: self-loop")
            if t in self._out[s]:
                raise GraphError(f"candidate edge {s!r} -> {t!r}: listed twice")
            self._edges.append((s, t))
            self._out[s].append(t)
        self._edge_set = set(self._edges)

        self._explored: list[CellId] = []
        self._info: dict[tuple[CellId, CellId], EdgeVerdict] = {e: _UNDECIDED for e in self._edges}
        self._own: dict[tuple[CellId, CellId], EdgeVerdict] = {}
        # Every prediction ever received per edge, one per reference (a re-identified
        # reference replaces its earlier verdict), in arrival order.
        self._pred: dict[tuple[CellId, CellId], dict[CellId, EdgeVerdict]] = {}
        self._flips: list[Flip] = []
        self._conflicts: list[Conflict] = []
        self._weights: dict[tuple[CellId, CellId], float] | None = None

    # ------------------------------------------------------------------ read-only views
    @property
    def nodes(self) -> tuple[CellId, ...]:
        """All cells, in the order of ``centers``."""
        return self._nodes

    @property
    def candidate_edges(self) -> tuple[tuple[CellId, CellId], ...]:
        """All candidate edges, in the order given."""
        return tuple(self._edges)

    @property
    def explored(self) -> tuple[CellId, ...]:
        """:math:`V_{explored}`, in the order the cells were explored."""
        return tuple(self._explored)

    @property
    def iteration(self) -> int:
        """The number of explored cells (the iteration count of Algorithm 1)."""
        return len(self._explored)

    @property
    def flips(self) -> tuple[Flip, ...]:
        """Own-model verdicts that reversed a CERTAIN/ABSENT class, in order."""
        return tuple(self._flips)

    @property
    def conflicts(self) -> tuple[Conflict, ...]:
        """Predictions proving opposite verdicts for one edge, in order (each is a bug to report)."""
        return tuple(self._conflicts)

    @property
    def gamma(self) -> float:
        """The ``gamma`` of the uncertain-edge weight (eq. (unknown weight))."""
        return self._gamma

    def edge_info(self, s: CellId, t: CellId) -> EdgeVerdict:
        """The current verdict on ``s -> t`` (its ``reason`` says where it comes from)."""
        return self._info[self._check_edge(s, t)]

    def edge_class(self, s: CellId, t: CellId) -> EdgeClass:
        """The current class of ``s -> t``."""
        return self.edge_info(s, t).edge_class

    def edges(self, edge_class: EdgeClass | None = None) -> list[tuple[CellId, CellId]]:
        """Candidate edges (of one class if given), in candidate order.

        Parameters
        ----------
        edge_class : EdgeClass, optional
            Keep only the edges of this class (CERTAIN: edges of the graph, Prop. 1; ABSENT:
            non-edges, Prop. 2; UNCERTAIN: neither proved, weighted by eq. (unknown weight));
            None gives every candidate edge.
        """
        if edge_class is None:
            return list(self._edges)
        return [e for e in self._edges if self._info[e].edge_class is edge_class]

    def counts(self) -> dict[str, int]:
        """Number of candidate edges per class, keyed by class name (``"CERTAIN"``, ...)."""
        out = {c.name: 0 for c in EdgeClass}
        for info in self._info.values():
            out[info.edge_class.name] += 1
        return out

    def snapshot(self) -> dict[str, str]:
        """Plain JSON-able ``{"[s, t]": class name}`` of every candidate edge (cell ids as lists)."""
        keys = self.__dict__.get("_snapshot_keys")
        if keys is None:  # a mission logs one snapshot per iteration: encode the edges once
            keys = self.__dict__["_snapshot_keys"] = [json.dumps([cell_to_json(s), cell_to_json(t)]) for s, t in self._edges]
        info = self._info
        return {k: info[e].edge_class.name for k, e in zip(keys, self._edges)}

    # ------------------------------------------------------------------ updates
    def mark_explored(self, cell: CellId) -> None:
        """Append ``cell`` to :math:`V_{explored}` (its dynamics have been identified); idempotent."""
        self._check_cell(cell, "cell")
        if cell not in self._explored:
            self._explored.append(cell)
            self._weights = None

    def update_own(
        self, cell: CellId, verdicts: Mapping[CellId, Any], *, iteration: int | None = None
    ) -> None:
        """Record the verdicts on ``cell -> t`` from the identified model of ``cell`` itself.

        Marks ``cell`` explored. The own-model verdict overrides every prediction; a reversal
        of a CERTAIN/ABSENT class is recorded in :attr:`flips`.

        Parameters
        ----------
        cell : CellId
            The explored source cell.
        verdicts : mapping t -> EdgeVerdict or EdgeClass
            The reach module's :class:`EdgeVerdict` on ``cell -> t`` (its ``source``/``target``
            either ``None`` or this edge), or a bare :class:`EdgeClass`
            (:meth:`EdgeVerdict.bare`). Stored with ``reference=cell``, the iteration and, if
            it has none, the reason ``"own model"``.
        iteration : int, optional
            Stamped on the verdicts; defaults to :attr:`iteration` after marking ``cell``.

        Raises
        ------
        GraphError
            Unknown cell, ``cell -> t`` not a candidate edge, malformed verdict, or a CERTAIN
            verdict without a finite ``t0 >= 0`` when ``certain_weight="t0"``.
        """
        self._check_cell(cell, "cell")
        # the iteration after marking ``cell``: validation comes first (all or nothing)
        it = self.iteration + (cell not in self._explored) if iteration is None else int(iteration)
        edges = self._parse(cell, verdicts, default_reason="own model", reference=cell, iteration=it)
        self.mark_explored(cell)
        for e, info in edges:
            old = self._info[e]
            self._own[e] = info
            if old.edge_class.contradicts(info.edge_class):
                self._flips.append(Flip(edge=e, old=old, new=info, iteration=it))
            self._info[e] = info
        self._weights = None

    def update_predicted(
        self,
        source: CellId,
        reference: CellId,
        verdicts: Mapping[CellId, Any],
        *,
        iteration: int | None = None,
    ) -> None:
        """Record the predictions on ``source -> t`` from the model of the explored ``reference``.

        Parameters
        ----------
        source : CellId
            The (usually unexplored) source cell; if it is explored, its own verdict stays in
            force and the prediction is only kept for the record.
        reference : CellId
            An explored cell other than ``source`` (Prop. 1-2 roles, docs/specification.md#erratum-6).
        verdicts : mapping t -> EdgeVerdict or EdgeClass
            As in :meth:`update_own`, stored with ``reference``; the default reason reads
            ``"Prop. 1/2 from r"``.
        iteration : int, optional
            Stamped on the verdicts; defaults to :attr:`iteration`.

        Raises
        ------
        GraphError
            Unknown cells, ``reference`` not explored or equal to ``source``, ``source -> t``
            not a candidate edge, malformed verdict, missing ``t0`` (see :meth:`update_own`).
        """
        self._check_cell(source, "source")
        self._check_cell(reference, "reference")
        if reference == source:
            raise GraphError(f"update_predicted: reference {reference!r} equals the source; use update_own")
        if reference not in self._explored:
            raise GraphError(
                f"update_predicted: reference {reference!r} is not explored (its model is unknown)"
            )
        it = self.iteration if iteration is None else int(iteration)
        edges = self._parse(source, verdicts, default_reason=None, reference=reference, iteration=it)
        for e, info in edges:
            preds = self._pred.setdefault(e, {})
            preds.pop(reference, None)  # re-insert so arrival order is kept for LATEST
            preds[reference] = info
            combined = combine(tuple(preds.values()), self._combine)
            self._record_conflicts(e, info, combined, it)
            if e not in self._own:
                self._info[e] = combined.verdict
        self._weights = None

    # ------------------------------------------------------------------ weights and paths
    def w_bar(self) -> float:
        """:math:`\\bar w_e`: the mean weight of the CERTAIN edges, ``w_bar_default`` if none."""
        ws = [
            self._certain_w(self._info[e])
            for e in self._edges
            if self._info[e].edge_class is EdgeClass.CERTAIN
        ]
        return float(np.mean(ws)) if ws else self._w_bar_default

    def weight(self, s: CellId, t: CellId) -> float:
        """Weight of ``s -> t``: constant/``T0`` if CERTAIN, :math:`w_u` if UNCERTAIN, ``inf`` if ABSENT."""
        self._check_edge(s, t)
        return self._all_weights()[(s, t)]

    def edge_weights(self) -> Mapping[tuple[CellId, CellId], float]:
        """Every candidate edge's weight (as :meth:`weight`), one mapping for searches over many edges.

        A read-only view of the cache: it is recomputed after any update, never edited in place.
        """
        from types import MappingProxyType

        return MappingProxyType(self._all_weights())

    def uncertain_weight(self, t: CellId) -> float:
        """:math:`w_u` of an uncertain edge into ``t`` (paper eq. (unknown weight), floored ``d``)."""
        self._check_cell(t, "t")
        return self._uncertain_weights(self.w_bar())[self._index[t]]

    def shortest_path(
        self, start: CellId, target: CellId, *, avoid: Iterable[tuple[CellId, CellId]] = ()
    ) -> list[CellId] | None:
        """Shortest path ``start -> ... -> target`` by Dijkstra, never through ABSENT edges.

        ``avoid`` lists further edges not to use (the planner's record of edges that failed
        in the world repeatedly); it changes no edge's class.

        Returns
        -------
        list of CellId or None
            The cells of the path including both ends (``[start]`` when they coincide), or
            ``None`` when the target is unreachable.

        Notes
        -----
        Deterministic tie-breaking: the priority queue orders nodes by (distance, position in
        ``centers``), and a node's predecessor changes only on a strictly shorter distance, so
        among paths of equal (float) length the one found first in that order wins. Weights
        are non-negative by construction, which Dijkstra needs.
        """
        self._check_cell(start, "start")
        self._check_cell(target, "target")
        weights = self._all_weights()
        banned = set(avoid)
        dist: dict[CellId, float] = {start: 0.0}
        pred: dict[CellId, CellId] = {}
        done: set[CellId] = set()
        heap: list[tuple[float, int, CellId]] = [(0.0, self._index[start], start)]
        while heap:
            d, _, u = heapq.heappop(heap)
            if u in done:
                continue
            done.add(u)
            if u == target:
                break
            for v in self._out[u]:
                w = weights[(u, v)]
                if v in done or math.isinf(w) or (u, v) in banned:
                    continue
                nd = d + w
                if nd < dist.get(v, math.inf):
                    dist[v] = nd
                    pred[v] = u
                    heapq.heappush(heap, (nd, self._index[v], v))
        if target not in done:
            return None
        path = [target]
        while path[-1] != start:
            path.append(pred[path[-1]])
        return path[::-1]

    def path_weight(self, path: Iterable[CellId]) -> float:
        """Sum of the edge weights along ``path`` (``inf`` if it uses an ABSENT edge)."""
        p = list(path)
        return float(sum(self.weight(a, b) for a, b in itertools.pairwise(p)))

    def to_networkx(self, *, include_absent: bool = False) -> Any:
        """The graph as a ``networkx.DiGraph``.

        Nodes carry ``center``; edges carry ``edge_class`` (class name), ``weight`` and
        ``provenance`` (the verdict's ``reason``). ABSENT edges are left out unless
        ``include_absent`` (then with weight ``inf``), so networkx path functions never use them.
        """
        import networkx as nx  # only here: the graph itself needs no networkx

        G = nx.DiGraph()
        for c in self._nodes:
            G.add_node(c, center=self._centers[self._index[c]])
        weights = self._all_weights()
        for e in self._edges:
            info = self._info[e]
            if info.edge_class is EdgeClass.ABSENT and not include_absent:
                continue
            G.add_edge(*e, edge_class=info.edge_class.name, weight=weights[e], provenance=info.reason)
        return G

    # ------------------------------------------------------------------ display
    def __repr__(self) -> str:
        c = self.counts()
        return (
            f"PredictiveGraph({len(self._nodes)} cells, {len(self._edges)} candidate edges: "
            f"{c['CERTAIN']} certain, {c['UNCERTAIN']} uncertain, {c['ABSENT']} absent; "
            f"{len(self._explored)} explored, {len(self._flips)} flips, {len(self._conflicts)} conflicts; "
            f"gamma={self._gamma:g}, certain_weight={self._certain_weight.value!r}, "
            f"combine={self._combine.value!r})"
        )

    def _repr_html_(self) -> str:
        c = self.counts()
        rows = [
            ("cells", len(self._nodes)),
            ("candidate edges", len(self._edges)),
            ("certain", c["CERTAIN"]),
            ("uncertain", c["UNCERTAIN"]),
            ("absent", c["ABSENT"]),
            ("explored", len(self._explored)),
            ("flips", len(self._flips)),
            ("conflicts", len(self._conflicts)),
            ("gamma", f"{self._gamma:g}"),
            ("certain weight", self._certain_weight.value),
            ("combine", self._combine.value),
        ]
        body = "".join(f"<tr><td>{html.escape(k)}</td><td>{html.escape(str(v))}</td></tr>" for k, v in rows)
        return f"<table><caption>PredictiveGraph</caption>{body}</table>"

    # ------------------------------------------------------------------ internals
    def _check_cell(self, cell: CellId, name: str) -> None:
        try:
            known = cell in self._index
        except TypeError as e:
            raise GraphError(f"{name}: {cell!r} is not a hashable cell id") from e
        if not known:
            raise GraphError(f"{name}: {cell!r} is not a cell of the graph")

    def _check_edge(self, s: CellId, t: CellId) -> tuple[CellId, CellId]:
        self._check_cell(s, "s")
        self._check_cell(t, "t")
        if (s, t) not in self._edge_set:
            raise GraphError(f"{s!r} -> {t!r} is not a candidate edge")
        return (s, t)

    def _parse(
        self,
        source: CellId,
        verdicts: Mapping[CellId, Any],
        *,
        default_reason: str | None,
        reference: CellId,
        iteration: int,
    ) -> list[tuple[tuple[CellId, CellId], EdgeVerdict]]:
        """Validate all verdicts before touching any state (an update is all or nothing)."""
        if not isinstance(verdicts, Mapping):
            raise GraphError(f"verdicts: expected a mapping target -> verdict, got {type(verdicts).__name__}")
        out = []
        for t, v in verdicts.items():
            self._check_cell(t, "target")
            if (source, t) not in self._edge_set:
                raise GraphError(f"verdict for {source!r} -> {t!r}: not a candidate edge")
            out.append(((source, t), self._stamp(v, default_reason, reference, iteration, (source, t))))
        return out

    def _stamp(
        self,
        v: EdgeVerdict | EdgeClass,
        default_reason: str | None,
        reference: CellId,
        iteration: int,
        edge: tuple[CellId, CellId],
    ) -> EdgeVerdict:
        """The verdict as the graph stores it: on ``edge``, from ``reference``, at ``iteration``."""
        where = f"verdict for {edge[0]!r} -> {edge[1]!r}"
        if isinstance(v, EdgeClass):
            v = EdgeVerdict.bare(v)
        elif not isinstance(v, EdgeVerdict):
            raise GraphError(f"{where}: expected an EdgeVerdict or a bare EdgeClass (its edge_class), got {v!r}")
        if not isinstance(v.edge_class, EdgeClass):
            raise GraphError(f"{where}: edge_class must be an EdgeClass, got {v.edge_class!r}")
        if v.source is not None and (v.source, v.target) != edge:
            raise GraphError(f"{where}: the verdict is on {v.source!r} -> {v.target!r}")
        cls, t0, reason = v.edge_class, v.t0, v.reason
        if t0 is not None:
            t0 = float(t0)
            if not (math.isfinite(t0) and t0 >= 0):
                raise GraphError(f"{where}: t0 must be finite and >= 0, got {t0!r}")
        if self._certain_weight is CertainWeight.T0 and cls is EdgeClass.CERTAIN and t0 is None:
            raise GraphError(f"{where}: certain_weight='t0' needs a t0 bound on every CERTAIN verdict")
        if not reason or reason == "none":
            if default_reason is not None:
                reason = default_reason
            elif cls is EdgeClass.CERTAIN:
                reason = f"Prop. 1 from {reference!r}"
            elif cls is EdgeClass.ABSENT:
                reason = f"Prop. 2 from {reference!r}"
            else:
                reason = f"undecided from {reference!r}"
        return v.replace(source=edge[0], target=edge[1], reason=str(reason), reference=reference,
                         margin=float(v.margin), t0=t0, iteration=iteration)

    def _record_conflicts(self, e: tuple[CellId, CellId], new: EdgeVerdict, combined: Combination, it: int) -> None:
        """Record one :class:`Conflict` per earlier reference that proved the opposite of ``new``."""
        if new.edge_class is EdgeClass.CERTAIN:
            for old in combined.absent:
                self._conflicts.append(Conflict(edge=e, certain=new, absent=old, iteration=it))
        elif new.edge_class is EdgeClass.ABSENT:
            for old in combined.certain:
                self._conflicts.append(Conflict(edge=e, certain=old, absent=new, iteration=it))

    def _certain_w(self, info: EdgeVerdict) -> float:
        if self._certain_weight is CertainWeight.CONSTANT:
            return 1.0
        # _stamp guarantees t0 on CERTAIN verdicts in this mode.
        return float(info.t0)  # type: ignore[arg-type]

    def _uncertain_weights(self, w_bar: float) -> np.ndarray:
        """:math:`w_u` for every possible target cell, vectorized over cells."""
        if not self._explored:
            return np.full(len(self._nodes), self._gamma * w_bar / self._cell_width)
        ex = self._centers[[self._index[c] for c in self._explored]]
        d = np.linalg.norm(self._centers[:, None, :] - ex[None, :, :], axis=-1)
        inv = 1.0 / np.maximum(d, self._cell_width)
        return self._gamma * w_bar * inv.mean(axis=1)

    def _all_weights(self) -> dict[tuple[CellId, CellId], float]:
        if self._weights is None:
            w_bar = self.w_bar()
            wu = self._uncertain_weights(w_bar)
            out: dict[tuple[CellId, CellId], float] = {}
            for e in self._edges:
                info = self._info[e]
                if info.edge_class is EdgeClass.CERTAIN:
                    out[e] = self._certain_w(info)
                elif info.edge_class is EdgeClass.ABSENT:
                    out[e] = math.inf
                else:
                    out[e] = float(wu[self._index[e[1]]])
            self._weights = out
        return self._weights
