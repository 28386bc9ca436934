"""Unit tests of the exact polytope layer against hand-computed cases, and its error paths."""

from __future__ import annotations

import doctest
from fractions import Fraction as F  # noqa: N817 (short exact literals)
from itertools import combinations

import numpy as np
import pytest

import prts_verify.geometry.polytope as polytope_module
from prts_verify.errors import (
    DegeneratePolytopeError,
    DimensionError,
    EmptyPolytopeError,
    FloatResolutionError,
    InexactInputError,
    NonFiniteError,
    UnboundedError,
)
from prts_verify.geometry import Facet, Polytope
from prts_verify.geometry.exact import affine_dim, det, dot, rank


def vset(P: Polytope, ids) -> set:
    return {P.vertices[j] for j in ids}


def check_triangulation(P: Polytope) -> None:
    """Exact volume sum, positive simplices, polytope vertices only, disjoint interiors."""
    simplices = P.triangulate()
    assert simplices
    for s in simplices:
        assert len(s) == P.n + 1 and len(set(s)) == P.n + 1
        assert all(0 <= j < P.num_vertices for j in s)
        assert P.simplex_volume(s) > 0
    assert sum((P.simplex_volume(s) for s in simplices), F(0)) == P.volume
    polys = [Polytope.from_vrep([P.vertices[j] for j in s]) for s in simplices]
    for a, b in combinations(polys, 2):
        assert not a.interiors_intersect(b)


# --------------------------------------------------------------------------- hand cases
def test_unit_square():
    P = Polytope.from_vrep([[0, 0], [1, 0], [0, 1], [1, 1], [F(1, 2), F(1, 2)]])
    assert P.n == 2 and P.num_facets == 4 and P.num_vertices == 4
    assert P.vertices == ((0, 0), (0, 1), (1, 0), (1, 1))
    assert P.volume == 1
    assert P.centroid == (F(1, 2), F(1, 2))
    assert P.is_equivalent(Polytope.box([0, 0], [1, 1]))
    assert set(zip(P.A, P.b)) == {((-1, 0), 0), ((1, 0), 1), ((0, -1), 0), ((0, 1), 1)}
    for i, a in enumerate(P.A):
        # the two vertices maximizing the normal direction are the facet's vertices
        assert vset(P, P.V[i]) == {v for v in P.vertices if dot(a, v) == P.b[i]}
        assert len(P.V[i]) == 2
    assert all(len(w) == 2 for w in P.W)
    assert len(P.triangulate()) == 2
    check_triangulation(P)


def test_box_facet_order_and_closed_form():
    P = Polytope.box([0, F(-1, 3)], [2, 1])
    assert P.A == ((-1, 0), (1, 0), (0, -1), (0, 1))
    assert P.b == (0, 2, F(1, 3), 1)
    assert P.volume == F(8, 3)
    # +x_1 side (facet 1) holds the two vertices with x_1 = 2
    assert vset(P, P.V[1]) == {(2, F(-1, 3)), (2, 1)}
    assert vset(P, P.V[2]) == {(0, F(-1, 3)), (2, F(-1, 3))}
    # the closed form agrees with the cdd route
    Q = Polytope.from_vrep(list(P.vertices))
    assert Q.is_equivalent(P) and Q.vertices == P.vertices and Q.volume == P.volume


