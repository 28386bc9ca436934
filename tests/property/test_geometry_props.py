"""Property tests of the exact polytope layer on exact rational inputs.

Point clouds (2-D and 3-D, a few points) give polytopes through ``Polytope.from_vrep``;
H-representations are built from a known polytope plus redundant rows. Oracles: the
round trips, incidence counts, outward slack at the centroid, exact triangulation volume
against scipy's float hull volume and the box closed form.
"""

from __future__ import annotations

from fractions import Fraction
from itertools import combinations, product

import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull

from prts_verify.errors import InexactInputError
from prts_verify.geometry import Polytope
from prts_verify.geometry.exact import affine_dim, dot

COORD = st.fractions(min_value=-3, max_value=3, max_denominator=6)
POS = st.fractions(min_value=Fraction(1, 6), max_value=3, max_denominator=6)


def clouds(n: int, min_size: int | None = None, max_size: int = 7):
    return st.lists(
        st.tuples(*[COORD] * n), min_size=min_size or n + 1, max_size=max_size, unique=True
    )


# Small integer lattices give degenerate polytopes: non-simplicial facets, vertices on more
# than n facets, many coplanar and interior points.
lattice3 = st.lists(st.tuples(*[st.integers(0, 2)] * 3), min_size=4, max_size=9, unique=True)
any_cloud = st.one_of(clouds(2, max_size=8), clouds(3, max_size=7), lattice3)


def hull(points) -> Polytope:
    assume(affine_dim([tuple(Fraction(x) for x in p) for p in points]) == len(points[0]))
    return Polytope.from_vrep(points)


@st.composite
def boxes(draw, n=None):
    n = n or draw(st.integers(1, 3))
    lo = draw(st.tuples(*[COORD] * n))
    w = draw(st.tuples(*[POS] * n))
    return lo, tuple(a + d for a, d in zip(lo, w))


@st.composite
def redundant_hreps(draw):
    """(P, A, b): the minimal H-rep of a random P, shuffled and scaled, plus redundant rows."""
    P = hull(draw(any_cloud))
    rows = [(list(a), bi) for a, bi in zip(P.A, P.b)]
    extra = []
    for _ in range(draw(st.integers(0, 3))):
        kind = draw(st.sampled_from(["shift", "scale", "combo"]))
        i = draw(st.integers(0, P.num_facets - 1))
        a, bi = rows[i]
        if kind == "shift":  # a facet pushed outward: implied, not a facet
            extra.append((a, bi + draw(POS)))
        elif kind == "scale":  # a positive multiple of a facet row: the same half-space
            s = draw(POS)
            extra.append(([s * x for x in a], s * bi))
        else:  # a positive combination of two rows is implied by them
            j = draw(st.integers(0, P.num_facets - 1))
            lam, mu = draw(POS), draw(POS)
            c, cj = rows[j]
            comb = [lam * x + mu * y for x, y in zip(a, c)]
            assume(any(x != 0 for x in comb))
            extra.append((comb, lam * bi + mu * cj))
    scaled = [([s * x for x in a], s * bi) for (a, bi), s in zip(rows, draw(st.lists(POS, min_size=len(rows), max_size=len(rows))))]
    allrows = draw(st.permutations(scaled + extra))
    return P, [r[0] for r in allrows], [r[1] for r in allrows]


# --------------------------------------------------------------------------- round trips
@given(any_cloud)
@example([(0, 0), (1, 0), (0, 1), (Fraction(1, 3), Fraction(1, 3))])
def test_v_to_h_to_v_round_trip(points):
    P = hull(points)
    exact_pts = {tuple(Fraction(x) for x in p) for p in points}
    assert set(P.vertices) <= exact_pts  # no new vertices
    assert all(P.contains(p) for p in exact_pts)  # nothing lost
    assert list(P.vertices) == sorted(P.vertices)
    Q = Polytope.from_hrep(P.A, P.b)
    assert Q.is_equivalent(P) and P.is_equivalent(Q)
    assert Q.vertices == P.vertices
    R = Polytope.from_vrep(list(Q.vertices))
    assert R.is_equivalent(P) and R.vertices == P.vertices  # (facet order is not canonical)


@given(redundant_hreps())
def test_h_to_v_to_h_round_trip(case):
    P, A, b = case
    Q = Polytope.from_hrep(A, b)
    assert Q.is_equivalent(P) and Q.vertices == P.vertices
    assert Q.num_facets == P.num_facets  # every redundant row removed
    R = Polytope.from_vrep(list(Q.vertices))
    assert R.is_equivalent(Q) and R.vertices == Q.vertices
    # the input system holds at every vertex, tightly on >= n rows
    for v in Q.vertices:
        slacks = [bi - dot(a, v) for a, bi in zip(A, b)]
        assert min(slacks) >= 0
        assert sum(1 for s in slacks if s == 0) >= Q.n


