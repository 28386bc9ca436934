"""Unit tests of grid and polytopic partitions: hand cases, the locate rule, error paths."""

from __future__ import annotations

import doctest
from fractions import Fraction as F  # noqa: N817 (short exact literals)
from itertools import combinations

import numpy as np
import pytest

import prts_verify.partition as partition_module
from prts_verify.errors import DimensionError, NonFiniteError, OutsideDomainError, PartitionError
from prts_verify.geometry import Polytope
from prts_verify.partition import GridPartition, PolytopePartition, direction_name


def facet_points(P: Polytope, i: int) -> set:
    return {P.vertices[j] for j in P.V[i]}


def check_shared_facets(part) -> None:
    """Every neighbour relation is symmetric and the shared facet is the same in both cells."""
    for s in part.cells:
        for i, t in part.neighbors(s).items():
            i_s, i_t = part.shared_facet(s, t)
            assert i_s == i
            assert part.neighbor(t, i_t) == s
            assert part.shared_facet(t, s) == (i_t, i_s)
            S, T = part.cell(s), part.cell(t)
            assert S.A[i_s] == tuple(-x for x in T.A[i_t]) and S.b[i_s] == -T.b[i_t]
            assert facet_points(S, i_s) == facet_points(T, i_t)


# --------------------------------------------------------------------------- grids
def test_grid_2d_basic():
    G = GridPartition([0, 0], [3, 2], [3, 2])
    assert G.n == 2 and len(G) == 6 and list(G) == list(G.cells)
    assert G.cells == ((0, 0), (0, 1), (1, 0), (1, 1), (2, 0), (2, 1))
    assert G.h == (1, 1)
    assert G.cell((2, 1)).is_equivalent(Polytope.box([2, 1], [3, 2]))
    assert G.cell((2, 1)) is G.cell((2, 1))  # cached
    assert G.center((2, 1)) == (F(5, 2), F(3, 2)) == G.cell((2, 1)).centroid
    assert np.array_equal(G.center_float((2, 1)), [2.5, 1.5]) and not G.center_float((0, 0)).flags.writeable
    assert G.domain.is_equivalent(Polytope.box([0, 0], [3, 2]))
    # facet 2k is -x_k, 2k+1 is +x_k
    assert G.neighbors((1, 0)) == {0: (0, 0), 1: (2, 0), 3: (1, 1)}
    assert G.neighbor((1, 0), 2) is None
    assert G.shared_facet((1, 0), (2, 0)) == (1, 0)
    assert G.shared_facet((1, 1), (1, 0)) == (2, 3)
    check_shared_facets(G)
    # candidate edges: 2 * ((3-1)*2 + (2-1)*3) = 14, in cell order then facet order
    edges = G.candidate_edges()
    assert len(edges) == 14
    assert edges[:3] == [((0, 0), (1, 0), 1), ((0, 0), (0, 1), 3), ((0, 1), (1, 1), 1)]
    assert "3x2" in repr(G) and "14 candidate edges" in G._repr_html_()


def test_grid_fractional_and_float_bounds():
    G = GridPartition([F(-1, 3), 0], ["2/3", 1], [3, 1])
    assert G.h == (F(1, 3), 1)
    assert G.cell((1, 0)).vertices[0] == (0, 0)
    assert sum((G.cell(c).volume for c in G.cells), F(0)) == 1
    H = GridPartition([0.1, 0], [1.1, 1], [2, 2])  # floats converted losslessly
    assert H.lower[0] == F(0.1) and H.upper[0] == F(1.1)
    assert H.cell((1, 1)).b[1] == F(1.1)


def test_grid_locate_rule():
    G = GridPartition([0, 0], [2, 2], [2, 2])
    assert G.locate([F(1, 2), F(1, 2)]) == (0, 0)
    assert G.locate([1, F(1, 2)]) == (1, 0)  # shared facet -> larger index
    assert G.locate([1, 1]) == (1, 1)  # shared corner of four cells
    assert G.locate([0, 0]) == (0, 0) and G.locate([2, 2]) == (1, 1)  # domain corners
    assert G.locate([2, 0]) == (1, 0) and G.locate([1, 2]) == (1, 1)
    assert G.locate(np.array([1.0, 0.5])) == (1, 0)
    assert G.locate([F(1) - F(1, 10**40), 1]) == (0, 1)
    for cid in [G.locate(p) for p in ([1, 1], [2, 0], [0, 2], [1, 0])]:
        assert isinstance(cid, tuple) and all(type(i) is int for i in cid)
    assert np.array_equal(G.locate_float(np.array([[0.5, 1.0], [3.0, -1.0]])), [[0, 1], [1, 0]])
    lo, hi = G.cell_bounds_float()
    assert lo.shape == (4, 2) and np.array_equal(hi[-1], [2, 2])