def test_hexagon_by_hand():
    pts = [(2, 0), (-2, 0), (1, 1), (-1, 1), (1, -1), (-1, -1)]
    P = Polytope.from_vrep(pts)
    assert P.vertices == tuple(sorted(tuple(F(x) for x in p) for p in pts))
    assert P.num_facets == 6 and P.volume == 6
    assert P.centroid == (0, 0)
    expected = {
        ((1, 1), 2): {(2, 0), (1, 1)},
        ((1, -1), 2): {(2, 0), (1, -1)},
        ((-1, 1), 2): {(-2, 0), (-1, 1)},
        ((-1, -1), 2): {(-2, 0), (-1, -1)},
        ((0, 1), 1): {(1, 1), (-1, 1)},
        ((0, -1), 1): {(1, -1), (-1, -1)},
    }
    got = {(a, bi): vset(P, P.V[i]) for i, (a, bi) in enumerate(zip(P.A, P.b))}
    assert got == expected
    # W by hand: (2,0) sits on the two slanted right facets, (1,1) on x2 = 1 and x1 + x2 = 2
    for j, v in enumerate(P.vertices):
        facet_rows = {(P.A[i], P.b[i]) for i in P.W[j]}
        assert facet_rows == {k for k, vs in expected.items() if v in vs}
    assert len(P.triangulate()) == 4
    check_triangulation(P)
    # outward: slack at the centroid is b_i (origin) > 0
    assert P.slack([0, 0]) == P.b


def test_cube_3d():
    corners = [(x, y, z) for x in (0, 2) for y in (0, 2) for z in (0, 2)]
    P = Polytope.from_vrep([*corners, (1, 1, 1)])
    assert P.num_vertices == 8 and P.num_facets == 6
    assert P.volume == 8
    assert all(len(Vi) == 4 for Vi in P.V) and all(len(Wj) == 3 for Wj in P.W)
    simplices = P.triangulate()
    assert len(simplices) == 6
    # every simplex of the pulling triangulation has the pulled vertex 0 = (0,0,0)
    assert all(0 in s for s in simplices)
    assert all(P.simplex_volume(s) == F(8, 6) for s in simplices)
    check_triangulation(P)
    assert P.is_equivalent(Polytope.box([0, 0, 0], [2, 2, 2]))


def test_octahedron_and_square_pyramid_degenerate_vertices():
    O = Polytope.from_vrep([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]])
    assert O.num_facets == 8 and O.volume == F(4, 3)
    assert all(len(w) == 4 for w in O.W)  # every vertex on 4 > n facets
    assert set(O.b) == {1} and all(sorted(map(abs, a)) == [1, 1, 1] for a in O.A)
    assert len(O.triangulate()) == 4  # vertex 0 = (-1,0,0) coned over the 4 far triangles
    check_triangulation(O)
    Y = Polytope.from_vrep([[0, 0, 0], [2, 0, 0], [0, 2, 0], [2, 2, 0], [1, 1, 3]])
    assert Y.num_facets == 5 and Y.volume == 4  # base 4, height 3
    apex = Y.vertices.index((1, 1, 3))
    assert len(Y.W[apex]) == 4
    check_triangulation(Y)