@given(boxes())
def test_box_matches_hull_of_corners(lohi):
    lo, hi = lohi
    B = Polytope.box(lo, hi)
    corners = list(product(*zip(lo, hi)))
    C = Polytope.from_vrep(corners)
    assert C.is_equivalent(B) and C.vertices == B.vertices
    vol = Fraction(1)
    for a, c in zip(lo, hi):
        vol *= c - a
    assert B.volume == vol and C.volume == vol  # closed form and triangulation agree
    assert B.A == C.A or set(zip(B.A, B.b)) == set(zip(C.A, C.b))


# --------------------------------------------------------------------------- structure
@given(any_cloud)
@example([(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 1)])
def test_incidence_counts_and_outward_normals(points):
    P = hull(points)
    n = P.n
    assert all(len(Vi) >= n for Vi in P.V)
    assert all(len(Wj) >= n for Wj in P.W)
    for i, Vi in enumerate(P.V):
        assert list(Vi) == sorted(Vi)
        assert affine_dim([P.vertices[j] for j in Vi]) == n - 1  # a facet, not a lower face
        assert max(abs(x) for x in P.A[i]) == 1
    # V and W are transposes of one incidence relation, which is equality in the row
    pairs_V = {(i, j) for i, Vi in enumerate(P.V) for j in Vi}
    pairs_W = {(i, j) for j, Wj in enumerate(P.W) for i in Wj}
    exact = {(i, j) for i in range(P.num_facets) for j in range(P.num_vertices) if dot(P.A[i], P.vertices[j]) == P.b[i]}
    assert pairs_V == pairs_W == exact
    # outward normals: strictly positive slack at the (interior) vertex centroid
    assert all(s > 0 for s in P.slack(P.centroid))
    assert all(min(P.slack(v)) == 0 for v in P.vertices)


@given(any_cloud, st.tuples(COORD, COORD, COORD))
def test_translation(points, d):
    P = hull(points)
    d = d[: P.n]
    Q = P.translate(d)
    moved = Polytope.from_vrep([tuple(x + y for x, y in zip(v, d)) for v in P.vertices])
    assert Q.is_equivalent(moved) and Q.vertices == moved.vertices
    assert Q.volume == P.volume and Q.V == P.V


# --------------------------------------------------------------------------- triangulation
@given(any_cloud)
@example([(0, 0), (2, 0), (0, 2), (2, 2), (1, 3)])
def test_triangulation_volumes(points):
    P = hull(points)
    simplices = P.triangulate()
    for s in simplices:
        assert len(set(s)) == P.n + 1 and all(0 <= j < P.num_vertices for j in s)
        assert P.simplex_volume(s) > 0
    total = sum((P.simplex_volume(s) for s in simplices), Fraction(0))
    assert total == P.volume
    # independent float oracle: qhull's volume of the same point set
    ref = ConvexHull(np.array([[float(x) for x in p] for p in points])).volume
    assert np.isclose(float(P.volume), ref, rtol=1e-9, atol=1e-12)
    # pulling: every simplex contains the lowest-index vertex 0
    assert all(0 in s for s in simplices)


@settings(max_examples=15)
@given(st.one_of(clouds(2, max_size=7), clouds(3, max_size=6)))
@example([(0, 0, 0), (2, 0, 0), (0, 2, 0), (2, 2, 0), (0, 0, 2), (2, 0, 2), (0, 2, 2), (2, 2, 2)])
def test_triangulation_interiors_disjoint(points):
    P = hull(points)
    polys = [Polytope.from_vrep([P.vertices[j] for j in s]) for s in P.triangulate()]
    for a, b in combinations(polys, 2):
        assert not a.interiors_intersect(b)


# --------------------------------------------------------------------------- float views
@given(any_cloud)
def test_float_views_are_rounded_exact_values(points):
    P = hull(points)
    assert np.array_equal(P.vertices_float, np.array([[float(x) for x in v] for v in P.vertices]))
    assert np.array_equal(P.A_float, np.array([[float(x) for x in a] for a in P.A]))
    assert np.array_equal(P.b_float, np.array([float(x) for x in P.b]))
    assert np.array_equal(P.centroid_float, np.array([float(x) for x in P.centroid]))
    for arr in (P.A_float, P.b_float, P.vertices_float, P.centroid_float):
        assert not arr.flags.writeable
    assert np.all(P.contains_float(P.vertices_float))