def test_grid_doctest_paper_grid():
    G = GridPartition([-10, -10], [10, 10], [20, 20])
    assert G.locate([8.5, -8.5]) == (18, 1)
    assert len(G.candidate_edges()) == 2 * 2 * 19 * 20


def test_partition_doctests():
    res = doctest.testmod(partition_module, verbose=False)
    assert res.attempted > 0 and res.failed == 0


def test_grid_3d():
    G = GridPartition([0, 0, 0], [1, 2, 3], [1, 2, 3])
    assert len(G) == 6
    assert sum((G.cell(c).volume for c in G.cells), F(0)) == 6
    assert G.neighbors((0, 1, 1)) == {2: (0, 0, 1), 4: (0, 1, 0), 5: (0, 1, 2)}
    assert G.shared_facet((0, 0, 2), (0, 1, 2)) == (3, 2)
    # 2 * (0*6 + 1*1*3 + 2*1*2) = 14
    assert len(G.candidate_edges()) == 14
    check_shared_facets(G)
    assert G.locate([1, 1, 1]) == (0, 1, 1)
    for a, b in combinations(G.cells, 2):
        assert not G.cell(a).interiors_intersect(G.cell(b))
    assert [direction_name(i, 3) for i in range(6)] == ["-1", "+1", "-2", "+2", "-3", "+3"]
    assert [direction_name(i, 2) for i in range(4)] == ["W", "E", "S", "N"]


@pytest.mark.parametrize(("facet", "n"), [(4, 2), (-1, 2), (6, 3), (-1, 3), (1.0, 2), (True, 2)])
def test_direction_name_out_of_range(facet, n):
    # used to raise IndexError (2-D), or to invent names such as "-4" and "+0" (n-D)
    with pytest.raises(PartitionError, match="out of range"):
        direction_name(facet, n)


@pytest.mark.parametrize(
    ("shape", "match"),
    [
        ([0, 2], r"shape\[0\] must be a positive integer, got 0"),
        ([2, -1], r"shape\[1\] must be a positive integer, got -1"),
        ([2.0, 2], r"shape\[0\] must be a positive integer, got 2.0"),
        ([2, True], r"shape\[1\] must be a positive integer, got True"),
        ([2, "3"], r"shape\[1\] must be a positive integer"),
        ("22", "expected a sequence of positive integers"),
        (4, "expected a sequence of positive integers"),
    ],
)
def test_grid_bad_shape(shape, match):
    with pytest.raises(PartitionError, match=match):
        GridPartition([0, 0], [1, 1], shape)


def test_grid_bad_bounds():
    with pytest.raises(PartitionError, match=r"lower\[1\] = 1 must be smaller than upper\[1\] = 1"):
        GridPartition([0, 1], [1, 1], [2, 2])
    with pytest.raises(PartitionError, match=r"lower\[0\] = 2 must be smaller than upper\[0\] = 1"):
        GridPartition([2, 0], [1, 1], [2, 2])
    with pytest.raises(DimensionError, match="same length, got 2, 2, 3"):
        GridPartition([0, 0], [1, 1], [2, 2, 2])
    with pytest.raises(DimensionError, match="at least one dimension"):
        GridPartition([], [], [])
    with pytest.raises(NonFiniteError, match="finite"):
        GridPartition([0, float("nan")], [1, 1], [2, 2])


def test_grid_unknown_cells_and_facets():
    G = GridPartition([0, 0], [2, 2], [2, 2])
    for bad in [(2, 0), (0, -1), (0,), (0, 0, 0), "00", 0, (0.0, 1), (True, 0), [0, 0]]:
        with pytest.raises(PartitionError, match="is not a cell of the 2x2 grid"):
            G.cell(bad)
        with pytest.raises(PartitionError, match="is not a cell"):
            G.neighbor(bad, 0)
        with pytest.raises(PartitionError, match="is not a cell"):
            G.center(bad)
    for bad in [4, -1, 1.0, "E", True]:
        with pytest.raises(PartitionError, match="out of range"):
            G.neighbor((0, 0), bad)
    with pytest.raises(PartitionError, match="is not a cell"):
        G.shared_facet((0, 0), (5, 5))


def test_grid_numpy_ids_give_int_ids():
    G = GridPartition([0, 0], [2, 2], [2, 2])
    t = G.neighbor((np.int64(0), np.int64(1)), 1)
    assert t == (1, 1) and all(type(i) is int for i in t)


def test_grid_shared_facet_not_adjacent():
    G = GridPartition([0, 0], [3, 3], [3, 3])
    for s, t in [((0, 0), (1, 1)), ((0, 0), (2, 0)), ((1, 1), (1, 1))]:
        with pytest.raises(PartitionError, match="not adjacent"):
            G.shared_facet(s, t)