def test_simplex_triangulates_to_itself():
    P = Polytope.from_vrep([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    assert P.triangulate() == ((0, 1, 2, 3),)
    assert P.volume == F(1, 6)
    T = Polytope.from_vrep([[0, 0], [3, 0], [0, 4]])
    assert T.triangulate() == ((0, 1, 2),)
    assert T.volume == 6


def test_non_axis_aligned_polygon_with_fractions():
    pts = [(F(1, 3), 0), (2, F(1, 3)), (F(5, 3), F(7, 4)), (0, F(2, 5))]
    P = Polytope.from_vrep(pts)
    assert P.num_vertices == 4 and P.num_facets == 4
    # shoelace by hand in the cyclic order given
    area = F(0)
    for (x0, y0), (x1, y1) in zip(pts, pts[1:] + pts[:1]):
        area += F(x0) * F(y1) - F(x1) * F(y0)
    assert P.volume == abs(area) / 2
    # every row normalized to max-abs 1, each pair of consecutive points on one facet
    assert all(max(abs(x) for x in a) == 1 for a in P.A)
    edges = {frozenset({p, q}) for p, q in zip(pts, pts[1:] + pts[:1])}
    facet_sets = {frozenset(vset(P, Vi)) for Vi in P.V}
    assert facet_sets == {frozenset(tuple(F(x) for x in p) for p in e) for e in edges}
    check_triangulation(P)


def test_redundant_rows_dropped_and_normalized():
    # the triangle x >= 0, y >= 0, x + y <= 1, plus a scaled copy and a loose row
    A = [[-3, 0], [0, -1], [2, 2], [1, 1], [1, 0]]
    b = [0, 0, 2, 5, 7]
    P = Polytope.from_hrep(A, b)
    assert set(zip(P.A, P.b)) == {((-1, 0), 0), ((0, -1), 0), ((1, 1), 1)}
    assert P.vertices == ((0, 0), (0, 1), (1, 0))


def test_exact_strings_accepted():
    P = Polytope.from_hrep([["1", "0"], ["0", "1"], ["-1/3", "-1/3"]], ["1", "1/2", "0"])
    assert P.vertices == ((F(-1, 2), F(1, 2)), (1, -1), (1, F(1, 2)))
    assert P.contains(["1/2", "1/4"])
    Q = Polytope.from_vrep([["0", "0"], ["1/3", "0"], ["0", "0.5"]])
    assert Q.volume == F(1, 12)


def test_contains_and_slack():
    P = Polytope.from_vrep([[0, 0], [1, 0], [0, 1]])
    assert P.contains([F(1, 2), F(1, 2)])
    assert not P.contains([F(1, 2), F(1, 2)], strict=True)
    assert P.contains([F(1, 4), F(1, 4)], strict=True)
    assert not P.contains([F(1, 2), F(1, 2) + F(1, 10**20)])
    assert all(s > 0 for s in P.slack(P.centroid))
    with pytest.raises(DimensionError, match="3 coordinates"):
        P.contains([0, 0, 0])
    with pytest.raises(DimensionError, match="1 coordinates"):
        P.slack([0])


def test_translate_keeps_structure():
    P = Polytope.from_vrep([[0, 0], [2, 0], [1, 1]])
    Q = P.translate([F(1, 3), -1])
    assert Q.A == P.A and Q.volume == P.volume and Q.V == P.V
    assert Q.is_equivalent(Polytope.from_vrep([[F(1, 3), -1], [F(7, 3), -1], [F(4, 3), 0]]))
    with pytest.raises(InexactInputError):
        P.translate([0.5, 0])


def test_interiors_intersect():
    a = Polytope.box([0, 0], [1, 1])
    assert not a.interiors_intersect(Polytope.box([1, 0], [2, 1]))  # shared facet only
    assert not a.interiors_intersect(Polytope.box([1, 1], [2, 2]))  # shared corner only
    assert a.interiors_intersect(Polytope.box([1 - F(1, 10**30), 0], [2, 1]))
    with pytest.raises(DimensionError, match="differ"):
        a.interiors_intersect(Polytope.box([0], [1]))


def test_is_equivalent():
    P = Polytope.from_vrep([[0, 0], [1, 0], [0, 1]])
    assert P.is_equivalent(Polytope.from_hrep([[-1, 0], [0, -2], [5, 5]], [0, 0, 5]))
    assert not P.is_equivalent(Polytope.from_vrep([[0, 0], [1, 0], [0, 2]]))
    assert not P.is_equivalent(Polytope.box([0, 0, 0], [1, 1, 1]))
    with pytest.raises(DimensionError, match="expected a Polytope"):
        P.is_equivalent("triangle")


def test_facets():
    P = Polytope.from_vrep([[0, 0], [2, 0], [0, 2]])
    assert all(isinstance(f, Facet) for f in P.facets)
    for i, f in enumerate(P.facets):
        assert f.index == i and f.normal == P.A[i] and f.offset == P.b[i] and f.vertex_ids == P.V[i]
        u = f.unit_normal_float
        assert np.isclose(np.linalg.norm(u), 1.0)
        assert not u.flags.writeable and not f.normal_float.flags.writeable


def test_chebyshev_center():
    c, r = Polytope.box([0, 0], [2, 2]).chebyshev_center()
    assert np.allclose(c, [1, 1]) and np.isclose(r, 1.0)
    c, r = Polytope.box([0, 0], [4, 1]).chebyshev_center()  # centre not unique along x_1
    assert np.isclose(r, 0.5) and np.isclose(c[1], 0.5) and 0.5 - 1e-9 <= c[0] <= 3.5 + 1e-9
    # right triangle with legs 3 and 4: inradius (3 + 4 - 5) / 2 = 1, centre (1, 1)
    c, r = Polytope.from_vrep([[0, 0], [3, 0], [0, 4]]).chebyshev_center()
    assert np.allclose(c, [1, 1]) and np.isclose(r, 1.0)
    assert not c.flags.writeable


def test_float_views_read_only_and_rounded():
    P = Polytope.from_vrep([[F(1, 3), 0], [1, F(1, 7)], [0, F(2, 3)]])
    views = {
        "A_float": (P.A_float, P.A),
        "b_float": (P.b_float, P.b),
        "vertices_float": (P.vertices_float, P.vertices),
        "centroid_float": (P.centroid_float, P.centroid),
    }
    for name, (arr, exact) in views.items():
        assert arr.dtype == np.float64, name
        assert np.array_equal(arr, np.vectorize(float)(np.array(exact, dtype=object))), name
        with pytest.raises(ValueError, match="read-only"):
            arr.flat[0] = 1.0
        assert arr is getattr(P, name)  # cached, not rebuilt
    assert P.A_float.shape == (P.num_facets, 2) and P.vertices_float.shape == (3, 2)
    assert P.centroid_float[0] == float(F(4, 9))
    U = P.unit_normals_float
    assert np.allclose(np.linalg.norm(U, axis=1), 1.0) and not U.flags.writeable


def test_contains_float():
    P = Polytope.box([0, 0], [1, 1])
    got = P.contains_float(np.array([[0.5, 0.5], [1.0, 1.0], [1.1, 0.5], [1.0 + 1e-13, 0]]))
    assert got.tolist() == [True, True, False, True]


def test_repr():
    P = Polytope.box([0, 0], [1, 1])
    assert repr(P) == "Polytope(n=2, facets=4, vertices=4)"
    assert "volume 1" in P._repr_html_()


def test_doctests_polytope_module():
    res = doctest.testmod(polytope_module, verbose=False)
    assert res.attempted > 0 and res.failed == 0


# --------------------------------------------------------------------------- float entry
def test_from_float_is_lossless():
    P = Polytope.from_float_vrep([[0.0, 0.0], [0.1, 0.0], [0.0, 0.1]])
    assert (F(0.1), F(0)) in P.vertices
    assert F(0.1) != F(1, 10)
    Q = Polytope.from_float_hrep(np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, -1.0]]), np.array([0.1, 0.1, 0.0]))
    assert (F(0.1), F(0.1)) in Q.vertices
    # float arrays of integer values are fine in the float entry and rejected by the exact one
    with pytest.raises(InexactInputError, match="from_float"):
        Polytope.from_hrep(np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, -1.0]]), [0, 0, 0])


