"""Flat, vectorized vertex rows of many :class:`EdgeProblem` s at once.

Vertices share no variables (docs/specification.md#erratum-5), so every (edge, vertex) pair is an independent
tiny system in ``u``. :func:`flatten` stacks them into :class:`VertexRows` blocks, one per
number ``R`` of non-strict rows (``|W_j \\ {e}|``), so that one numpy call handles thousands.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from prts_verify.reach.conditions import EdgeProblem, Side

__all__ = ["VertexRows", "add_group", "blocks_of", "flatten", "row_terms_planar"]


@dataclass(frozen=True, eq=False)
class VertexRows:
    """Rows of ``Q`` vertex systems that all have ``R`` non-strict rows.

    ``job`` (Q,) indexes the problem list given to :func:`flatten`, ``j`` (Q,) the vertex.
    Geometry: ``v`` (Q,n), strict normal ``ne`` (Q,n) with norm bound ``nbe`` (Q,), non-strict
    normals ``ns`` (Q,R,n) with bounds ``nbs`` (Q,R). Model ``A`` (Q,n,n), ``B`` (Q,n,m),
    ``c`` (Q,n). Perturbations ``eps`` (Q,), ``delta`` (Q,), ``rho`` (Q,). ``exact`` (Q,) says
    whether the rigorous float path applies: the float normals equal the exact ones and every
    exact vertex coordinate lies within ``dv`` (Q,n) of the float one (``dv = 0``: the float
    vertex is exact; else only the exact check or the error term of ``dv`` is rigorous).
    """

    job: np.ndarray
    j: np.ndarray
    v: np.ndarray
    ne: np.ndarray
    nbe: np.ndarray
    ns: np.ndarray
    nbs: np.ndarray
    A: np.ndarray
    B: np.ndarray
    c: np.ndarray
    eps: np.ndarray
    delta: np.ndarray
    rho: np.ndarray
    exact: np.ndarray
    dv: np.ndarray

    @property
    def Q(self) -> int:
        """Number of vertex systems."""
        return self.job.shape[0]

    @property
    def R(self) -> int:
        """Number of non-strict rows of each system."""
        return self.ns.shape[1]

    def select(self, sel: np.ndarray) -> VertexRows:
        """The vertex systems picked by ``sel`` (a boolean mask or index array over ``Q``)."""
        return VertexRows(**{k: getattr(self, k)[sel] for k in self.__dataclass_fields__})

    # float coefficients (proposals only) ----------------------------------------------
    def coefficients(self, side: Side, sigma: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Float ``(a, r, g, rg)`` with strict row ``a^T u + r`` and non-strict rows
        ``g_i^T u + rg_i`` on the orthant ``sigma`` (m,) (``None``: no B-perturbation term).

        Parameters
        ----------
        side : Side
            ``NARROWED`` (Prop. 1, eq. (narrow ineq): the strict row lowered and the non-strict
            rows raised by ``||n|| (delta + rho)``, the B-term against the control) or
            ``EXPANDED`` (Prop. 2, eq. (expand ineq): the opposite signs, by ``||n|| delta``).
        sigma : (m,) float array of +-1, or None
            The fixed sign of the orthant piece, so that ``|u| = sigma * u`` there
            (docs/specification.md#erratum-5); None leaves out the ``eps_B`` term (the block has
            ``eps_B = 0``, or the caller adds it through ``t >= |u|``, the engine's ``"t"`` formulation).

        Returns
        -------
        a : (Q, m), r : (Q,), g : (Q, R, m), rg : (Q, R) float arrays
        """
        Avc = np.einsum("qkl,ql->qk", self.A, self.v) + self.c
        base_e = np.einsum("qk,qk->q", self.ne, Avc)
        base_s = np.einsum("qrk,qk->qr", self.ns, Avc)
        Bn_e = np.einsum("qk,qkl->ql", self.ne, self.B)
        Bn_s = np.einsum("qrk,qkl->qrl", self.ns, self.B)
        if side is Side.NARROWED:
            extra = self.delta + self.rho
            r = base_e - self.nbe * extra
            rg = base_s + self.nbs * extra[:, None]
            if sigma is not None:
                Bn_e = Bn_e - (self.nbe * self.eps)[:, None] * sigma
                Bn_s = Bn_s + (self.nbs * self.eps[:, None])[..., None] * sigma
        else:
            r = base_e + self.nbe * self.delta
            rg = base_s - self.nbs * self.delta[:, None]
            if sigma is not None:
                Bn_e = Bn_e + (self.nbe * self.eps)[:, None] * sigma
                Bn_s = Bn_s - (self.nbs * self.eps[:, None])[..., None] * sigma
        return Bn_e, r, Bn_s, rg


