"""Property tests of the predictive graph: Dijkstra against networkx, and verdict streams."""

from __future__ import annotations

import itertools
import math

import networkx as nx
import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from prts_verify.graph import EdgeClass, EdgeVerdict, PredictiveGraph

CLASSES = list(EdgeClass)


@st.composite
def random_graphs(draw):
    """A small random digraph with random verdicts, explored cells and options."""
    n = draw(st.integers(2, 7))
    pairs = [(a, b) for a in range(n) for b in range(n) if a != b]
    edges = draw(st.lists(st.sampled_from(pairs), unique=True, max_size=len(pairs)))
    coords = draw(
        st.lists(st.tuples(st.integers(-5, 5), st.integers(-5, 5)), min_size=n, max_size=n, unique=True)
    )
    centers = {k: np.array(c, dtype=float) for k, c in enumerate(coords)}
    g = PredictiveGraph(
        edges,
        centers,
        cell_width=draw(st.sampled_from([0.5, 1.0, 2.0])),
        certain_weight=draw(st.sampled_from(["constant", "t0"])),
        gamma=draw(st.sampled_from([0.1, 1.0, 100.0])),
    )
    explored = draw(st.lists(st.integers(0, n - 1), unique=True, max_size=n))
    for cell in explored:
        out = {t: draw(st.sampled_from(CLASSES)) for s, t in edges if s == cell}
        g.update_own(cell, {t: EdgeVerdict.bare(c, t0=draw(st.sampled_from([0.0, 0.5, 2.0]))) for t, c in out.items()})
    start, target = draw(st.integers(0, n - 1)), draw(st.integers(0, n - 1))
    return g, start, target


@given(random_graphs())
def test_dijkstra_agrees_with_networkx(case):
    g, start, target = case
    G = g.to_networkx()
    path = g.shortest_path(start, target)
    if not nx.has_path(G, start, target):
        assert path is None
        return
    assert path is not None and path[0] == start and path[-1] == target
    for a, b in itertools.pairwise(path):
        assert g.edge_class(a, b) is not EdgeClass.ABSENT
    expected = nx.dijkstra_path_length(G, start, target, weight="weight")
    # equal lengths; the paths themselves may differ on ties
    assert math.isclose(g.path_weight(path), expected, rel_tol=1e-12, abs_tol=1e-12)


@st.composite
def verdict_streams(draw, sound=True):
    """A ground truth on a row of cells and a stream of sound (or one unsound) updates."""
    n = draw(st.integers(3, 6))
    edges = [(k, k + 1) for k in range(n - 1)] + [(k + 1, k) for k in range(n - 1)]
    truth = {e: draw(st.booleans()) for e in edges}
    centers = {k: np.array([float(k)]) for k in range(n)}
    order = draw(st.permutations(list(range(n))))
    steps = []
    explored = []
    for cell in order:
        # own verdicts: the truth, or UNCERTAIN when the LP margin is too small to decide
        own = {t: draw(st.sampled_from([truth[(s, t)], None])) for s, t in edges if s == cell}
        steps.append(("own", cell, None, own))
        explored.append(cell)
        for source in range(n):
            if source in explored:
                continue
            ref = draw(st.sampled_from(explored))
            pred = {t: draw(st.sampled_from([truth[(s, t)], None])) for s, t in edges if s == source}
            steps.append(("pred", source, ref, pred))
    return edges, centers, truth, steps


def to_class(v):
    return EdgeClass.UNCERTAIN if v is None else (EdgeClass.CERTAIN if v else EdgeClass.ABSENT)


def replay(g, steps):
    """Apply the steps, checking after each that no decided edge turned to the opposite class."""
    history = {}
    for kind, cell, ref, verdicts in steps:
        vs = {t: to_class(v) for t, v in verdicts.items()}
        if kind == "own":
            g.update_own(cell, vs)
        else:
            g.update_predicted(cell, ref, vs)
        for e in g.candidate_edges:
            c = g.edge_class(*e)
            if c is not EdgeClass.UNCERTAIN:
                history.setdefault(e, set()).add(c)
    return history


@given(verdict_streams(), st.sampled_from(["all", "latest"]))
def test_sound_streams_never_reverse_a_decided_edge(stream, combine):
    edges, centers, truth, steps = stream
    g = PredictiveGraph(edges, centers, cell_width=1.0, combine=combine)
    history = replay(g, steps)
    assert g.conflicts == () and g.flips == ()
    for e, seen in history.items():
        assert seen == {to_class(truth[e])}


@given(verdict_streams(), st.data())
def test_a_conflicting_prediction_is_recorded(stream, data):
    edges, centers, truth, _ = stream
    g = PredictiveGraph(edges, centers, cell_width=1.0, combine=data.draw(st.sampled_from(["all", "latest"])))
    s, t = e = data.draw(st.sampled_from(edges))
    r_sound, r_bad = data.draw(st.permutations([c for c in centers if c != s]))[:2]
    g.mark_explored(r_sound)
    g.mark_explored(r_bad)
    g.update_predicted(s, r_sound, {t: to_class(truth[e])})
    g.update_predicted(s, r_bad, {t: to_class(not truth[e])})  # the unsound one
    assert len(g.conflicts) == 1 and g.conflicts[0].edge == e
    assert {g.conflicts[0].certain.reference, g.conflicts[0].absent.reference} == {r_sound, r_bad}
    assert g.edge_class(s, t) is EdgeClass.UNCERTAIN
    assert g.shortest_path(s, t) is not None  # still usable, at the uncertain price
    assert g.weight(s, t) == g.uncertain_weight(t)