@pytest.mark.parametrize(
    "call",
    [
        lambda: Polytope.from_hrep([[1, 0], [0, 1], [-1, -1]], [1, 0.5, 0]),
        lambda: Polytope.from_hrep([[1, 0.0], [0, 1], [-1, -1]], [1, 1, 0]),
        lambda: Polytope.from_vrep([[0, 0], [1, 0], [0, 0.25]]),
        lambda: Polytope.from_vrep(np.array([[0, 0], [1, 0], [0, 1]], dtype=np.float32)),
        lambda: Polytope.box([0, 0], [1, np.float64(1)]),
    ],
)
def test_float_input_to_exact_constructors(call):
    with pytest.raises(InexactInputError, match="float") as info:
        call()
    assert isinstance(info.value, TypeError)


# --------------------------------------------------------------------------- bad input
def test_empty_from_h():
    with pytest.raises(EmptyPolytopeError, match="empty"):
        Polytope.from_hrep([[1, 0], [-1, 0], [0, 1], [0, -1]], [-1, -1, 1, 1])
    with pytest.raises(EmptyPolytopeError, match="no point"):
        Polytope.from_hrep([[1, 0], [0, 0], [0, 1], [-1, -1]], [1, -1, 1, 1])


def test_empty_from_h_with_few_rows_is_empty_not_unbounded():
    # x_1 <= -1 and x_1 >= 1: two rows in R^2 -- empty (hence bounded), not "unbounded".
    with pytest.raises(EmptyPolytopeError, match="empty"):
        Polytope.from_hrep([[1, 0], [-1, 0]], [-1, -1])
    with pytest.raises(EmptyPolytopeError, match="empty"):
        Polytope.from_hrep([[1, 1, 0], [-1, -1, 0]], [0, -1])


