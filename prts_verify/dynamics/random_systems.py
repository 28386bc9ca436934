"""Random control-affine systems whose Lipschitz constants are known by construction.

Used by ``proofs_check`` (randomized checks of every inequality of Appendix A), by the property
tests, and by soundness campaigns. A whole batch is evaluated with numpy at once (no sympy
in the loop); :meth:`RandomSystemBatch.system` turns one member into the equivalent
:class:`~prts_verify.dynamics.system.ControlAffineSystem` when a sympy system is needed.

The family
----------
.. math::
    f(x) &= F_0 x + f_0 + \\sum_{k=1}^{K} a_k \\sin(w_k^\\top x + b_k)
            + \\sum_{q=1}^{Q} \\tfrac12 s_q (p_q^\\top x)^2 e_q, \\\\
    g(x) &= G_0 + \\sum_{j=1}^{J} G_j \\sin(v_j^\\top x + \\beta_j)
            + \\sum_{l=1}^{L} G'_l\\, (r_l^\\top x),

with the constants (operator 2-norms, valid on all of :math:`\\mathbb R^n`)

.. math::
    L_{df} = \\sum_k \\|a_k\\| \\|w_k\\|^2 + \\sum_q |s_q| \\|e_q\\| \\|p_q\\|^2,\\qquad
    L_g = \\sum_j \\|G_j\\|_2 \\|v_j\\| + \\sum_l \\|G'_l\\|_2 \\|r_l\\|.

Derivation: :math:`\\nabla f(x) = F_0 + \\sum_k a_k w_k^\\top \\cos(w_k^\\top x + b_k) + \\sum_q s_q (p_q^\\top x) e_q p_q^\\top`,
so :math:`\\nabla f(x) - \\nabla f(y) = \\sum_k a_k w_k^\\top (\\cos\\theta_k - \\cos\\theta'_k) + \\sum_q s_q (p_q^\\top h) e_q p_q^\\top`
with :math:`h = x - y`; :math:`|\\cos\\theta_k - \\cos\\theta'_k| \\le |w_k^\\top h| \\le \\|w_k\\|\\|h\\|`
and :math:`\\|a w^\\top\\|_2 = \\|a\\|\\|w\\|`; the triangle inequality gives :math:`L_{df}`. The same
argument with :math:`|\\sin\\theta - \\sin\\theta'| \\le |\\theta - \\theta'|` gives :math:`L_g`.
A single sinusoid or quadratic term makes the constant *attained* (in the limit of close
points where the sine is extremal, or exactly for the quadratic along :math:`p_q`), so the
randomized checks also measure how tight each bound of the paper is.

All parameters are rounded to multiples of :math:`2^{-24}` (with magnitude below :math:`2^{6}`),
so their decimal printing by sympy round-trips exactly: the sympy system computes the very
function the batch evaluates. The constants are rounded up
(:func:`~prts_verify.numeric.round_up`, plus :data:`~prts_verify.numeric.NORM_ROUND_REL` for
the SVD norms).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from prts_verify.dynamics.system import ControlAffineSystem
from prts_verify.errors import DimensionError
from prts_verify.numeric import NORM_ROUND_REL, readonly, round_up

__all__ = ["RandomSystemBatch", "random_system_batch", "random_system"]

_GRID = 2.0**-24


def _dyadic(a: np.ndarray) -> np.ndarray:
    return np.round(np.asarray(a, dtype=np.float64) / _GRID) * _GRID


def _log_uniform(rng: np.random.Generator, lo: float, hi: float, size: tuple[int, ...]) -> np.ndarray:
    return np.exp(rng.uniform(np.log(lo), np.log(hi), size=size))


@dataclass(frozen=True, eq=False)
class RandomSystemBatch:
    """A batch of ``count`` random systems of the family above, all with the same (n, m).

    Attributes
    ----------
    n, m, count : int
    L_df, L_g : (count,) arrays
        Lipschitz constants of :math:`\\nabla f` and :math:`g` (operator 2-norm), valid on
        :math:`\\mathbb R^n` by construction, rounded up.
    F0, f0, a, w, b, s, p, e, G0, Gs, v, beta, Gl, r : arrays
        The parameters (leading axis: the system).

    Notes
    -----
    Points are arrays of shape ``(count, P, n)`` (``P`` points per system); results carry the
    same two leading axes.
    """

    n: int
    m: int
    count: int
    F0: np.ndarray
    f0: np.ndarray
    a: np.ndarray
    w: np.ndarray
    b: np.ndarray
    s: np.ndarray
    p: np.ndarray
    e: np.ndarray
    G0: np.ndarray
    Gs: np.ndarray
    v: np.ndarray
    beta: np.ndarray
    Gl: np.ndarray
    r: np.ndarray
    L_df: np.ndarray
    L_g: np.ndarray

    def _points(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        if x.ndim != 3 or x.shape[0] != self.count or x.shape[2] != self.n:
            raise DimensionError(
                f"RandomSystemBatch: points must have shape ({self.count}, P, {self.n}), got {x.shape}"
            )
        return x

    def f(self, x: np.ndarray) -> np.ndarray:
        """:math:`f(x)` for points ``(count, P, n)`` -> ``(count, P, n)``."""
        x = self._points(x)
        theta = np.einsum("skn,spn->spk", self.w, x) + self.b[:, None, :]
        out = np.einsum("sij,spj->spi", self.F0, x) + self.f0[:, None, :]
        out += np.einsum("skn,spk->spn", self.a, np.sin(theta))
        px = np.einsum("sqn,spn->spq", self.p, x)
        out += np.einsum("sqn,spq->spn", self.e, 0.5 * self.s[:, None, :] * px**2)
        return out

    def grad_f(self, x: np.ndarray) -> np.ndarray:
        """:math:`\\nabla f(x)` for points ``(count, P, n)`` -> ``(count, P, n, n)``."""
        x = self._points(x)
        theta = np.einsum("skn,spn->spk", self.w, x) + self.b[:, None, :]
        out = np.broadcast_to(self.F0[:, None], (*x.shape[:2], self.n, self.n)).copy()
        out += np.einsum("ski,skj,spk->spij", self.a, self.w, np.cos(theta))
        px = np.einsum("sqn,spn->spq", self.p, x)
        out += np.einsum("sqi,sqj,spq->spij", self.e, self.p, self.s[:, None, :] * px)
        return out

    def g(self, x: np.ndarray) -> np.ndarray:
        """:math:`g(x)` for points ``(count, P, n)`` -> ``(count, P, n, m)``."""
        x = self._points(x)
        theta = np.einsum("sjn,spn->spj", self.v, x) + self.beta[:, None, :]
        out = np.broadcast_to(self.G0[:, None], (*x.shape[:2], self.n, self.m)).copy()
        out += np.einsum("sjab,spj->spab", self.Gs, np.sin(theta))
        rx = np.einsum("sln,spn->spl", self.r, x)
        out += np.einsum("slab,spl->spab", self.Gl, rx)
        return out

    def velocity(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """:math:`f(x) + g(x) u` for ``x (count, P, n)``, ``u (count, P, m)``."""
        return self.f(x) + np.einsum("spab,spb->spa", self.g(x), u)

    def system(self, index: int, *, name: str = "") -> ControlAffineSystem:
        """The sympy :class:`ControlAffineSystem` of member ``index`` (the same function).

        Parameters
        ----------
        index : int
            Member of the batch.
        name : str
            Name of the system (for reports).
        """
        if not 0 <= index < self.count:
            raise DimensionError(f"RandomSystemBatch.system: index {index} outside 0..{self.count - 1}")
        i = index
        xs = sp.symbols(f"x1:{self.n + 1}", real=True)
        us = sp.symbols(f"u1:{self.m + 1}", real=True)

        def num(val: float) -> sp.Float:
            return sp.Float(float(val))

        def dot(vec: np.ndarray) -> sp.Expr:
            return sum((num(c) * xj for c, xj in zip(vec, xs) if c != 0.0), sp.Integer(0))

        f = [sp.Integer(0)] * self.n
        for row in range(self.n):
            expr = num(self.f0[i, row]) + dot(self.F0[i, row])
            for k in range(self.a.shape[1]):
                if self.a[i, k, row] != 0.0:
                    expr += num(self.a[i, k, row]) * sp.sin(dot(self.w[i, k]) + num(self.b[i, k]))
            for q in range(self.s.shape[1]):
                coef = 0.5 * self.s[i, q] * self.e[i, q, row]
                if coef != 0.0:
                    expr += num(coef) * dot(self.p[i, q]) ** 2
            f[row] = expr
        g = [[sp.Integer(0)] * self.m for _ in range(self.n)]
        for ra in range(self.n):
            for cb in range(self.m):
                expr = num(self.G0[i, ra, cb])
                for j in range(self.Gs.shape[1]):
                    if self.Gs[i, j, ra, cb] != 0.0:
                        expr += num(self.Gs[i, j, ra, cb]) * sp.sin(dot(self.v[i, j]) + num(self.beta[i, j]))
                for li in range(self.Gl.shape[1]):
                    if self.Gl[i, li, ra, cb] != 0.0:
                        expr += num(self.Gl[i, li, ra, cb]) * dot(self.r[i, li])
                g[ra][cb] = expr
        return ControlAffineSystem(xs, us, f, g, name=name or f"random[{index}] n={self.n} m={self.m}")


def _spectral_norm_up(M: np.ndarray) -> np.ndarray:
    """Upper bounds on the 2-norms of a stack of matrices (..., a, b)."""
    if M.size == 0:
        return np.zeros(M.shape[:-2])
    sv = np.linalg.norm(M, ord=2, axis=(-2, -1))
    fro = np.sqrt(np.sum(M * M, axis=(-2, -1)))
    return np.minimum(sv * (1.0 + NORM_ROUND_REL), round_up(fro))


def random_system_batch(
    rng: np.random.Generator,
    count: int,
    n: int,
    m: int,
    *,
    sinusoids: int = 2,
    quadratics: int = 1,
    input_sinusoids: int = 1,
    input_linear: int = 1,
) -> RandomSystemBatch:
    """Draw ``count`` random systems of dimension (n, m) with known Lipschitz constants.

    Parameters
    ----------
    rng : numpy.random.Generator
    count : int
        Number of systems (>= 1).
    n, m : int
        State and control dimensions (>= 1; the checks use n in 2..4, m in 1..4).
    sinusoids, quadratics, input_sinusoids, input_linear : int
        Numbers of terms of each kind (see the module docstring). Each term is switched off
        at random (probability 1/3) so single-term members, whose constants are attained,
        occur often.

    Returns
    -------
    RandomSystemBatch
    """
    for name, val, lo in (("count", count, 1), ("n", n, 1), ("m", m, 1)):
        if int(val) != val or val < lo:
            raise DimensionError(f"random_system_batch: {name} must be an integer >= {lo}, got {val!r}")
    for name, val in (
        ("sinusoids", sinusoids),
        ("quadratics", quadratics),
        ("input_sinusoids", input_sinusoids),
        ("input_linear", input_linear),
    ):
        if int(val) != val or val < 0:
            raise DimensionError(f"random_system_batch: {name} must be an integer >= 0, got {val!r}")
    S, K, Q, J, L = int(count), int(sinusoids), int(quadratics), int(input_sinusoids), int(input_linear)

    def on(shape: tuple[int, ...]) -> np.ndarray:
        return (rng.random(shape) > 1.0 / 3.0).astype(np.float64)

    F0 = _dyadic(rng.normal(size=(S, n, n)) * _log_uniform(rng, 0.01, 1.0, (S, 1, 1)))
    f0 = _dyadic(rng.normal(size=(S, n)) * _log_uniform(rng, 0.1, 5.0, (S, 1)))
    a = _dyadic(rng.normal(size=(S, K, n)) * _log_uniform(rng, 0.05, 2.0, (S, K, 1)) * on((S, K, 1)))
    w = _dyadic(rng.normal(size=(S, K, n)) * _log_uniform(rng, 0.05, 1.5, (S, K, 1)))
    b = _dyadic(rng.uniform(-np.pi, np.pi, size=(S, K)))
    s = _dyadic(rng.normal(size=(S, Q)) * _log_uniform(rng, 0.005, 0.2, (S, Q)) * on((S, Q)))
    p = _dyadic(rng.normal(size=(S, Q, n)) / np.sqrt(n))
    e = _dyadic(rng.normal(size=(S, Q, n)) / np.sqrt(n))
    G0 = _dyadic(rng.normal(size=(S, n, m)))
    Gs = _dyadic(rng.normal(size=(S, J, n, m)) * _log_uniform(rng, 0.01, 0.5, (S, J, 1, 1)) * on((S, J, 1, 1)))
    v = _dyadic(rng.normal(size=(S, J, n)) * _log_uniform(rng, 0.05, 1.0, (S, J, 1)))
    beta = _dyadic(rng.uniform(-np.pi, np.pi, size=(S, J)))
    Gl = _dyadic(rng.normal(size=(S, L, n, m)) * _log_uniform(rng, 0.005, 0.1, (S, L, 1, 1)) * on((S, L, 1, 1)))
    r = _dyadic(rng.normal(size=(S, L, n)) / np.sqrt(n))

    nrm = np.linalg.norm
    L_df = (
        np.sum(nrm(a, axis=-1) * nrm(w, axis=-1) ** 2, axis=-1)
        + np.sum(np.abs(s) * nrm(e, axis=-1) * nrm(p, axis=-1) ** 2, axis=-1)
    ) * (1.0 + NORM_ROUND_REL)
    L_g = np.sum(_spectral_norm_up(Gs) * nrm(v, axis=-1), axis=-1) + np.sum(
        _spectral_norm_up(Gl) * nrm(r, axis=-1), axis=-1
    )
    arrays = dict(F0=F0, f0=f0, a=a, w=w, b=b, s=s, p=p, e=e, G0=G0, Gs=Gs, v=v, beta=beta, Gl=Gl, r=r)
    return RandomSystemBatch(
        n=n,
        m=m,
        count=S,
        L_df=readonly(round_up(L_df * (1.0 + NORM_ROUND_REL))),
        L_g=readonly(round_up(L_g * (1.0 + NORM_ROUND_REL))),
        **{k: readonly(val) for k, val in arrays.items()},
    )


def random_system(
    rng: np.random.Generator, n: int, m: int, **terms: int
) -> tuple[ControlAffineSystem, float, float]:
    """Draw one random sympy system with Lipschitz constants valid by construction.

    Parameters
    ----------
    rng : numpy.random.Generator
    n, m : int
    **terms
        Numbers of terms, as in :func:`random_system_batch`.

    Returns
    -------
    (system, L_df, L_g)
        ``L_df`` bounds the Lipschitz constant of :math:`\\nabla f`, ``L_g`` that of
        :math:`g` (operator 2-norms) on all of :math:`\\mathbb R^n`.

    Examples
    --------
    >>> import numpy as np
    >>> sys_, L_df, L_g = random_system(np.random.default_rng(0), 2, 1)
    >>> sys_.n, sys_.m, L_df >= 0 and L_g >= 0
    (2, 1, True)
    """
    batch = random_system_batch(rng, 1, n, m, **terms)
    return batch.system(0), float(batch.L_df[0]), float(batch.L_g[0])
