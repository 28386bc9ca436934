"""Re-verify exported certificates from the file alone, in exact rational arithmetic.

Deliberately independent of the rest of the toolbox: the standard library only (``fractions``,
``itertools``), no cdd, no numpy, no solver, so a reader can audit the whole check on one page.
Given a record of :mod:`prts_verify.reach.export`, it

1. reads every number as an exact rational (a string ``"p/q"``, an integer or a decimal);
2. enumerates the vertices of the cell ``{x : A x <= b}`` (every n-subset of rows, solved by
   exact Gaussian elimination) and requires the listed vertices to be exactly that set; the
   incidence ``W_j`` (facets tight at ``v_j``) is derived, not read;
3. checks ``norm_upper[i]`` is an upper bound of ``||n_i||`` (``nb >= 0``, ``nb^2 >= n_i^T n_i``);
4. states every row, for vertex ``j``, row ``i``, sign ``s_i`` and orthant ``sigma``:

   ``l_i(u) = n_i^T (A v_j + c) + n_i^T B u + s_i nb_i (eps_B sum_k sigma_k u_k + delta_j + rho)``

   (``rho`` only on the narrowed side) and checks
   CERTAIN: for every vertex, ``u_j in P_u``, the narrowed exit row ``> 0`` (``s_e = -1``) and every
   other narrowed row through ``v_j`` ``<= 0`` (``s_i = +1``), with ``sigma = sign(u_j)``;
   ABSENT: at the stated vertex, for every full-dimensional orthant piece of ``P_u`` (or ``P_u``
   itself when ``eps_B = 0``), multipliers ``y >= 0`` with
   ``max_w (a - sum_i y_i g_i)^T w - sum_i y_i r_i + r <= 0`` over the piece's vertices ``w``
   (expanded rows: ``s_e = +1``, ``s_i = -1``, no ``rho``).

Any malformed or inconsistent record is rejected with the reason.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from fractions import Fraction
from typing import Any

__all__ = ["CheckResult", "check_record"]

Q = Fraction
Row = tuple[Fraction, ...]


class CheckResult:
    """``ok`` and, when not ok, the ``reason``."""

    __slots__ = ("ok", "reason")

    def __init__(self, ok: bool, reason: str = "") -> None:
        self.ok = ok
        self.reason = reason

    def __bool__(self) -> bool:
        return self.ok

    def __repr__(self) -> str:
        return "CheckResult(ok)" if self.ok else f"CheckResult(rejected: {self.reason})"


class _RejectedError(Exception):
    pass


def _num(x: Any, where: str) -> Fraction:
    if isinstance(x, bool) or not isinstance(x, (str, int)):
        raise _RejectedError(f"{where}: expected an exact number as a string, got {x!r}")
    try:
        return Fraction(x)
    except (ValueError, ZeroDivisionError) as e:
        raise _RejectedError(f"{where}: {x!r} is not a rational number") from e


def _vec(x: Any, where: str, n: int | None = None) -> Row:
    if not isinstance(x, list):
        raise _RejectedError(f"{where}: expected an array")
    if n is not None and len(x) != n:
        raise _RejectedError(f"{where}: expected {n} entries, got {len(x)}")
    return tuple(_num(v, f"{where}[{k}]") for k, v in enumerate(x))


def _mat(x: Any, where: str, cols: int | None = None) -> list[Row]:
    if not isinstance(x, list) or not x:
        raise _RejectedError(f"{where}: expected a non-empty array of rows")
    return [_vec(r, f"{where}[{i}]", cols) for i, r in enumerate(x)]


def _dot(a: Sequence[Fraction], b: Sequence[Fraction]) -> Fraction:
    return sum((x * y for x, y in zip(a, b)), Fraction(0))


def _solve(M: list[list[Fraction]], rhs: list[Fraction]) -> list[Fraction] | None:
    """Exact Gaussian elimination; None when singular."""
    n = len(M)
    a = [[*list(r), v] for r, v in zip(M, rhs)]
    for col in range(n):
        piv = next((r for r in range(col, n) if a[r][col] != 0), None)
        if piv is None:
            return None
        a[col], a[piv] = a[piv], a[col]
        p = a[col][col]
        a[col] = [v / p for v in a[col]]
        for r in range(n):
            if r != col and a[r][col] != 0:
                f = a[r][col]
                a[r] = [x - f * y for x, y in zip(a[r], a[col])]
    return [a[r][n] for r in range(n)]


def _vertices(A: list[Row], b: Row) -> set[Row]:
    """All vertices of ``{x : A x <= b}`` by brute force over n-subsets of rows."""
    n = len(A[0])
    out = set()
    for rows in itertools.combinations(range(len(A)), n):
        x = _solve([list(A[i]) for i in rows], [b[i] for i in rows])
        if x is not None and all(_dot(a, x) <= bi for a, bi in zip(A, b)):
            out.add(tuple(x))
    return out


def _rank(vs: list[Row]) -> int:
    """Affine rank of a point set (dimension of its affine hull)."""
    if not vs:
        return -1
    base = vs[0]
    rows = [[x - y for x, y in zip(v, base)] for v in vs[1:]]
    r = 0
    ncol = len(base)
    for col in range(ncol):
        piv = next((i for i in range(r, len(rows)) if rows[i][col] != 0), None)
        if piv is None:
            continue
        rows[r], rows[piv] = rows[piv], rows[r]
        for i in range(len(rows)):
            if i != r and rows[i][col] != 0:
                f = rows[i][col] / rows[r][col]
                rows[i] = [x - f * y for x, y in zip(rows[i], rows[r])]
        r += 1
    return r


def _piece(H: list[Row], h: Row, sigma: tuple[int, ...] | None) -> list[Row] | None:
    """Vertices of ``P_u`` (sigma None) or of its closed orthant piece; None if not full-dimensional."""
    m = len(H[0])
    A, b = list(H), list(h)
    if sigma is not None:
        for k, s in enumerate(sigma):
            A.append(tuple(Fraction(-s) if i == k else Fraction(0) for i in range(m)))
            b.append(Fraction(0))
    vs = sorted(_vertices(A, tuple(b)))
    return vs if _rank(vs) == m else None


def _sqrt_upper(q: Fraction) -> Fraction:
    """A rational upper bound of ``sqrt(q)`` (``q >= 0``), within 2**-60 relative."""
    import math

    if q == 0:
        return Fraction(0)
    k = 60
    num, den = q.numerator, q.denominator
    r = math.isqrt(num * den * 4**k) + 1  # r / (den 2^k) >= sqrt(num / den)
    return Fraction(r, den * 2**k)


def check_record(rec: Any) -> CheckResult:
    """Re-verify one exported certificate record (see the module docstring).

    Parameters
    ----------
    rec : dict
        A record of :func:`prts_verify.reach.export.certificate_record`.
    """
    try:
        _check(rec)
    except _RejectedError as e:
        return CheckResult(False, str(e))
    return CheckResult(True)


def _check(rec: Any) -> None:
    if not isinstance(rec, dict):
        raise _RejectedError("a certificate record must be a JSON object")
    if rec.get("schema") != "prts-verify-certificate/1":
        raise _RejectedError(f"unknown schema {rec.get('schema')!r}")
    kind = rec.get("kind")
    if (kind, rec.get("class")) not in (("vertex controls", "certain"), ("socp vertex controls", "certain"),
                                        ("farkas", "absent")):
        raise _RejectedError(f"kind {kind!r} does not prove class {rec.get('class')!r}")
    cell = rec.get("cell")
    if not isinstance(cell, dict):
        raise _RejectedError("cell: expected an object")
    NA = _mat(cell.get("A"), "cell.A")
    n = len(NA[0])
    if n == 0 or any(len(r) != n for r in NA):
        raise _RejectedError("cell.A: rows of equal positive length expected")
    Nb = _vec(cell.get("b"), "cell.b", len(NA))
    V = _mat(cell.get("vertices"), "cell.vertices", n)
    if set(V) != _vertices(NA, Nb) or len(set(V)) != len(V):
        raise _RejectedError("cell.vertices: not exactly the vertices of {x : A x <= b}")
    K = len(NA)
    W = [tuple(i for i in range(K) if _dot(NA[i], v) == Nb[i]) for v in V]
    e = rec.get("exit_facet")
    if isinstance(e, bool) or not isinstance(e, int) or not 0 <= e < K:
        raise _RejectedError(f"exit_facet: expected a facet index in 0..{K - 1}, got {e!r}")
    nb = _vec(rec.get("norm_upper"), "norm_upper", K)
    for i in range(K):
        if nb[i] < 0 or nb[i] * nb[i] < _dot(NA[i], NA[i]):
            raise _RejectedError(f"norm_upper[{i}] = {nb[i]} is not an upper bound of ||n_{i}||")
    model = rec.get("model")
    if not isinstance(model, dict):
        raise _RejectedError("model: expected an object")
    A = _mat(model.get("A"), "model.A", n)
    if len(A) != n:
        raise _RejectedError(f"model.A: expected {n} rows")
    B = _mat(model.get("B"), "model.B")
    m = len(B[0])
    if len(B) != n or any(len(r) != m for r in B):
        raise _RejectedError(f"model.B: expected {n} rows of equal length")
    c = _vec(model.get("c"), "model.c", n)
    pu = rec.get("P_u")
    if not isinstance(pu, dict):
        raise _RejectedError("P_u: expected an object")
    H = _mat(pu.get("A"), "P_u.A", m)
    h = _vec(pu.get("b"), "P_u.b", len(H))
    eps = _num(rec.get("eps_B"), "eps_B")
    rho = _num(rec.get("rho"), "rho")
    delta = _vec(rec.get("delta"), "delta", len(V))
    if eps < 0 or rho < 0 or any(d < 0 for d in delta):
        raise _RejectedError("eps_B, rho and delta must be non-negative")
    nB = [[sum((NA[i][k] * B[k][l] for k in range(n)), Fraction(0)) for l in range(m)] for i in range(K)]

    def row(j: int, i: int, narrowed: bool, sigma: Sequence[int] | None) -> tuple[list[Fraction], Fraction]:
        strict = i == e
        sgn = (-1 if strict else 1) if narrowed else (1 if strict else -1)
        v = V[j]
        r = sum((NA[i][k] * (_dot(A[k], v) + c[k]) for k in range(n)), Fraction(0))
        r += sgn * nb[i] * (delta[j] + (rho if narrowed else 0))
        g = list(nB[i])
        if eps != 0:
            if sigma is None:
                raise _RejectedError("a piece sigma = null (all of P_u) needs eps_B = 0")
            g = [gl + sgn * nb[i] * eps * s for gl, s in zip(g, sigma)]
        return g, r

    if kind in ("vertex controls", "socp vertex controls"):
        U = _mat(rec.get("controls"), "controls", m)
        if len(U) != len(V):
            raise _RejectedError(f"controls: expected one control per vertex ({len(V)}), got {len(U)}")
        for j, u in enumerate(U):
            if not all(_dot(a, u) <= bi for a, bi in zip(H, h)):
                raise _RejectedError(f"controls[{j}] is not in P_u")
            if kind == "socp vertex controls":
                # Prop. 1 with the B-term eps ||n|| ||u||_2: s = a rational upper bound of ||u||_2
                s_up = _sqrt_upper(sum((x * x for x in u), Fraction(0)))
                for i in [e, *[f for f in W[j] if f != e]]:
                    val = sum((a * x for a, x in zip(nB[i], u)), Fraction(0))
                    val += sum((NA[i][k] * (_dot(A[k], V[j]) + c[k]) for k in range(n)), Fraction(0))
                    extra = nb[i] * (eps * s_up + delta[j] + rho)
                    if i == e and not val - extra > 0:
                        raise _RejectedError(f"vertex {j}: the SOCP exit row is not > 0")
                    if i != e and not val + extra <= 0:
                        raise _RejectedError(f"vertex {j}: the SOCP row of facet {i} is not <= 0")
                continue
            sigma = tuple(1 if x >= 0 else -1 for x in u)
            g, r = row(j, e, True, sigma)
            if not _dot(g, u) + r > 0:
                raise _RejectedError(f"vertex {j}: the narrowed exit row is not > 0")
            for i in W[j]:
                if i == e:
                    continue
                g, r = row(j, i, True, sigma)
                if not _dot(g, u) + r <= 0:
                    raise _RejectedError(f"vertex {j}: the narrowed row of facet {i} is not <= 0")
        return
    j = rec.get("vertex")
    if isinstance(j, bool) or not isinstance(j, int) or not 0 <= j < len(V):
        raise _RejectedError(f"vertex: expected an index in 0..{len(V) - 1}, got {j!r}")
    ns = [i for i in W[j] if i != e]
    if rec.get("nonstrict_facets") != ns:
        raise _RejectedError(f"nonstrict_facets: expected {ns} (the facets through vertex {j} other than the exit facet)")
    pieces = rec.get("pieces")
    if not isinstance(pieces, list) or not pieces:
        raise _RejectedError("pieces: expected a non-empty array")
    full = {s for s in itertools.product((1, -1), repeat=m) if _piece(H, h, s) is not None}
    given: dict[tuple[int, ...] | None, Row] = {}
    for k, p in enumerate(pieces):
        if not isinstance(p, dict):
            raise _RejectedError(f"pieces[{k}]: expected an object")
        s = p.get("sigma")
        if s is not None:
            if not isinstance(s, list) or len(s) != m or any(x not in (1, -1) or isinstance(x, bool) for x in s):
                raise _RejectedError(f"pieces[{k}].sigma: expected {m} signs +-1 or null")
            s = tuple(s)
        given[s] = _vec(p.get("y"), f"pieces[{k}].y", len(ns))
    if eps > 0:
        if None in given or not full <= set(given):
            raise _RejectedError("pieces: with eps_B > 0 every full-dimensional orthant piece of P_u needs multipliers")
    elif not (None in given or full <= set(given)):
        raise _RejectedError("pieces: neither all of P_u nor every orthant piece is covered")
    use = [None] if None in given and eps == 0 else sorted(full)
    for s in use:
        y = given[s]
        if any(yi < 0 for yi in y):
            raise _RejectedError(f"piece {s}: negative multiplier")
        Wv = _piece(H, h, s)
        if Wv is None:
            continue
        a, r = row(j, e, False, s)
        coef, const = list(a), r
        for yi, i in zip(y, ns):
            gi, ri = row(j, i, False, s)
            coef = [ck - yi * gk for ck, gk in zip(coef, gi)]
            const -= yi * ri
        if not max(_dot(coef, w) + const for w in Wv) <= 0:
            raise _RejectedError(f"piece {s}: the multipliers do not refute the expanded exit row at vertex {j}")