def test_unbounded_from_h():
    with pytest.raises(UnboundedError, match="cannot bound"):
        Polytope.from_hrep([[1, 0], [0, 1]], [1, 1])
    with pytest.raises(UnboundedError, match="unbounded"):
        Polytope.from_hrep([[1, 0], [0, 1], [1, 1]], [1, 1, 1])  # a cone
    with pytest.raises(UnboundedError, match="unbounded"):
        Polytope.from_hrep([[1, 0], [-1, 0], [1, 0]], [1, 1, 2])  # a slab (a line)
    with pytest.raises(UnboundedError, match="all of R"):
        Polytope.from_hrep([[0, 0], [0, 0], [0, 0]], [1, 1, 0])


def test_lower_dimensional_from_h_and_v():
    with pytest.raises(DegeneratePolytopeError, match="lower-dimensional"):
        Polytope.from_hrep([[1, 0], [-1, 0], [0, 1], [0, -1]], [0, 0, 1, 1])
    with pytest.raises(DegeneratePolytopeError, match="lower-dimensional"):
        Polytope.from_hrep([[1, 0], [0, 1], [-1, -1]], [0, 0, 0])  # a single point
    with pytest.raises(DegeneratePolytopeError, match="dimension 1 < 2"):
        Polytope.from_vrep([[0, 0], [1, 1], [2, 2]])
    with pytest.raises(DegeneratePolytopeError, match="dimension 2 < 3"):
        Polytope.from_vrep([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])
    with pytest.raises(DegeneratePolytopeError, match="dimension 0 < 2"):
        Polytope.from_vrep([[1, 1]])
    with pytest.raises(DegeneratePolytopeError, match="lower < upper"):
        Polytope.box([0, 1], [1, 1])


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_non_finite_entries(bad):
    with pytest.raises(NonFiniteError, match="finite"):
        Polytope.from_float_hrep([[bad, 0], [0, 1], [-1, -1]], [1, 1, 1])
    with pytest.raises(NonFiniteError, match="finite"):
        Polytope.from_float_hrep([[1, 0], [0, 1], [-1, -1]], [1, bad, 1])
    with pytest.raises(NonFiniteError, match="finite"):
        Polytope.from_float_vrep([[0, 0], [1, 0], [0, bad]])
    # the exact entries refuse any float, naming it
    with pytest.raises(InexactInputError, match="float"):
        Polytope.from_hrep([[bad, 0], [0, 1], [-1, -1]], [1, 1, 1])
    with pytest.raises(NonFiniteError, match="finite"):
        Polytope.from_float_vrep([[0, 0], [1, 0], [0, 1]]).contains([bad, 0])


