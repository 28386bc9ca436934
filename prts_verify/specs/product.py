"""Reachability on the product of a cell graph with a specification's automaton.

The product has a node ``(cell, q)`` per cell and automaton state; an edge ``(s, q) -> (t, q')``
for every cell edge ``s -> t`` with ``q' = delta(q, L(t))``, weighted like the cell edge. An
accepting run of the mission is a path to a node whose ``q`` is accepting. Used to report
honestly whether a specification can be met at all on a partition (every facet edge allowed:
:func:`accepting_run` on ``partition.candidate_edges()``) or on the current predictive graph
(its optimistic weights, ABSENT edges left out).
"""

from __future__ import annotations

import heapq
import math
from collections import deque
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from prts_verify.cells import CellId
from prts_verify.specs.labels import Specification

__all__ = ["ProductRun", "accepting_distances", "accepting_run"]



@dataclass(frozen=True)
class ProductRun:
    """A cheapest accepting run in the product: the cells and the automaton state after each."""

    cells: tuple[CellId, ...]
    states: tuple[int, ...]
    weight: float


def accepting_run(
    spec: Specification,
    start: CellId,
    edges: Mapping[tuple[CellId, CellId], float] | Iterable[tuple[CellId, CellId]],
    *,
    q: int | None = None,
) -> ProductRun | None:
    """Dijkstra on the product from ``start`` to an accepting automaton state.

    .. math:: (s, q) \\to (t, \\delta(q, L(t))) \\quad \\text{for every edge } s \\to t

    Parameters
    ----------
    spec : Specification
    start : cell id
        The cell the state is in.
    edges : mapping (s, t) -> weight, or iterable of (s, t) or (s, t, facet)
        The cell graph (an iterable weighs every edge 1; infinite weights are left out).
    q : int, optional
        The automaton state *after* ``start`` was entered; default: the start cell is the
        first letter of the trace (``delta(q_0, L(start))``).

    Returns
    -------
    ProductRun or None
        ``None`` when no accepting run exists in this graph.
    """
    A = spec.automaton
    # Partition edges carry the facet index as a third entry: only the pair matters here.
    W = dict(edges) if isinstance(edges, Mapping) else {(e[0], e[1]): 1.0 for e in edges}
    out: dict[CellId, list[tuple[CellId, float]]] = {}
    for (s, t), w in W.items():
        if not math.isinf(w):
            out.setdefault(s, []).append((t, w))
    letter: dict[CellId, int] = {}

    def idx(c: CellId) -> int:
        if c not in letter:
            letter[c] = spec.letter_index(c)
        return letter[c]

    q0 = A.delta[A.initial][idx(start)] if q is None else q
    src = (start, q0)
    best = {src: 0.0}
    parent: dict[tuple[CellId, int], tuple[CellId, int]] = {}
    heap: list[tuple[float, int, tuple[CellId, int]]] = [(0.0, 0, src)]
    counter = 0
    done: set[tuple[CellId, int]] = set()
    while heap:
        d, _, node = heapq.heappop(heap)
        if node in done:
            continue
        done.add(node)
        if node[1] in A.accepting:
            path = [node]
            while path[-1] in parent:
                path.append(parent[path[-1]])
            path.reverse()
            return ProductRun(tuple(c for c, _ in path), tuple(s for _, s in path), d)
        c, qc = node
        for t, w in out.get(c, ()):
            nxt = (t, A.delta[qc][idx(t)])
            nd = d + w
            if nd < best.get(nxt, math.inf):
                best[nxt] = nd
                parent[nxt] = node
                counter += 1
                heapq.heappush(heap, (nd, counter, nxt))
    return None


def accepting_distances(
    spec: Specification,
    edges: Mapping[tuple[CellId, CellId], float] | Iterable[tuple[CellId, CellId]],
    cells: Iterable[CellId] = (),
) -> dict[tuple[CellId, int], int]:
    """Fewest moves from every product node ``(cell, q)`` to an accepting one (one backward search).

    .. math:: d(s, q) = \\min_{s \\to t} 1 + d(t, \\delta(q, L(t))), \\qquad d(c, q) = 0 \\text{ for } q \\in F

    Parameters
    ----------
    spec : Specification
    edges : mapping (s, t) -> weight, or iterable of (s, t) or (s, t, facet)
        The cell graph; weights are ignored except that infinite ones are left out.
    cells : iterable of cell ids, optional
        Cells to include besides the edges' endpoints (an isolated accepting cell).

    Returns
    -------
    dict
        ``(cell, q) -> moves``; a node from which no accepting run exists is absent. A start
        cell ``c`` of a fresh trace has an accepting run exactly when
        ``(c, delta(q_0, L(c)))`` is a key (:func:`accepting_run` finds the run itself).
    """
    A = spec.automaton
    W = dict(edges) if isinstance(edges, Mapping) else {(e[0], e[1]): 1.0 for e in edges}
    into: dict[CellId, list[CellId]] = {}
    nodes = set(cells)
    for (s, t), w in W.items():
        nodes.update((s, t))
        if not math.isinf(w):
            into.setdefault(t, []).append(s)
    states = range(len(A.delta))
    # The predecessors of (t, q') are (s, q) with s -> t and delta(q, L(t)) = q': invert delta
    # per letter once, not per node.
    inverse: dict[int, dict[int, list[int]]] = {}
    dist = {(c, q): 0 for c in nodes for q in A.accepting}
    queue = deque(dist)
    while queue:
        t, q2 = queue.popleft()
        a = spec.letter_index(t)
        if a not in inverse:
            inv: dict[int, list[int]] = {}
            for q in states:
                inv.setdefault(A.delta[q][a], []).append(q)
            inverse[a] = inv
        for q in inverse[a].get(q2, ()):
            for s in into.get(t, ()):
                if (s, q) not in dist:
                    dist[(s, q)] = dist[(t, q2)] + 1
                    queue.append((s, q))
    return dist
