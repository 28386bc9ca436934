"""V -> H benchmark: ``Polytope.from_vrep`` against pycddlib's exact V -> H called directly.

The point sets are exact rational points on the unit 3-sphere (inverse stereographic
projection of random rational ``t`` in Q^3: ``(2 t, |t|^2 - 1) / (|t|^2 + 1)``), so every
point is a vertex of the hull -- the same shape of input as cddlib's ``reg600-5.ext`` (600
vertices of the 600-cell, whose coordinates are irrational and so cannot be given exactly).
Fixed seed. The baseline is ``cdd.gmp.polyhedron_from_matrix`` + ``copy_inequalities`` on
the same points, timed in the same run; the ratio is what this project adds on top of it.

    PYTHONPATH=. python benchmarks/bench_vrep.py [--sizes 100,200,300,600] [--reference]

Measured (issue 17, 2 shared cores, load ~2-3; same run):

    N=  50: 268 facets;  pycddlib  0.14 s, from_vrep  0.19 s (1.31x); pre-issue-17 route 24.9 s
    N= 100: 573 facets;  pycddlib  0.51 s, from_vrep  0.66 s (1.31x)
    N= 200: 1216 facets; pycddlib  2.39 s, from_vrep  3.00 s (1.25x)
    N= 300: 1862 facets; pycddlib  5.79 s, from_vrep  9.58 s (1.65x)
    N= 600: 3831 facets; pycddlib 31.9 s,  from_vrep 37.0 s  (1.16x)

``--reference`` also times the pre-issue-17 route (cdd's V -> H fed back through the
H-representation constructor: exact interior LP, redundancy removal, H -> V), which is
quadratic-and-worse in the number of facets; keep its sizes small.
"""

from __future__ import annotations

import argparse
import random
import time
from fractions import Fraction


def sphere_points(N: int, n: int = 4, seed: int = 2026, den: int = 50) -> list[tuple[Fraction, ...]]:
    """``N`` distinct exact rational points on the unit sphere of R^n (fixed seed)."""
    rng = random.Random(seed)
    out: set[tuple[Fraction, ...]] = set()
    while len(out) < N:
        t = [Fraction(rng.randint(-2 * den, 2 * den), den) for _ in range(n - 1)]
        s = sum(x * x for x in t)
        out.add((*(2 * x / (s + 1) for x in t), (s - 1) / (s + 1)))
    return sorted(out)


def time_cdd(points) -> tuple[float, int]:
    """pycddlib's exact V -> H alone (the floor for any exact V -> H in this package)."""
    import cdd
    import cdd.gmp as gmp

    t0 = time.perf_counter()
    mat = gmp.matrix_from_array([[Fraction(1), *p] for p in points], rep_type=cdd.RepType.GENERATOR)
    ineq = gmp.copy_inequalities(gmp.polyhedron_from_matrix(mat))
    return time.perf_counter() - t0, len(ineq.array)


def time_polytope(points):
    from prts_verify.geometry import Polytope

    t0 = time.perf_counter()
    P = Polytope.from_vrep(points)
    return time.perf_counter() - t0, P


def time_reference(points):
    """The route from_vrep took before issue 17 (kept as the H constructor's own path)."""
    from prts_verify.geometry import Polytope, _cdd

    t0 = time.perf_counter()
    P = Polytope._from_checked_hrep(*_cdd.hrep_of_points(points))
    return time.perf_counter() - t0, P


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="100,200,300,600")
    ap.add_argument("--reference", action="store_true", help="also time the pre-issue-17 route")
    ap.add_argument("--reference-max", type=int, default=100, help="largest size for --reference")
    args = ap.parse_args()
    for N in (int(s) for s in args.sizes.split(",")):
        pts = sphere_points(N)
        t_cdd, K = time_cdd(pts)
        t_p, P = time_polytope(pts)
        line = (f"N={N:4d} points in 4-D: {P.num_facets} facets, {P.num_vertices} vertices; pycddlib V->H "
                f"{t_cdd:.2f} s, Polytope.from_vrep {t_p:.2f} s, ratio {t_p / t_cdd:.2f}x")
        if K not in (P.num_facets, P.num_facets + 1):  # cdd may add the trivial row 1 >= 0
            line += f"  [facet counts differ: cdd {K}]"
        if args.reference and N <= args.reference_max:
            t_r, R = time_reference(pts)
            same = R.A == P.A and R.b == P.b and R.vertices == P.vertices
            line += f"; pre-issue-17 route {t_r:.2f} s ({t_r / t_p:.0f}x slower), identical: {same}"
        print(line, flush=True)


if __name__ == "__main__":
    main()