def test_dimension_errors():
    with pytest.raises(DimensionError, match="3 rows but b has 2"):
        Polytope.from_hrep([[1, 0], [0, 1], [-1, -1]], [1, 1])
    with pytest.raises(DimensionError, match="different lengths"):
        Polytope.from_hrep([[1, 0], [0, 1], [-1]], [1, 1, 1])
    with pytest.raises(DimensionError, match="different lengths"):
        Polytope.from_vrep([[0, 0], [1, 0], [0, 1, 2]])
    with pytest.raises(DimensionError, match="at least one row"):
        Polytope.from_vrep([])
    with pytest.raises(DimensionError, match="empty"):
        Polytope.from_hrep([[], []], [1, 1])
    with pytest.raises(DimensionError, match="2-D array"):
        Polytope.from_vrep(np.zeros(3, dtype=int))
    with pytest.raises(DimensionError, match="sequence of rows"):
        Polytope.from_vrep(5)
    with pytest.raises(DimensionError, match=r"V\[1\]: expected a row"):
        Polytope.from_vrep([[0, 0], 3, [0, 1]])
    with pytest.raises(DimensionError, match="not an exact number"):
        Polytope.from_vrep([[0, 0], [1, 0], [0, "one"]])
    with pytest.raises(DimensionError, match="lower has 2 entries but upper has 1"):
        Polytope.box([0, 0], [1])
    with pytest.raises(DimensionError, match="at least one dimension"):
        Polytope.box([], [])


# --------------------------------------------------------------------------- exact helpers
def test_exact_linear_algebra():
    assert det([[2, 1], [1, 3]]) == 5
    assert det([[0, 1], [1, 0]]) == -1
    assert det([[1, 2], [2, 4]]) == 0
    assert det([[F(1, 2), 0, 0], [0, F(1, 3), 0], [1, 1, 6]]) == 1
    with pytest.raises(ValueError, match="not square"):
        det([[1, 2]])
    assert rank([[1, 2], [2, 4], [0, 1]]) == 2
    assert rank([]) == 0
    assert affine_dim([]) == -1 and affine_dim([(F(1), F(1))]) == 0
    assert affine_dim([(0, 0), (1, 1), (2, 2)]) == 1
    assert dot((F(1, 2), 3), (2, F(1, 3))) == 2


# --------------------------------------------------------------------------- number kinds (issue 17)
def test_sympy_rational_membership_is_exact():
    import sympy

    B = Polytope.box([0, 0], [F(1, 3), 1])
    x = sympy.Rational(10**20 + 1, 3 * 10**20)
    assert not B.contains([x, 0])  # was True: x went through float() and became 1/3's float
    assert B.contains([F(10**20 + 1, 3 * 10**20), 0]) is False
    P = Polytope.from_hrep([[1, 0], [0, 1], [-1, -1]], [sympy.Rational(1, 3), 1, 0])
    assert (F(1, 3), F(-1, 3)) in P.vertices


def test_decimal_is_exact_input():
    from decimal import Decimal

    B = Polytope.box([Decimal("0.1"), 0], [Decimal("0.3"), 1])  # was a DimensionError
    assert B.volume == F(1, 5) and B.vertices[0] == (F(1, 10), 0)
    P = Polytope.from_vrep([[0, 0], [Decimal("0.1"), 0], [0, Decimal("1E-30")]])
    assert (0, F(1, 10**30)) in P.vertices


def test_arbitrary_precision_floats_need_the_float_entry():
    import sympy

    x = sympy.Float("0.1", 40)
    with pytest.raises(InexactInputError, match="Float") as info:
        Polytope.from_vrep([[0, 0], [x, 0], [0, 1]])
    assert "from_float" in str(info.value)
    with pytest.raises(InexactInputError, match="Float"):
        Polytope.box([0, 0], [x, 1])
    with pytest.raises(InexactInputError, match="Float"):
        Polytope.box([0, 0], [1, 1]).translate([x, 0])
    P = Polytope.from_float_vrep([[0, 0], [x, 0], [0, 1]])
    assert (F(str(sympy.Rational(x))), 0) in P.vertices  # all 40 digits' binary value, not 0.1's float


def test_gmpy2_numbers():
    gmpy2 = pytest.importorskip("gmpy2")
    P = Polytope.from_vrep([[gmpy2.mpq(1, 3), 0], [1, gmpy2.mpz(0)], [0, gmpy2.mpq(2, 3)]])
    assert P.vertices == ((0, F(2, 3)), (F(1, 3), 0), (1, 0))
    with pytest.raises(InexactInputError, match="mpfr"):
        Polytope.from_hrep([[1, 0], [0, 1], [-1, -1]], [gmpy2.mpfr(1), 1, 0])