def test_grid_locate_outside():
    G = GridPartition([0, 0], [1, 1], [2, 2])
    for x in ([1 + F(1, 10**30), 0], [-0.5, 0.5], [0.5, 2]):
        with pytest.raises(OutsideDomainError, match="outside the domain"):
            G.locate(x)
    with pytest.raises(DimensionError, match="3 coordinates"):
        G.locate([0, 0, 0])


# --------------------------------------------------------------------------- polytopic
TRI_LOW = Polytope.from_vrep([[0, 0], [1, 0], [1, 1]])
TRI_UP = Polytope.from_vrep([[0, 0], [1, 1], [0, 1]])


def strip():
    """Three quadrilaterals side by side with slanted shared edges, over [0, 3] x [0, 1]."""
    a = F(4, 3)
    c = F(5, 3)
    return [
        Polytope.from_vrep([[0, 0], [1, 0], [a, 1], [0, 1]]),
        Polytope.from_vrep([[1, 0], [2, 0], [c, 1], [a, 1]]),
        Polytope.from_vrep([[2, 0], [3, 0], [3, 1], [c, 1]]),
    ]


def test_square_split_into_two_triangles():
    P = PolytopePartition([TRI_LOW, TRI_UP])
    assert P.cells == (0, 1) and len(P) == 2 and P.n == 2
    assert P.domain.is_equivalent(Polytope.box([0, 0], [1, 1]))
    (i, t), = P.neighbors(0).items()
    assert t == 1 and facet_points(TRI_LOW, i) == {(0, 0), (1, 1)}
    i0, i1 = P.shared_facet(0, 1)
    assert TRI_LOW.A[i0] == tuple(-x for x in TRI_UP.A[i1])
    check_shared_facets(P)
    assert P.candidate_edges() == [(0, 1, i0), (1, 0, i1)]
    assert P.center(0) == (F(2, 3), F(1, 3))
    assert P.locate([F(1, 2), F(1, 2)]) == 0  # on the diagonal: lowest-numbered cell
    assert P.locate([0, 0]) == 0 and P.locate([1, 1]) == 0
    assert P.locate([0, 1]) == 1 and P.locate([F(1, 4), F(3, 4)]) == 1
    assert P.locate([1, 0]) == 0
    assert sum(1 for k in range(TRI_LOW.num_facets) if P.neighbor(0, k) is None) == 2
    assert repr(P) == "PolytopePartition(2 cells in R^2)"


def test_strip_of_polygons():
    cells = strip()
    P = PolytopePartition(cells)
    assert P.domain.is_equivalent(Polytope.box([0, 0], [3, 1]))
    assert sum((C.volume for C in cells), F(0)) == 3
    assert set(P.neighbors(0).values()) == {1}
    assert set(P.neighbors(1).values()) == {0, 2}
    assert set(P.neighbors(2).values()) == {1}
    check_shared_facets(P)
    i0, _ = P.shared_facet(0, 1)
    assert facet_points(cells[0], i0) == {(1, 0), (F(4, 3), 1)}
    with pytest.raises(PartitionError, match="not adjacent"):
        P.shared_facet(0, 2)
    with pytest.raises(PartitionError, match="not adjacent"):
        P.shared_facet(1, 1)
    assert len(P.candidate_edges()) == 4
    assert P.locate([F(7, 6), F(1, 2)]) == 0  # on the facet shared by 0 and 1
    assert P.locate([F(4, 3), 1]) == 0  # corner shared by 0 and 1
    assert P.locate([F(5, 3), 1]) == 1  # corner shared by 1 and 2
    assert P.locate([2, 0]) == 1
    assert P.locate([F(5, 2), F(1, 2)]) == 2
    assert P.locate([3, 1]) == 2
    for x in ([3, F(11, 10)], [-0.001, 0.5]):
        with pytest.raises(OutsideDomainError, match="outside the domain"):
            P.locate(x)


def test_polytope_partition_3d_boxes():
    boxes = [Polytope.box([0, 0, 0], [1, 1, 1]), Polytope.box([1, 0, 0], [2, 1, 1])]
    P = PolytopePartition(boxes, domain=Polytope.box([0, 0, 0], [2, 1, 1]))
    assert P.neighbor(0, 1) == 1 and P.neighbor(1, 0) == 0
    assert P.shared_facet(0, 1) == (1, 0)
    assert P.locate([1, F(1, 2), F(1, 2)]) == 0
    check_shared_facets(P)


