"""Unit tests of the predictive reachability graph (paper Sec. IV-B, eq. (unknown weight))."""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import dataclass

import networkx as nx
import numpy as np
import pytest

from prts_verify.errors import DimensionError, NonFiniteError, PrtsError
from prts_verify.graph import EdgeClass, EdgeVerdict, GraphError, PredictiveGraph
from prts_verify.verdict import deferred

C, U, A = EdgeClass.CERTAIN, EdgeClass.UNCERTAIN, EdgeClass.ABSENT


def grid(nx_: int, ny: int, width: float = 1.0):
    """Candidate edges and centres of an nx_ x ny grid of square cells (ids are int tuples)."""
    centers = {(i, j): np.array([(i + 0.5) * width, (j + 0.5) * width]) for i in range(nx_) for j in range(ny)}
    edges = []
    for i, j in centers:
        for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            if (i + di, j + dj) in centers:
                edges.append(((i, j), (i + di, j + dj)))
    return edges, centers


def make(nx_=3, ny=3, **kw):
    edges, centers = grid(nx_, ny)
    return PredictiveGraph(edges, centers, cell_width=1.0, **kw)


# ---------------------------------------------------------------- construction


def test_initially_all_uncertain():
    g = make()
    assert g.counts() == {"CERTAIN": 0, "UNCERTAIN": 24, "ABSENT": 0}
    assert g.explored == ()
    assert g.edge_info((0, 0), (1, 0)).reason == "none"


def test_partition_style_triples_accepted():
    edges, centers = grid(2, 1)
    g = PredictiveGraph([(s, t, 1) for s, t in edges], centers, cell_width=1.0)
    assert g.candidate_edges == tuple(edges)


@pytest.mark.parametrize(
    ("edges", "match"),
    [
        ([((0, 0), (0, 0))], "self-loop"),
        ([((0, 0), (9, 9))], "not a cell"),
        ([((0, 0), (1, 0)), ((0, 0), (1, 0))], "twice"),
        ([(0,)], "pairs"),
    ],
)
def test_bad_edges_raise(edges, match):
    _, centers = grid(2, 2)
    with pytest.raises(GraphError, match=match):
        PredictiveGraph(edges, centers, cell_width=1.0)


@pytest.mark.parametrize(
    ("kw", "err", "match"),
    [
        ({"gamma": 0.0}, GraphError, "gamma"),
        ({"gamma": -1.0}, GraphError, "gamma"),
        ({"gamma": math.inf}, NonFiniteError, "gamma"),
        ({"w_bar_default": 0.0}, GraphError, "w_bar_default"),
        ({"cell_width": 0.0}, GraphError, "cell_width"),
        ({"combine": "some"}, GraphError, "combine"),
        ({"certain_weight": "T"}, GraphError, "certain_weight"),
    ],
)
def test_bad_options_raise(kw, err, match):
    edges, centers = grid(2, 2)
    kw = {"cell_width": 1.0, **kw}
    with pytest.raises(err, match=match):
        PredictiveGraph(edges, centers, **kw)


def test_bad_centers_raise():
    with pytest.raises(DimensionError, match="centers"):
        PredictiveGraph([], {0: [0.0, 1.0], 1: [0.0]}, cell_width=1.0)
    with pytest.raises(NonFiniteError, match="centers"):
        PredictiveGraph([], {0: [0.0, np.nan]}, cell_width=1.0)
    with pytest.raises(GraphError, match="centers"):
        PredictiveGraph([], {}, cell_width=1.0)


def test_errors_are_prts_and_value_errors():
    assert issubclass(GraphError, PrtsError) and issubclass(GraphError, ValueError)


# ---------------------------------------------------------------- updates


