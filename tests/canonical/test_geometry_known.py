"""Known answers: a battery of polytopes with hand-derived counts and volumes, run through
both construction routes (V and H), and the paper's grid."""

from __future__ import annotations

from fractions import Fraction as F  # noqa: N817 (short exact literals)

import pytest

from prts_verify.geometry import Polytope
from prts_verify.partition import GridPartition

# name: (points, #vertices, #facets, volume)
KNOWN = {
    "unit square": ([(0, 0), (1, 0), (0, 1), (1, 1)], 4, 4, F(1)),
    "hexagon": ([(2, 0), (-2, 0), (1, 1), (-1, 1), (1, -1), (-1, -1)], 6, 6, F(6)),
    "triangle 1/3": ([(0, 0), (F(1, 3), 0), (0, F(1, 3))], 3, 3, F(1, 18)),
    "kite": ([(0, -1), (1, 0), (0, 3), (-1, 0)], 4, 4, F(4)),
    "cube": ([(x, y, z) for x in (0, 1) for y in (0, 1) for z in (0, 1)], 8, 6, F(1)),
    "simplex 3d": ([(0, 0, 0), (3, 0, 0), (0, 3, 0), (0, 0, 3)], 4, 4, F(9, 2)),
    "octahedron": ([(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)], 6, 8, F(4, 3)),
    "prism": ([(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 2), (1, 0, 2), (0, 1, 2)], 6, 5, F(1)),
    "interval": ([(F(-1, 2),), (F(3, 4),), (0,)], 2, 2, F(5, 4)),
}


@pytest.mark.parametrize("name", sorted(KNOWN))
def test_known_polytopes(name):
    points, M, K, vol = KNOWN[name]
    P = Polytope.from_vrep(points)
    assert (P.num_vertices, P.num_facets, P.volume) == (M, K, vol)
    Q = Polytope.from_hrep(P.A, P.b)
    assert Q.is_equivalent(P) and Q.vertices == P.vertices and Q.volume == vol
    assert sum((P.simplex_volume(s) for s in P.triangulate()), F(0)) == vol


def test_paper_grid_counts():
    G = GridPartition([-10, -10], [10, 10], [20, 20])
    assert len(G.cells) == 400
    assert len(G.candidate_edges()) == 1520  # 2 * 2 * 19 * 20
    assert G.h == (1, 1)
    assert G.locate([-8.5, 8.5]) == (1, 18)
    assert G.center((1, 18)) == (F(-17, 2), F(17, 2))
