"""Property tests of partitions on exact rational inputs.

Grids: random rational boxes and small shapes in 1-3 D. Polytopic partitions: the pulling
triangulation of a random polytope (face to face, so it must validate) and the boxes of a
random grid given as plain polytopes (whose adjacency must match the grid's).
"""

from __future__ import annotations

import math
from fractions import Fraction
from itertools import combinations

from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from prts_verify.geometry import Polytope
from prts_verify.geometry.exact import affine_dim
from prts_verify.partition import GridPartition, PolytopePartition

COORD = st.fractions(min_value=-3, max_value=3, max_denominator=6)
POS = st.fractions(min_value=Fraction(1, 6), max_value=3, max_denominator=6)


@st.composite
def grids(draw, max_cells: int = 24):
    n = draw(st.integers(1, 3))
    lo = draw(st.tuples(*[COORD] * n))
    w = draw(st.tuples(*[POS] * n))
    shape = draw(st.tuples(*[st.integers(1, 4)] * n))
    assume(math.prod(shape) <= max_cells)
    return GridPartition(list(lo), [a + d for a, d in zip(lo, w)], list(shape))


def grid_point(draw, G: GridPartition):
    """A point of the box, often exactly on grid lines (facets, corners, boundary)."""
    x = []
    for a, h, s in zip(G.lower, G.h, G.shape):
        if draw(st.booleans()):
            x.append(a + draw(st.integers(0, s)) * h)  # a grid node coordinate
        else:
            x.append(a + draw(st.fractions(min_value=0, max_value=s, max_denominator=7)) * h)
    return x


def facet_points(P: Polytope, i: int) -> set:
    return {P.vertices[j] for j in P.V[i]}


def check_adjacency(part) -> None:
    for s in part.cells:
        for i, t in part.neighbors(s).items():
            i_s, i_t = part.shared_facet(s, t)
            assert i_s == i and part.neighbor(t, i_t) == s
            assert part.shared_facet(t, s) == (i_t, i_s)
            S, T = part.cell(s), part.cell(t)
            assert S.A[i_s] == tuple(-x for x in T.A[i_t]) and S.b[i_s] == -T.b[i_t]
            assert facet_points(S, i_s) == facet_points(T, i_t)
        # a facet without neighbour lies on the domain boundary
        boundary = set(zip(part.domain.A, part.domain.b))
        S = part.cell(s)
        for i in range(S.num_facets):
            if part.neighbor(s, i) is None:
                assert (S.A[i], S.b[i]) in boundary


# --------------------------------------------------------------------------- grids
@given(grids())
def test_grid_cells_tile_the_box(G):
    total = sum((G.cell(c).volume for c in G.cells), Fraction(0))
    assert total == G.domain.volume
    assert len(G.cells) == math.prod(G.shape) == len(set(G.cells))
    for c in G.cells:
        assert G.center(c) == G.cell(c).centroid
        assert all(G.domain.contains(v) for v in G.cell(c).vertices)


@settings(max_examples=20)
@given(grids(max_cells=8))
def test_grid_cells_interior_disjoint(G):
    for a, b in combinations(G.cells, 2):
        assert not G.cell(a).interiors_intersect(G.cell(b))


@given(grids())
def test_grid_adjacency(G):
    check_adjacency(G)
    for s in G.cells:
        for t in G.cells:
            adjacent = sum(abs(a - b) for a, b in zip(s, t)) == 1
            assert (t in G.neighbors(s).values()) == adjacent


@given(grids())
def test_grid_candidate_edge_count(G):
    shape = G.shape
    expected = 2 * sum((shape[k] - 1) * math.prod(shape[:k] + shape[k + 1 :]) for k in range(G.n))
    edges = G.candidate_edges()
    assert len(edges) == expected == len(set(edges))
    for s, t, i in edges:
        assert G.neighbor(s, i) == t


@given(grids(), st.data())
def test_grid_locate_rule(G, data):
    x = grid_point(data.draw, G)
    cid = G.locate(x)
    assert G.cell(cid).contains(x)
    containing = [c for c in G.cells if G.cell(c).contains(x)]
    # the containing cells form a product set; the rule takes the larger index on every axis
    assert cid == tuple(max(c[k] for c in containing) for k in range(G.n))
    assert all(type(i) is int for i in cid)


# --------------------------------------------------------------------------- polytopic
CLOUD = st.one_of(
    st.lists(st.tuples(COORD, COORD), min_size=3, max_size=7, unique=True),
    st.lists(st.tuples(COORD, COORD, COORD), min_size=4, max_size=6, unique=True),
)


def triangulation_partition(points):
    assume(affine_dim([tuple(Fraction(x) for x in p) for p in points]) == len(points[0]))
    P = Polytope.from_vrep(points)
    simplices = [Polytope.from_vrep([P.vertices[j] for j in s]) for s in P.triangulate()]
    return P, simplices, PolytopePartition(simplices)


@settings(max_examples=20)
@given(CLOUD)
@example([(0, 0, 0), (2, 0, 0), (0, 2, 0), (2, 2, 0), (0, 0, 2), (2, 0, 2), (0, 2, 2), (2, 2, 2)])
@example([(2, 0), (-2, 0), (1, 1), (-1, 1), (1, -1), (-1, -1)])
def test_triangulation_is_a_valid_partition(points):
    P, simplices, part = triangulation_partition(points)
    assert part.domain.is_equivalent(P)
    assert part.cells == tuple(range(len(simplices)))
    check_adjacency(part)
    # interior facets are shared by exactly two simplices: every simplex facet is counted
    # once per side, so 2 * (#interior facets) + #boundary facets = (n + 1) * #simplices
    boundary = sum(1 for s in part.cells for i in range(part.n + 1) if part.neighbor(s, i) is None)
    assert (len(part.candidate_edges()) + boundary) == (part.n + 1) * len(simplices)


@settings(max_examples=20)
@given(CLOUD, st.data())
def test_polytope_partition_locate_lowest_numbered(points, data):
    P, simplices, part = triangulation_partition(points)
    # a vertex, a facet midpoint or a convex combination of vertices: often on shared faces
    kind = data.draw(st.sampled_from(["vertex", "edge", "combo"]))
    verts = P.vertices
    if kind == "vertex":
        x = data.draw(st.sampled_from(verts))
    elif kind == "edge":
        a, b = data.draw(st.sampled_from(verts)), data.draw(st.sampled_from(verts))
        x = tuple((p + q) / 2 for p, q in zip(a, b))
    else:
        w = data.draw(st.lists(st.integers(0, 3), min_size=len(verts), max_size=len(verts)))
        assume(sum(w) > 0)
        x = tuple(sum(wi * v[k] for wi, v in zip(w, verts)) / sum(w) for k in range(P.n))
    cid = part.locate(x)
    assert part.cell(cid).contains(x)
    assert cid == min(k for k, S in enumerate(simplices) if S.contains(x))


@settings(max_examples=20)
@given(grids(max_cells=9))
def test_grid_boxes_as_polytope_partition(G):
    cells = list(G.cells)
    part = PolytopePartition([G.cell(c) for c in cells], domain=G.domain)
    for k, c in enumerate(cells):
        assert {i: cells[t] for i, t in part.neighbors(k).items()} == G.neighbors(c)
    assert len(part.candidate_edges()) == len(G.candidate_edges())