def test_update_own_marks_explored_and_wins_over_predictions():
    g = make()
    g.mark_explored((1, 1))
    g.update_predicted((0, 1), (1, 1), {(0, 0): C, (0, 2): A})
    assert g.edge_class((0, 1), (0, 0)) is C
    assert g.edge_info((0, 1), (0, 0)).reason == "Prop. 1 from (1, 1)"
    assert g.edge_info((0, 1), (0, 2)).reason == "Prop. 2 from (1, 1)"
    g.update_own((0, 1), {(0, 0): U, (0, 2): A})
    assert g.explored == ((1, 1), (0, 1))
    assert g.edge_class((0, 1), (0, 0)) is U  # own model wins, even when it knows less
    info = g.edge_info((0, 1), (0, 2))
    assert info.reason == "own model" and info.reference == (0, 1) and info.iteration == 2
    # a later prediction for an explored source never overrides its own verdict
    g.mark_explored((0, 0))
    g.update_predicted((0, 1), (0, 0), {(0, 0): C})
    assert g.edge_class((0, 1), (0, 0)) is U
    assert g.flips == ()


def test_flip_is_recorded_both_ways():
    g = make()
    g.mark_explored((1, 1))
    g.update_predicted((0, 1), (1, 1), {(0, 0): C, (0, 2): A, (1, 1): C})
    g.update_own((0, 1), {(0, 0): A, (0, 2): C, (1, 1): U})
    flips = {f.edge: (f.old.edge_class, f.new.edge_class) for f in g.flips}
    assert flips == {((0, 1), (0, 0)): (C, A), ((0, 1), (0, 2)): (A, C)}
    f = g.flips[0]
    assert f.iteration == 2 and f.old.reference == (1, 1) and f.new.reason == "own model"


def test_combine_all_any_reference_decides():
    g = make()
    for r in [(1, 1), (0, 0)]:
        g.mark_explored(r)
    g.update_predicted((1, 0), (1, 1), {(2, 0): U, (0, 0): U})
    g.update_predicted((1, 0), (0, 0), {(2, 0): C})
    assert g.edge_class((1, 0), (2, 0)) is C
    g.update_predicted((1, 0), (1, 1), {(2, 0): U})  # a later, weaker verdict does not undo a proof
    assert g.edge_class((1, 0), (2, 0)) is C
    g.update_predicted((1, 0), (0, 0), {(0, 0): A})
    assert g.edge_class((1, 0), (0, 0)) is A
    assert g.conflicts == ()


def test_combine_all_keeps_smallest_t0():
    g = make(certain_weight="t0")
    for r in [(1, 1), (0, 0)]:
        g.mark_explored(r)
    g.update_predicted((1, 0), (1, 1), {(2, 0): EdgeVerdict.bare(C, t0=3.0)})
    g.update_predicted((1, 0), (0, 0), {(2, 0): EdgeVerdict.bare(C, t0=2.0)})
    g.update_predicted((1, 0), (1, 1), {(2, 0): EdgeVerdict.bare(C, t0=2.5)})
    info = g.edge_info((1, 0), (2, 0))
    assert info.reference == (0, 0) and info.t0 == 2.0
    assert g.weight((1, 0), (2, 0)) == 2.0


def test_combine_latest_is_the_papers_single_reference_rule():
    g = make(combine="latest")
    for r in [(1, 1), (0, 0)]:
        g.mark_explored(r)
    g.update_predicted((1, 0), (1, 1), {(2, 0): C})
    g.update_predicted((1, 0), (0, 0), {(2, 0): U})
    assert g.edge_class((1, 0), (2, 0)) is U
    g.update_predicted((1, 0), (1, 1), {(2, 0): C})  # re-identified reference is latest again
    assert g.edge_class((1, 0), (2, 0)) is C


@pytest.mark.parametrize("combine", ["all", "latest"])
def test_conflict_is_recorded_and_edge_held_uncertain(combine):
    g = make(combine=combine)
    for r in [(1, 1), (0, 0)]:
        g.mark_explored(r)
    g.update_predicted((1, 0), (1, 1), {(2, 0): C})
    g.update_predicted((1, 0), (0, 0), {(2, 0): A})
    assert len(g.conflicts) == 1
    conflict = g.conflicts[0]
    assert conflict.edge == ((1, 0), (2, 0))
    assert conflict.certain.reference == (1, 1) and conflict.absent.reference == (0, 0)
    info = g.edge_info((1, 0), (2, 0))
    assert info.edge_class is U and info.reason.startswith("conflict")
    assert "1 conflicts" in repr(g)
    # the own model of the source settles it
    g.update_own((1, 0), {(2, 0): C})
    assert g.edge_class((1, 0), (2, 0)) is C