# --------------------------------------------------------------------------- thin polytopes (issue 17)
THIN = {
    # the float LP returned radius -0.0 and a centre outside on every one of these
    "3-D simplex of height 1e-30": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, F(1, 10**30)]],
    "tilted 3-D simplex of height 1e-30": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [F(1, 3), F(1, 3), F(1, 10**30)]],
    "4-D simplex of height 1e-15": [[0, 0, 0, 0], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [F(1, 4), F(1, 4), F(1, 4), F(1, 10**15)]],
    "4-D simplex of height 1e-22": [[0, 0, 0, 0], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [F(1, 4), F(1, 4), F(1, 4), F(1, 10**22)]],
}
SUB_FLOAT = {
    # no float point lies strictly inside these at all near their centre
    "[1e12, 1e12 + 1e-6]": [[10**12], [10**12 + F(1, 10**6)]],
    "2-D sliver of width 1e-20": [[0, 0], [1, F(1, 3)], [F(1, 2), F(1, 6) + F(1, 10**20)]],
    "3-D sliver of width 1e-17 at (1, 1, 1)": [[1, 1, 1], [2, F(4, 3), 1], [F(3, 2), F(7, 6) + F(1, 10**17), 1], [1, 1, 2]],
}


def _ball_fits(P, c, r):
    """Exact check that the ball B(c, r) lies in P: slack_i >= r ||n_i|| <=> slack_i^2 >= r^2 ||n_i||^2."""
    xs = [F(float(v)) for v in c]
    for a, bi in zip(P.A, P.b):
        s = bi - sum((x * y for x, y in zip(a, xs)), F(0))
        if s <= 0 or s * s < F(r) ** 2 * sum((x * x for x in a), F(0)):
            return False
    return True


@pytest.mark.parametrize("name", sorted(THIN))
def test_chebyshev_center_thin_polytopes(name):
    P = Polytope.from_vrep(THIN[name])
    c, r = P.chebyshev_center()
    assert r > 0 and P.contains(c, strict=True) and _ball_fits(P, c, r)
    x = P.interior_point()
    assert P.contains(x, strict=True) and all(type(v) is F for v in x)


@pytest.mark.parametrize("name", sorted(SUB_FLOAT))
def test_chebyshev_center_below_float_resolution_raises(name):
    P = Polytope.from_vrep(SUB_FLOAT[name])
    with pytest.raises(FloatResolutionError, match="interior_point") as info:
        P.chebyshev_center()
    assert isinstance(info.value, ValueError)
    assert P.contains(P.interior_point(), strict=True)  # the exact answer exists


def test_chebyshev_radius_is_certified():
    P = Polytope.from_vrep([[0, 0], [3, 0], [0, 4]])
    c, r = P.chebyshev_center()
    assert _ball_fits(P, c, r) and r <= 1.0
    B = Polytope.box([0, 0, 0], [2, 2, 2])
    c, r = B.chebyshev_center()
    assert r == 1.0 and c.tolist() == [1.0, 1.0, 1.0]
    assert Polytope.box([0], [F(1, 10**30)]).interior_point() == (F(1, 2 * 10**30),)


def test_repr_html_of_a_huge_exact_volume():
    # a triangle whose volume has 4772 denominator digits: str() of it raises ValueError
    # (Python's int-to-str digit limit), as did _repr_html_ on cddlib's samplelp3
    tiny = F(1, 3**5000)
    P = Polytope.from_vrep([[0, 0], [tiny, 0], [0, tiny]])
    assert P.volume == F(1, 2 * 3**10000)
    html = P._repr_html_()
    assert "volume 3.06495e-4772 (exact: 1-digit numerator / 4772-digit denominator)" in html
    B = Polytope.box([0], [10**5000])
    assert "volume 1.00000e+5000 (exact: 5001-digit numerator" in B._repr_html_()
    assert "volume 1/2" in Polytope.from_vrep([[0, 0], [1, 0], [0, 1]])._repr_html_()  # short: exact
