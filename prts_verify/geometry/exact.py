"""Small exact linear algebra over Fractions (rank, determinant, solve) for geometry."""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction

Row = tuple[Fraction, ...]

__all__ = ["det", "dot", "rank", "spans"]


def dot(a: Sequence[Fraction], b: Sequence[Fraction]) -> Fraction:
    """Exact inner product.

    Parameters
    ----------
    a, b : sequences of Fraction
        Vectors of equal length.
    """
    return sum((x * y for x, y in zip(a, b)), Fraction(0))


def _echelon(rows: Sequence[Sequence[Fraction]]) -> tuple[list[list[Fraction]], int, Fraction]:
    """Row-reduce a copy; return (matrix, rank, product of pivots with the swap sign)."""
    M = [list(r) for r in rows]
    if not M:
        return M, 0, Fraction(1)
    ncols = len(M[0])
    r = 0
    sign = Fraction(1)
    prod = Fraction(1)
    for c in range(ncols):
        piv = next((i for i in range(r, len(M)) if M[i][c] != 0), None)
        if piv is None:
            continue
        if piv != r:
            M[r], M[piv] = M[piv], M[r]
            sign = -sign
        p = M[r][c]
        prod *= p
        for i in range(r + 1, len(M)):
            if M[i][c] != 0:
                f = M[i][c] / p
                M[i] = [x - f * y for x, y in zip(M[i], M[r])]
        r += 1
        if r == len(M):
            break
    return M, r, sign * prod


def rank(rows: Sequence[Sequence[Fraction]]) -> int:
    """Exact rank of a matrix given by rows."""
    return _echelon(rows)[1]


def det(rows: Sequence[Sequence[Fraction]]) -> Fraction:
    """Exact determinant of a square matrix.

    Parameters
    ----------
    rows : sequence of sequences of Fraction
        The rows of the square matrix.
    """
    n = len(rows)
    if any(len(r) != n for r in rows):
        raise ValueError("det: the matrix is not square")
    _, r, d = _echelon(rows)
    return d if r == n else Fraction(0)


def affine_dim(points: Sequence[Row]) -> int:
    """Dimension of the affine hull of ``points`` (-1 for no points)."""
    if not points:
        return -1
    p0 = points[0]
    return rank([[x - y for x, y in zip(p, p0)] for p in points[1:]])


def spans(rows: Sequence[Sequence[Fraction]], n: int) -> bool:
    """Whether ``rows`` (vectors of R^n) span R^n, exactly.

    Incremental elimination that stops as soon as ``n`` independent rows are found: at a
    simple vertex of a polytope the first ``n`` facet normals already span, so this costs
    ``O(n^3)`` instead of an echelon form of every row through the point.
    """
    basis: list[tuple[int, list[Fraction]]] = []  # (pivot column, row with 1 at the pivot)
    for r in rows:
        v = list(r)
        for c, brow in basis:
            f = v[c]
            if f != 0:
                v = [x - f * y for x, y in zip(v, brow)]
        piv = next((c for c in range(n) if v[c] != 0), None)
        if piv is None:
            continue
        p = v[piv]
        basis.append((piv, [x / p for x in v]))
        if len(basis) == n:
            return True
    return False