def test_update_errors():
    g = make()
    with pytest.raises(GraphError, match="not explored"):
        g.update_predicted((0, 0), (1, 1), {(1, 0): C})
    g.mark_explored((1, 1))
    with pytest.raises(GraphError, match="equals the source"):
        g.update_predicted((1, 1), (1, 1), {(1, 0): C})
    with pytest.raises(GraphError, match="not a candidate edge"):
        g.update_predicted((0, 0), (1, 1), {(2, 2): C})
    with pytest.raises(GraphError, match="not a cell"):
        g.update_predicted((7, 7), (1, 1), {(2, 2): C})
    with pytest.raises(GraphError, match="edge_class"):
        g.update_own((0, 0), {(1, 0): "certain"})
    with pytest.raises(GraphError, match="mapping"):
        g.update_own((0, 0), [(1, 0)])
    with pytest.raises(GraphError, match="not a cell"):
        g.mark_explored((5, 5))
    with pytest.raises(GraphError, match="hashable"):
        g.mark_explored([0, 0])
    with pytest.raises(GraphError, match="not a candidate edge"):
        g.edge_class((0, 0), (2, 2))


def test_update_is_all_or_nothing():
    g = make()
    with pytest.raises(GraphError):
        g.update_own((0, 0), {(1, 0): C, (0, 1): 42})
    assert g.edge_class((0, 0), (1, 0)) is U
    assert g.explored == ()


def test_t0_mode_requires_valid_t0():
    g = make(certain_weight="t0")
    with pytest.raises(GraphError, match="t0"):
        g.update_own((0, 0), {(1, 0): C})
    with pytest.raises(GraphError, match="t0"):
        g.update_own((0, 0), {(1, 0): EdgeVerdict.bare(C, t0=-1.0)})
    with pytest.raises(GraphError, match="t0"):
        g.update_own((0, 0), {(1, 0): EdgeVerdict.bare(C, t0=math.nan)})
    g.update_own((0, 0), {(1, 0): EdgeVerdict.bare(C, t0=0.5), (0, 1): A})  # ABSENT needs no t0
    assert g.weight((0, 0), (1, 0)) == 0.5


def test_reach_verdict_is_stored_with_its_fields_and_stamped():
    built = []

    def build(k):
        built.append(k)
        return ("certificate", k)

    v = EdgeVerdict((1, 0), (2, 0), 1, C, deferred(build, 7), 0.25, "Prop. 1-2 from (1, 1): ok", None, 0.125,
                    bounds="tight")
    g = make()
    g.mark_explored((1, 1))
    g.update_predicted((1, 0), (1, 1), {(2, 0): v})
    info = g.edge_info((1, 0), (2, 0))
    assert type(info) is EdgeVerdict and info is not v  # a stamped copy; the reach verdict is unchanged
    assert built == []  # stamping does not build a deferred certificate
    assert info.margin == 0.25 and info.bounds == "tight" and info.facet == 1 and info.slack_lower == 0.125
    assert info.reason == "Prop. 1-2 from (1, 1): ok" and info.reference == (1, 1) and info.iteration == 1
    assert v.reference is None and v.iteration is None
    assert info.certificate == ("certificate", 7) and built == [7]
    # a per-edge verdict (no source/target) is placed on the edge it is given for
    bare_edge = EdgeVerdict(None, None, 0, A, object(), -1.0, "Prop. 1-2: x")
    g.update_predicted((1, 0), (1, 1), {(0, 0): bare_edge})
    assert g.edge_info((1, 0), (0, 0)).source == (1, 0) and g.edge_info((1, 0), (0, 0)).target == (0, 0)