@given(st.lists(st.tuples(st.floats(-3, 3, width=32), st.floats(-3, 3, width=32)), min_size=3, max_size=6, unique=True))
def test_from_float_vrep_is_lossless(points):
    exact = [tuple(Fraction(x) for x in p) for p in points]
    assume(affine_dim(exact) == 2)
    P = Polytope.from_float_vrep(points)
    assert P.is_equivalent(Polytope.from_vrep(exact))
    assert set(P.vertices) <= set(exact)


# --------------------------------------------------------------------------- number kinds (issue 17)
def _as_decimal(q: Fraction):
    """The Decimal that spells ``q`` exactly (``q`` has a denominator 2^a 5^b)."""
    import decimal

    d, k = q.denominator, 0
    while d % 2 == 0 or d % 5 == 0:
        d //= 2 if d % 2 == 0 else 5
        k += 1
    if d != 1:
        raise ValueError(f"{q} has no finite decimal expansion")
    # From a string: construction is exact, Decimal arithmetic (scaleb, /) rounds to 28 digits.
    return decimal.Decimal(f"{int(q * 10**k)}E-{k}")


def _kinds():
    import sympy

    kinds = {
        "Fraction": lambda q: q,
        "int-or-Fraction": lambda q: int(q) if q.denominator == 1 else q,
        "sympy.Rational": lambda q: sympy.Rational(q.numerator, q.denominator),
        "Decimal": _as_decimal,
        "str": lambda q: str(q),
    }
    try:
        import gmpy2
    except ImportError:  # optional: the gmpy2 case runs where it is installed
        return kinds
    kinds["gmpy2.mpq"] = lambda q: gmpy2.mpq(q.numerator, q.denominator)
    return kinds


KINDS = _kinds()
# Denominators 2^a 5^b, so that Decimal spells every value exactly too.
DEC = st.builds(lambda p, d: Fraction(p, d), st.integers(-60, 60), st.sampled_from([1, 2, 4, 5, 8, 10, 20, 25]))
dec_clouds = st.one_of(
    st.lists(st.tuples(DEC, DEC), min_size=3, max_size=7, unique=True),
    st.lists(st.tuples(DEC, DEC, DEC), min_size=4, max_size=6, unique=True),
)


@given(dec_clouds, st.data())
@example([(Fraction(1, 3), 0), (1, 0), (0, 1)], None)  # 1/3: no Decimal, the other kinds still agree
def test_number_kinds_give_identical_polytopes(points, data):
    P = hull(points)

    def spellable(values) -> bool:  # Decimal spells only denominators 2^a 5^b
        return all((10**60 * Fraction(x)).denominator == 1 for x in values)

    pts_ok = spellable(x for p in points for x in p)
    hrep_ok = spellable([*(x for a in P.A for x in a), *P.b])
    kinds = {k: f for k, f in KINDS.items() if pts_ok or k != "Decimal"}
    for kind, conv in KINDS.items():
        if pts_ok or kind != "Decimal":
            Q = Polytope.from_vrep([[conv(Fraction(x)) for x in p] for p in points])
            assert Q.A == P.A and Q.b == P.b and Q.vertices == P.vertices, kind
            assert all(Q.contains([conv(x) for x in v]) for v in P.vertices), kind
        if hrep_ok or kind != "Decimal":
            R = Polytope.from_hrep([[conv(x) for x in a] for a in P.A], [conv(x) for x in P.b])
            assert R.A == P.A and R.b == P.b and R.vertices == P.vertices, kind
    if data is None:
        return
    # one polytope from a mixture of kinds, entry by entry
    names = sorted(kinds)
    mixed = [[kinds[data.draw(st.sampled_from(names))](Fraction(x)) for x in p] for p in points]
    M = Polytope.from_vrep(mixed)
    assert M.A == P.A and M.b == P.b and M.vertices == P.vertices


@given(st.integers(1, 10**30), st.sampled_from(sorted(KINDS)))
def test_membership_is_exact_for_every_kind(k, kind):
    # x_1 = u + 1/(10^40 k) lies outside [0, u] by a margin no float can see (issue 17: with
    # sympy.Rational it used to be rounded inside). Decimal spells u = 1/2, the others u = 1/3.
    u = Fraction(1, 2) if kind == "Decimal" else Fraction(1, 3)
    B = Polytope.box([0, 0], [u, 1])
    conv = KINDS[kind]
    x = u + Fraction(1, 10**40 * k) if kind != "Decimal" else u + Fraction(1, 10**40 * 2 ** (k % 60))
    assert not B.contains([conv(x), 0]) and not B.contains([conv(x), conv(Fraction(1, 2))])
    assert B.contains([conv(u), 0]) and not B.contains([conv(u), 0], strict=True)
    assert B.slack([conv(x), 0])[1] == u - x