def test_polytope_partition_overlap():
    with pytest.raises(PartitionError, match="cells 0 and 1 overlap"):
        PolytopePartition([Polytope.box([0, 0], [F(3, 2), 1]), Polytope.box([1, 0], [2, 1])])
    with pytest.raises(PartitionError, match="overlap"):
        PolytopePartition([Polytope.box([0, 0], [2, 1]), TRI_LOW, Polytope.box([0, 1], [2, 2])])


def test_polytope_partition_tiny_overlap_is_named_an_overlap():
    # The overlap is 1e-30 wide: below float resolution, but the check is exact.
    eps = F(1, 10**30)
    with pytest.raises(PartitionError, match="cells 0 and 1 overlap"):
        PolytopePartition([Polytope.box([0, 0], [1 + eps, 1]), Polytope.box([1, 0], [2, 1])])
    with pytest.raises(PartitionError, match="cells 1 and 2 overlap"):
        PolytopePartition(
            [Polytope.box([0, 0], [1, 1]), Polytope.box([1, 0], [2 + eps, 1]), Polytope.box([2, 0], [3, 1])]
        )


def test_polytope_partition_gap():
    with pytest.raises(PartitionError, match="a gap"):
        PolytopePartition([Polytope.box([0, 0], [1, 1])], domain=Polytope.box([0, 0], [2, 1]))
    # an L of three squares: their hull (the default domain) is not covered
    L = [Polytope.box([0, 0], [1, 1]), Polytope.box([1, 0], [2, 1]), Polytope.box([0, 1], [1, 2])]
    with pytest.raises(PartitionError, match="do not cover the domain"):
        PolytopePartition(L)
    with pytest.raises(PartitionError, match="sticks out of the domain"):
        PolytopePartition([Polytope.box([0, 0], [2, 1])], domain=Polytope.box([0, 0], [1, 1]))


def test_polytope_partition_t_junction():
    cells = [Polytope.box([0, 0], [1, 2]), Polytope.box([1, 0], [2, 1]), Polytope.box([1, 1], [2, 2])]
    with pytest.raises(PartitionError, match="not facet-to-facet"):
        PolytopePartition(cells)
    # a 3-D T-junction: one big face against two halves
    cells3 = [
        Polytope.box([0, 0, 0], [1, 2, 1]),
        Polytope.box([1, 0, 0], [2, 1, 1]),
        Polytope.box([1, 1, 0], [2, 2, 1]),
    ]
    with pytest.raises(PartitionError, match="T-junction"):
        PolytopePartition(cells3)


def test_polytope_partition_bad_arguments():
    for bad in ([], TRI_LOW, None):
        with pytest.raises(PartitionError, match="non-empty list of Polytope"):
            PolytopePartition(bad)
    with pytest.raises(PartitionError, match="cell 0: expected a Polytope, got str"):
        PolytopePartition("cells")
    with pytest.raises(PartitionError, match="cell 1: expected a Polytope, got list"):
        PolytopePartition([TRI_LOW, [[0, 0], [1, 1], [0, 1]]])
    with pytest.raises(DimensionError, match="cell 1 lives in R\\^3"):
        PolytopePartition([TRI_LOW, Polytope.box([0, 0, 0], [1, 1, 1])])
    with pytest.raises(DimensionError, match="domain lives in R\\^3"):
        PolytopePartition([TRI_LOW, TRI_UP], domain=Polytope.box([0, 0, 0], [1, 1, 1]))


def test_polytope_partition_unknown_cells_and_facets():
    P = PolytopePartition([TRI_LOW, TRI_UP])
    for bad in [2, -1, 1.0, True, "0", (0,), [0], None]:
        with pytest.raises(PartitionError, match="is not a cell of this partition"):
            P.cell(bad)
        with pytest.raises(PartitionError, match="is not a cell"):
            P.neighbor(bad, 0)
        with pytest.raises(PartitionError, match="is not a cell"):
            P.shared_facet(0, bad)
    for bad in [3, -1, 1.0, True, "0"]:
        with pytest.raises(PartitionError, match="out of range for cell 0"):
            P.neighbor(0, bad)
    assert P.neighbor(np.int64(0), np.int64(0)) in (None, 1)


@pytest.mark.parametrize("cid", [(1.0, 0), (True, 0), (np.True_, 0), (0, 2.0), (3, 0), (0,), (0, 0, 0), [0, 0]])
def test_grid_ids_that_hash_like_a_cell_are_not_cells(cid):
    # 1.0 and True hash and compare like 1: a lookup in the set of cells alone would accept them.
    G = GridPartition([0, 0], [3, 3], [3, 3])
    with pytest.raises(PartitionError):
        G.cell(cid)
    with pytest.raises(PartitionError):
        G.neighbors(cid)
    assert G.cell((np.int64(1), 0)) is G.cell((1, 0))
