"""The (start, target) pairs of a mission sweep, drawn from the ground truth.

Pairs are drawn so that the target is reachable in the ground-truth graph *at the sweep's
soundness level* (the CERTAIN edges under the true centre linearizations,
:func:`prts_verify.planning.worlds.true_ground_truth`, with the nonlinear margin at
``"nonlinear"``): a mission that fails there fails because of the method, not because no
certified path exists. Start and target states are random points in the inner half of their
cells. ``"detour"`` pairs are those whose shortest ground-truth path is at least
``DETOUR_EXTRA`` hops longer than the straight (Manhattan) one.

Under a specification (:func:`sweep_specification`) pairs are drawn among those from which an
accepting run exists in the product of the ground truth with the automaton, and
``pairs_kind="starts"`` keeps the file's target and draws the start cells only.
"""

from __future__ import annotations

import enum
from typing import Any

import numpy as np

from prts_verify.errors import DimensionError

__all__ = ["DETOUR_EXTRA", "PairsKind", "choose_pairs", "reachable_pairs", "sweep_specification"]


class PairsKind(enum.Enum):
    """Which (start, target) pairs a sweep draws: any reachable pair, detour pairs only
    (docs/specification.md#detour-pairs), or start cells only, toward the problem's own target."""

    RANDOM = "random"
    DETOUR = "detour"
    STARTS = "starts"  # the problem's own target; start cells with an accepting run in the ground truth


DETOUR_EXTRA = 4
"""A detour pair's shortest ground-truth path has at least Manhattan distance + this many moves."""


def _manhattan(s: Any, t: Any) -> int:
    if isinstance(s, tuple) and isinstance(t, tuple):
        return int(sum(abs(a - b) for a, b in zip(s, t)))
    return 1


def reachable_pairs(problem: Any, edges: list, *, kind: str | PairsKind = "random") -> list[tuple[Any, Any, int]]:
    """Every (start cell, target cell, ground-truth hops) with the target reachable, in cell order.

    ``kind="detour"`` keeps the detour pairs: hops >= Manhattan distance + :data:`DETOUR_EXTRA`.

    Parameters
    ----------
    problem : Problem
        The problem whose partition the pairs are cells of.
    edges : list
        The ground-truth edges ``(source, target)``.
    """
    from prts_verify.cells import hop_distances

    k = kind if isinstance(kind, PairsKind) else PairsKind(kind)
    edges = list(edges)
    order = {c: i for i, c in enumerate(problem.partition.cells)}
    out = []
    for s in problem.partition.cells:
        for t, h in sorted(hop_distances(edges, [s]).items(), key=lambda kv: order[kv[0]]):
            if t == s:
                continue
            if k is PairsKind.DETOUR and h < _manhattan(s, t) + DETOUR_EXTRA:
                continue
            out.append((s, t, int(h)))
    return out


def sweep_specification(problem: Any, formula: str | None = None) -> Any:
    """The formula a sweep's missions run under: ``formula`` over the problem's labels, or its own.

    Returns
    -------
    Specification or None
        ``None`` for a problem without ``[specification]`` and no ``formula`` (``F target``,
        the loop's default goal).

    Raises
    ------
    ProblemFileError
        ``formula`` does not parse or names a label the problem does not declare.
    """
    if formula is None:
        spec = getattr(problem, "specification", None)
        return spec if spec is not None and spec.explicit else None
    from prts_verify.specs.labels import parse_specification

    target = problem.mission.target if problem.mission is not None else None
    return parse_specification(problem.raw.get("labels", {}), {"formula": formula}, problem.partition, target)


def _spec_hops(spec: Any, target: Any, edges: list, cache: dict) -> Any:
    """``start cell -> moves of its cheapest accepting run`` toward ``target`` (0: accepted at once)."""
    if target not in cache:
        from prts_verify.specs.product import accepting_distances

        sp = spec.retarget(target)
        A = sp.automaton
        dist = accepting_distances(sp, edges, cells=[target])
        starts = {}
        for c in {c for c, _ in dist}:
            q = A.delta[A.initial][sp.letter_index(c)]  # a fresh trace: the start cell is its first letter
            if (c, q) in dist:
                starts[c] = dist[(c, q)]
        cache[target] = starts
    return cache[target]