def add_group(parts: dict[int, list[dict[str, np.ndarray]]], ids: np.ndarray, geom: object, e: int,
              V: np.ndarray, DV: np.ndarray, A: np.ndarray | None, B: np.ndarray | None, c: np.ndarray | None,
              eps: np.ndarray | None, D: np.ndarray | None, rho: np.ndarray | None, exact: np.ndarray) -> None:
    """Append the vertex systems of ``G`` jobs ``ids`` that share one cell structure ``geom``
    (a :class:`~prts_verify.reach.conditions.CellGeometry`: normals, norm bounds, incidence)
    and exit facet ``e`` to ``parts`` (keyed by the number of non-strict rows ``R``).

    Per job: float vertices ``V`` (G, M, n) and their rounding bounds ``DV``, model ``A, B, c``,
    ``eps`` (G,), ``D`` (G, >= M) per-vertex ``delta`` (None: zeros), ``rho`` (G,), ``exact`` (G,).
    ``A, B, c, eps, rho`` may all be None: :func:`blocks_of` then takes them from per-job arrays.
    The one place vertex rows are laid out: :func:`flatten` (per-problem entry) and
    :func:`prts_verify.reach.structured.rows_from_table` (batched from a cell table) use it."""
    G = ids.shape[0]
    N = geom.normals_float
    nb = geom.norm_ub
    zeros = None
    per_job = {} if A is None else {"A": A, "B": B, "c": c, "eps": eps, "rho": rho}
    for j in range(geom.M):
        rws = [i for i in geom.W[j] if i != e]
        if D is None and zeros is None:
            zeros = np.zeros(G)
        parts[len(rws)].append({
            "job": ids,
            "j": np.full(G, j, dtype=np.intp),
            "v": V[:, j],
            "ne": np.broadcast_to(N[e], (G, geom.n)),
            "nbe": np.full(G, nb[e]),
            "ns": np.broadcast_to(N[rws], (G, len(rws), geom.n)),
            "nbs": np.broadcast_to(nb[rws], (G, len(rws))),
            **per_job,
            "delta": zeros if D is None else D[:, j],
            "exact": exact,
            "dv": DV[:, j],
        })


def blocks_of(parts: dict[int, list[dict[str, np.ndarray]]], per_job: dict[str, np.ndarray] | None = None
              ) -> dict[int, VertexRows]:
    """Concatenate the parts of :func:`add_group` into one :class:`VertexRows` per ``R``; the
    fields ``per_job`` (name -> (N, ...) array over all jobs) are indexed by each block's job
    numbers instead (one gather per block rather than one per part and a concatenation)."""
    out = {}
    for R, blocks in parts.items():
        f = {k: np.concatenate([b[k] for b in blocks], axis=0) for k in blocks[0]}
        for k, arr in (per_job or {}).items():
            f[k] = arr[f["job"]]
        out[R] = VertexRows(**f)
    return out


def flatten(problems: Sequence[EdgeProblem]) -> dict[int, VertexRows]:
    """Stack the vertex systems of ``problems`` into blocks keyed by ``R``."""
    groups: dict[tuple, list[int]] = defaultdict(list)
    for q, p in enumerate(problems):
        groups[(p.cell.structure, p.exit_facet)].append(q)
    parts: dict[int, list[dict[str, np.ndarray]]] = defaultdict(list)
    for (_struct, e), idx in groups.items():
        cell0 = problems[idx[0]].cell
        add_group(
            parts, np.asarray(idx, dtype=np.intp), cell0, e,
            np.stack([problems[q].cell.vertices_float for q in idx]),
            np.stack([problems[q].cell.vertex_error for q in idx]),
            np.stack([problems[q].model.A for q in idx]),
            np.stack([problems[q].model.B for q in idx]),
            np.stack([problems[q].model.c for q in idx]),
            np.array([problems[q].eps_B for q in idx]),
            np.stack([problems[q].delta for q in idx]),
            np.array([problems[q].rho for q in idx]),
            np.array([problems[q].cell.normals_exact for q in idx]),
        )
    return blocks_of(parts)