def test_only_verdicts_and_classes_are_accepted():
    @dataclass(frozen=True)
    class Lookalike:  # has the fields, is not the verdict type: no duck typing
        edge_class: EdgeClass
        reason: str

    g = make()
    g.mark_explored((1, 1))
    with pytest.raises(GraphError, match="EdgeVerdict"):
        g.update_predicted((1, 0), (1, 1), {(2, 0): Lookalike(C, "Prop. 1")})
    wrong = EdgeVerdict((1, 0), (0, 0), 0, C, object(), 0.1, "Prop. 1-2: x")
    with pytest.raises(GraphError, match=r"\(1, 0\) -> \(0, 0\)"):
        g.update_predicted((1, 0), (1, 1), {(2, 0): wrong})
    assert g.edge_class((1, 0), (2, 0)) is U


# ---------------------------------------------------------------- weights


def test_uncertain_weight_is_gamma_wbar_mean_inverse_distance():
    # a row of 5 cells of width 2: centres 1, 3, 5, 7, 9 on x1
    centers = {k: np.array([2.0 * k + 1.0, 0.0]) for k in range(5)}
    edges = [(k, k + 1) for k in range(4)] + [(k + 1, k) for k in range(4)]
    g = PredictiveGraph(edges, centers, cell_width=2.0, gamma=10.0, w_bar_default=3.0)
    # no explored cell: the cap gamma * w_bar / width
    assert g.weight(0, 1) == pytest.approx(10.0 * 3.0 / 2.0)
    g.update_own(0, {1: U})
    g.update_own(4, {3: U})
    assert g.explored == (0, 4)
    # no certain edge yet: w_bar_default; into cell 2: d = 4 and 4
    assert g.weight(1, 2) == pytest.approx(10.0 * 3.0 * (1 / 4 + 1 / 4) / 2)
    # into explored cell 0: d = 0 is floored at the width 2; d to cell 4 is 8
    assert g.weight(1, 0) == pytest.approx(10.0 * 3.0 * (1 / 2 + 1 / 8) / 2)
    assert g.uncertain_weight(0) == pytest.approx(g.weight(1, 0))
    # once a certain edge exists, w_bar is the mean certain weight (1 with constant weights)
    g.update_own(0, {1: C})
    assert g.w_bar() == 1.0
    assert g.weight(0, 1) == 1.0
    assert g.weight(1, 2) == pytest.approx(10.0 * 1.0 * (1 / 4 + 1 / 4) / 2)
    g.update_own(4, {3: A})
    assert g.weight(4, 3) == math.inf


def test_w_bar_with_t0_weights():
    g = make(certain_weight="t0")
    g.update_own((0, 0), {(1, 0): EdgeVerdict.bare(C, t0=1.0), (0, 1): EdgeVerdict.bare(C, t0=3.0)})
    assert g.w_bar() == 2.0


def test_uncertain_edges_near_explored_cells_are_the_expensive_ones():
    g = make(5, 1)
    g.update_own((0, 0), {})
    w = [g.uncertain_weight((k, 0)) for k in range(5)]
    assert w[0] == w[1]  # d = 0 and d = 1 both sit at the one-cell-width floor
    assert all(a > b for a, b in itertools.pairwise(w[1:]))


def test_smaller_gamma_explores_more():
    # Two routes from (0, 0) to (2, 0): straight through cells whose edges are uncertain,
    # or a certain detour (0,0)->(0,1)->(0,2)->(1,2)->(2,2)->(2,1)->(2,0) of 6 hops.
    def build(gamma):
        g = make(3, 3, gamma=gamma)
        detour = [(0, 0), (0, 1), (0, 2), (1, 2), (2, 2), (2, 1), (2, 0)]
        for a, b in itertools.pairwise(detour):
            g.update_own(a, {b: C})
        return g

    # the straight route has 2 uncertain edges; a small gamma makes them cheaper than 6 certain ones
    assert build(0.5).shortest_path((0, 0), (2, 0)) == [(0, 0), (1, 0), (2, 0)]
    assert build(100.0).shortest_path((0, 0), (2, 0)) == [(0, 0), (0, 1), (0, 2), (1, 2), (2, 2), (2, 1), (2, 0)]


# ---------------------------------------------------------------- paths


def test_shortest_path_basic_cases():
    g = make()
    assert g.shortest_path((1, 1), (1, 1)) == [(1, 1)]
    p = g.shortest_path((0, 0), (2, 2))
    assert len(p) == 5 and p[0] == (0, 0) and p[-1] == (2, 2)
    with pytest.raises(GraphError, match="start"):
        g.shortest_path((9, 9), (0, 0))