@given(st.lists(st.tuples(DEC, DEC), min_size=3, max_size=5, unique=True), st.integers(0, 4))
def test_inexact_kinds_refused_by_the_exact_constructors(points, which):
    import sympy

    inexact = [float, np.float64, np.float32, lambda q: sympy.Float(q, 30), np.longdouble]
    try:
        import gmpy2

        inexact.append(lambda q: gmpy2.mpfr(float(q)))
    except ImportError:
        pass
    conv = inexact[which % len(inexact)]
    pts = [list(p) for p in points]
    pts[0][0] = conv(float(pts[0][0]))  # one inexact entry is enough
    with pytest.raises(InexactInputError, match=r"V\[0\]\[0\]"):
        Polytope.from_vrep(pts)
    with pytest.raises(InexactInputError, match="from_float"):
        Polytope.from_hrep([[1, 0], [0, 1], [-1, -1]], [pts[0][0], 1, 1])


# --------------------------------------------------------------------------- from_vrep fast path (issue 17)
lattice4 = st.lists(st.tuples(*[st.integers(0, 1)] * 4), min_size=5, max_size=12, unique=True)


@given(st.one_of(any_cloud, clouds(4, max_size=9), lattice4, st.lists(st.tuples(COORD, COORD), min_size=3, max_size=7)))
@example([(0, 0), (1, 0), (0, 1), (0, 0), (Fraction(1, 2), 0), (Fraction(1, 4), Fraction(1, 4))])
@example([(0, 0, 0, 0), (1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1), (1, 1, 1, 1)])
def test_from_vrep_matches_the_reference_route(points):
    """from_vrep reads cdd's V -> H output as it is; the pre-issue-17 route fed it back through
    the H constructor (interior LP, canonicalization, H -> V). Both must give the same
    polytope, facet order included, and the seeded incidence must be the exact one."""
    from prts_verify.geometry import _cdd

    P = hull(points)  # duplicates, interior and on-facet points included
    pts = [tuple(Fraction(x) for x in p) for p in points]
    R = Polytope._from_checked_hrep(*_cdd.hrep_of_points(pts))
    assert P.A == R.A and P.b == R.b and P.vertices == R.vertices
    assert P.V == R.V and P.W == R.W  # R computed them from exact dot products


@given(st.integers(1, 4).flatmap(lambda n: st.tuples(st.just(n), st.lists(st.tuples(*[st.integers(-2, 2)] * n), max_size=6))))
def test_spans_agrees_with_rank(case):
    from prts_verify.geometry.exact import rank, spans

    n, rows = case
    assert spans([tuple(Fraction(x) for x in r) for r in rows], n) == (rank(rows) == n)


# --------------------------------------------------------------------------- thin Chebyshev (issue 17)
@st.composite
def thin_polytopes(draw):
    """A random polytope squashed to thickness 10^-k along a random axis, then moved far out."""
    P = hull(draw(st.one_of(clouds(2, max_size=6), clouds(3, max_size=6))))
    k = draw(st.integers(0, 40))
    axis = draw(st.integers(0, P.n - 1))
    shift = draw(st.sampled_from([0, 1, 10**6, 10**12])) * draw(st.sampled_from([1, -1]))
    squash = [tuple(x * (Fraction(1, 10**k) if i == axis else 1) + shift for i, x in enumerate(v)) for v in P.vertices]
    return Polytope.from_vrep(squash)


@given(thin_polytopes())
@example(Polytope.from_vrep([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, Fraction(1, 10**30)]]))
def test_chebyshev_center_never_outside(P):
    from prts_verify.errors import FloatResolutionError

    x = P.interior_point()
    assert P.contains(x, strict=True)
    try:
        c, r = P.chebyshev_center()
    except FloatResolutionError:
        return  # allowed: no float point strictly inside was found, and we said so
    assert r > 0 and P.contains(c, strict=True)
    xs = [Fraction(float(v)) for v in c]
    for a, bi in zip(P.A, P.b):  # the ball B(c, r) fits: slack^2 >= r^2 ||n_i||^2, exactly
        s = bi - dot(a, xs)
        assert s > 0 and s * s >= Fraction(r) ** 2 * dot(a, a)