def row_terms_planar(
    nrm: np.ndarray,
    nb: np.ndarray,
    sgn: float | np.ndarray,
    v: np.ndarray,
    A: np.ndarray,
    B: np.ndarray,
    c: np.ndarray,
    u: np.ndarray,
    wt: np.ndarray,
    eps: np.ndarray,
    extras: Sequence[np.ndarray],
    out: np.ndarray | None = None,
) -> np.ndarray:
    """Products whose sum is the row value, term axis first:

    .. math::  n^\\top A v + n^\\top c + n^\\top B u + s\\,(\\|n\\|\\varepsilon_B \\sum_k wt_k + \\sum \\|n\\| \\cdot extra)

    Leading axes of the arguments broadcast; returns ``P`` (T, ...) with
    ``T = n^2 + n + n m + m + len(extras)``, every product of at most 3 exact float factors (the
    sign ``sgn``, +-1 or an array of them broadcasting against the leading axes, is exact), in
    the order ``(n_k A_kl) v_l``, ``n_k c_k``, ``(n_k B_kl) u_l``, ``s ((|n| eps) wt_l)``,
    ``s (|n| x)``. Each product is one numpy call over the whole leading shape (put the long
    axis last); ``out`` (T, ...) receives them if given. The row-by-row form with the term axis
    last is the test oracle ``row_terms`` (tests/reach/oracles.py), equal bit for bit
    (tests/reach/test_kernels.py).

    Parameters
    ----------
    nrm : (..., n) float array
        Facet normals ``n`` (exact floats).
    nb : (...) float array
        Rigorous upper bounds of ``||n||``.
    sgn : float or array of +-1
        Sign ``s`` of the perturbation terms.
    v : (..., n) float array
        Vertices.
    A, B, c : (..., n, n), (..., n, m), (..., n) float arrays
        The affine model.
    u : (..., m) float array
        Controls (or piece vertices ``w``).
    wt : (..., m) float array
        The ``|u|`` of the B-term (``sigma * w`` on an orthant piece).
    eps : (...) float array
        ``eps_B``.
    extras : sequence of (...) float arrays
        Further perturbations multiplied by ``||n||`` (``delta``, ``rho``).
    out : (T, ...) float array, optional
        Where to write the products.

    Notes
    -----
    Paper: conditions (1a)-(2b); the rows of Prop. 1 (narrow ineq) and Prop. 2 (expand ineq).
    """
    n = nrm.shape[-1]
    m = u.shape[-1]
    ne = nb * eps
    lead = np.broadcast_shapes(nrm.shape[:-1], A.shape[:-2], v.shape[:-1], c.shape[:-1], B.shape[:-2],
                               u.shape[:-1], ne.shape, wt.shape[:-1], np.shape(sgn))
    T = n * n + n + n * m + m + len(extras)
    if out is None:
        out = np.empty((T, *lead))
    mul = np.multiply
    for k in range(n):
        nk = nrm[..., k]
        for l in range(n):
            o = out[k * n + l]
            mul(nk, A[..., k, l], out=o)
            mul(o, v[..., l], out=o)
        mul(nk, c[..., k], out=out[n * n + k])
        for l in range(m):
            o = out[n * n + n + k * m + l]
            mul(nk, B[..., k, l], out=o)
            mul(o, u[..., l], out=o)
    t = n * n + n + n * m
    for l in range(m):
        o = out[t + l]
        mul(ne, wt[..., l], out=o)
        mul(sgn, o, out=o)
    t += m
    for x in extras:
        o = out[t]
        mul(nb, x, out=o)
        mul(sgn, o, out=o)
        t += 1
    return out