def test_shortest_path_never_uses_absent_edges_and_none_when_cut_off():
    g = make(3, 1)
    g.update_own((0, 0), {(1, 0): C})
    g.update_own((1, 0), {(2, 0): A, (0, 0): C})
    assert g.shortest_path((0, 0), (2, 0)) is None
    assert g.shortest_path((2, 0), (0, 0)) == [(2, 0), (1, 0), (0, 0)]
    assert g.path_weight([(0, 0), (1, 0), (2, 0)]) == math.inf


def test_tie_breaking_is_deterministic_by_cell_order():
    # a 2x2 grid: two equal routes (0,0)->(1,0)->(1,1) and (0,0)->(0,1)->(1,1)
    edges, centers = grid(2, 2)
    paths = {tuple(PredictiveGraph(edges, centers, cell_width=1.0).shortest_path((0, 0), (1, 1))) for _ in range(5)}
    assert len(paths) == 1
    # reversing the node order flips the tie
    rev = dict(reversed(list(centers.items())))
    other = PredictiveGraph(edges, rev, cell_width=1.0).shortest_path((0, 0), (1, 1))
    assert other != list(next(iter(paths)))


def test_to_networkx_attributes_and_agreement():
    g = make()
    g.update_own((0, 0), {(1, 0): C, (0, 1): A})
    G = g.to_networkx()
    assert isinstance(G, nx.DiGraph) and G.number_of_nodes() == 9
    assert not G.has_edge((0, 0), (0, 1))
    d = G.edges[(0, 0), (1, 0)]
    assert d == {"edge_class": "CERTAIN", "weight": 1.0, "provenance": "own model"}
    assert G.edges[(1, 0), (2, 0)]["edge_class"] == "UNCERTAIN"
    Ga = g.to_networkx(include_absent=True)
    assert Ga.edges[(0, 0), (0, 1)]["weight"] == math.inf
    ours = g.shortest_path((0, 0), (2, 2))
    assert g.path_weight(ours) == pytest.approx(nx.shortest_path_length(G, (0, 0), (2, 2), weight="weight"))


# ---------------------------------------------------------------- output


def test_snapshot_is_plain_json_with_cells_as_lists():
    g = make(2, 1)
    g.update_own((0, 0), {(1, 0): C})
    snap = g.snapshot()
    assert snap == {"[[0, 0], [1, 0]]": "CERTAIN", "[[1, 0], [0, 0]]": "UNCERTAIN"}
    assert json.loads(json.dumps(snap)) == snap
    assert [json.loads(k) for k in snap] == [[[0, 0], [1, 0]], [[1, 0], [0, 0]]]
    gi = PredictiveGraph([(0, 1)], {0: [0.0], 1: [1.0]}, cell_width=1.0)
    assert gi.snapshot() == {"[0, 1]": "UNCERTAIN"}


def test_repr_and_html_summarize_counts():
    g = make()
    g.update_own((0, 0), {(1, 0): C, (0, 1): A})
    r = repr(g)
    assert "1 certain" in r and "22 uncertain" in r and "1 absent" in r and "1 explored" in r
    h = g._repr_html_()
    assert "<table>" in h and "<td>certain</td><td>1</td>" in h and "<td>absent</td><td>1</td>" in h


def test_hop_distances_forward_and_backward() -> None:
    from prts_verify.cells import hop_distances

    edges = [((0, 0), (1, 0)), ((1, 0), (2, 0)), ((0, 0), (0, 1)), ((0, 1), (2, 0)), ((3, 3), (0, 0))]
    assert hop_distances(edges, [(0, 0)]) == {(0, 0): 0, (1, 0): 1, (0, 1): 1, (2, 0): 2}
    back = hop_distances(edges, [(2, 0)], reverse=True)
    assert back == {(2, 0): 0, (1, 0): 1, (0, 1): 1, (0, 0): 2, (3, 3): 3}
    assert hop_distances([], [(5, 5)]) == {(5, 5): 0}