def choose_pairs(problem: Any, k: int, seed: int = 0, *, edges: list | None = None,
                 kind: str | PairsKind = "random", soundness: str = "pwa", spec: Any = None) -> list[dict[str, Any]]:
    """``k`` distinct (start, target) pairs whose target cell is reachable in the ground truth.

    The ground truth is taken at ``soundness`` (:func:`prts_verify.planning.worlds.true_ground_truth`):
    a sweep at ``"nonlinear"`` draws from the edges that survive the nonlinear margin, so that
    every pair is a task some certified plan can solve. With ``spec`` (a
    :class:`~prts_verify.specs.Specification`) a pair is kept only when an accepting run of
    the formula exists from its start cell in the product of the ground truth with the
    automaton, ``target`` read as the pair's target cell (:meth:`Specification.retarget`).

    ``kind="starts"``: the target is the problem's ``[mission].target`` (the point itself), and
    ``k`` distinct start cells are drawn among those with such a run (or, without ``spec``,
    from which the target cell is reachable).

    Returns a list of ``{"start": x0, "target": x*, "start_cell", "target_cell", "hops",
    "manhattan", "detour"}`` (``hops``: the ground-truth shortest path length in cells, with
    ``spec`` the length of the shortest accepting run; ``detour``: a detour pair,
    docs/specification.md#detour-pairs), plus ``"formula"`` with ``spec``.

    Parameters
    ----------
    seed : int
        Seeds the draw of the pairs.

    Raises
    ------
    DimensionError
        More pairs asked than exist (the message says how many do); ``"starts"`` for a problem
        without a mission.
    """
    from prts_verify.planning.worlds import true_ground_truth

    pk = kind if isinstance(kind, PairsKind) else PairsKind(kind)
    part = problem.partition
    if edges is None:
        edges = true_ground_truth(problem, soundness=soundness)
    edges = [(e[0], e[1]) for e in edges]
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x5EE9]))
    if pk is PairsKind.STARTS:
        return _choose_starts(problem, k, edges, rng, spec, soundness)
    pool = reachable_pairs(problem, edges, kind=pk)
    hops = {(s, t): h for s, t, h in pool}
    spec_cache: dict = {}
    if spec is not None:
        # Only pairs the formula can be met on; lazily per target (one backward product search each).
        def ok(s: Any, t: Any) -> bool:
            h = _spec_hops(spec, t, edges, spec_cache).get(s)
            if not h:
                return False
            hops[(s, t)] = h
            return True
    else:
        def ok(s: Any, t: Any) -> bool:
            return True
    if k > len(pool):
        raise DimensionError(
            f"{k} pairs asked, but the ground truth of {problem.name!r} has only {len(pool)} "
            f"{'detour' if pk is PairsKind.DETOUR else 'reachable'} (start, target) cell pairs at soundness {soundness!r}"
        )
    cells = list(part.cells)
    seen: set = set()
    out: list[dict[str, Any]] = []

    def point(c: Any) -> list[float]:
        return _inner_point(part, c, rng)

    def add(s: Any, t: Any) -> None:
        seen.add((s, t))
        out.append({"start": point(s), "target": point(t), "start_cell": list(s), "target_cell": list(t),
                    "hops": hops[(s, t)], "manhattan": _manhattan(s, t),
                    "detour": hops[(s, t)] >= _manhattan(s, t) + DETOUR_EXTRA}
                   | ({"formula": spec.formula} if spec is not None else {}))

    # Random pairs are drawn cell by cell as before (the same pairs as earlier sweeps); detour
    # pairs, and random ones when the draws run dry, come from the pool in a seeded order.
    if pk is PairsKind.RANDOM:
        for _ in range(200 * max(1, k)):
            if len(out) >= k:
                break
            s = cells[int(rng.integers(len(cells)))]
            t = cells[int(rng.integers(len(cells)))]
            if s == t or (s, t) in seen or (s, t) not in hops or not ok(s, t):
                continue
            add(s, t)
    for idx in rng.permutation(len(pool)):
        if len(out) >= k:
            break
        s, t, _h = pool[int(idx)]
        if (s, t) not in seen and ok(s, t):
            add(s, t)
    if len(out) < k:  # only with spec: the pool counted pairs the formula cannot be met on
        raise DimensionError(f"{k} pairs asked, but only {len(out)} (start, target) cell pairs of {problem.name!r} "
                             f"have an accepting run of {spec.formula!r} in the ground truth at soundness {soundness!r}")
    return out


def _inner_point(part: Any, c: Any, rng: np.random.Generator) -> list[float]:
    lo, hi = part.cell(c).box_float
    return (lo + (hi - lo) * rng.uniform(0.25, 0.75, len(lo))).tolist()


def _choose_starts(problem: Any, k: int, edges: list, rng: np.random.Generator, spec: Any,
                   soundness: str) -> list[dict[str, Any]]:
    """``k`` start cells toward the problem's own target (see :func:`choose_pairs`, ``kind="starts"``)."""
    import networkx as nx

    if problem.mission is None:
        raise DimensionError(f"pairs_kind 'starts': {problem.name!r} has no [mission] target to keep")
    part = problem.partition
    x_star = [float(v) for v in problem.mission.target_float]
    t = part.locate(x_star)
    if spec is not None:
        hops = dict(_spec_hops(spec, t, edges, {}))
    else:
        G = nx.DiGraph(edges)
        G.add_node(t)
        hops = dict(nx.single_target_shortest_path_length(G, t))
    # 0 moves: the start cell alone satisfies the formula (or is the target), nothing to plan.
    pool = [c for c in part.cells if hops.get(c)]
    what = f"an accepting run of {spec.formula!r}" if spec is not None else f"a path to the target cell {t}"
    if k > len(pool):
        raise DimensionError(f"{k} start cells asked, but only {len(pool)} cells of {problem.name!r} have {what} "
                             f"in the ground truth at soundness {soundness!r}")
    out = []
    for idx in sorted(rng.permutation(len(pool))[:k]):
        s = pool[int(idx)]
        out.append({"start": _inner_point(part, s, rng), "target": x_star, "start_cell": list(s), "target_cell": list(t),
                    "hops": int(hops[s]), "manhattan": _manhattan(s, t),
                    "detour": hops[s] >= _manhattan(s, t) + DETOUR_EXTRA}
                   | ({"formula": spec.formula} if spec is not None else {}))
    return out
