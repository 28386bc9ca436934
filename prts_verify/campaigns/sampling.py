"""Sampling of a campaign: random and shipped systems (the truth), grids, ``P_u`` and (reference, source) pairs.

Deterministic per ``numpy.random.SeedSequence([seed, system, case])``."""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from typing import Any

import numpy as np

from prts_verify.campaigns.settings import _GRID, _M_CHOICES, CampaignSettings
from prts_verify.dynamics.affine import AffineModel
from prts_verify.dynamics.random_systems import RandomSystemBatch, random_system_batch
from prts_verify.errors import DimensionError, PrtsError
from prts_verify.geometry import Polytope
from prts_verify.partition import GridPartition
from prts_verify.reach import (
    ControlSet,
)


# ----------------------------------------------------------------------------- systems
class _BatchMember:
    """One member of a :class:`RandomSystemBatch` as a duck-typed system (n, m, f, g, linearize)."""

    def __init__(self, batch: RandomSystemBatch) -> None:
        self.batch = batch
        self.n, self.m = batch.n, batch.m

    def _pts(self, x: np.ndarray) -> tuple[np.ndarray, tuple[int, ...]]:
        xa = np.asarray(x, dtype=np.float64)
        return xa.reshape(1, -1, self.n), xa.shape[:-1]

    def f(self, x: np.ndarray) -> np.ndarray:
        p, sh = self._pts(x)
        return self.batch.f(p).reshape(*sh, self.n)

    def g(self, x: np.ndarray) -> np.ndarray:
        p, sh = self._pts(x)
        return self.batch.g(p).reshape(*sh, self.n, self.m)

    def grad_f(self, x: np.ndarray) -> np.ndarray:
        p, sh = self._pts(x)
        return self.batch.grad_f(p).reshape(*sh, self.n, self.n)

    @functools.cached_property
    def symbolic(self) -> Any:
        """The same function as a sympy system (for the rigorous enclosure of linearizations)."""
        return self.batch.system(0)

    def linearize(self, x_e: np.ndarray) -> AffineModel:
        return self.linearize_many(np.asarray(x_e, dtype=np.float64).reshape(1, self.n))[0]

    def linearize_many(self, X: np.ndarray) -> list[AffineModel]:
        """Float centre linearizations at the rows of ``X``, each with its rigorous enclosure:
        the campaign's truth is the EXACT linearization, not its rounded numbers."""
        from prts_verify.dynamics.enclosure import enclose_linearizations, model_enclosure

        X = np.asarray(X, dtype=np.float64).reshape(-1, self.n)
        pts = X.reshape(1, -1, self.n)
        A = self.batch.grad_f(pts)[0]
        B = self.batch.g(pts)[0]
        c = self.batch.f(pts)[0] - np.einsum("qkl,ql->qk", A, X)
        radii = enclose_linearizations(self.symbolic, X, A, B, c)
        if radii is None:
            raise DimensionError("campaign: a random system without an interval extension (cannot enclose its truth)")
        EA, EB, Ec = radii
        return [AffineModel(A[q], B[q], c[q], x_e=X[q], source="linearization",
                            enclosure=model_enclosure(EA[q], EB[q], Ec[q], X[q])) for q in range(X.shape[0])]


@dataclass(frozen=True)
class _System:
    kind: str  # "random" or "problem"
    truth: Any
    L_df: float
    L_g: float
    name: str
    problem: Any = None

    def params(self) -> dict[str, Any]:
        if self.kind == "problem":
            return {"kind": "problem", "name": self.name, "L_df": self.L_df, "L_g": self.L_g}
        b = self.truth.batch
        arrays = {f.name: np.asarray(getattr(b, f.name)).tolist() for f in dataclasses.fields(b)
                  if f.name not in ("n", "m", "count")}
        return {"kind": "random", "n": b.n, "m": b.m, "arrays": arrays, "L_df": self.L_df, "L_g": self.L_g}


def _system_from_params(p: dict[str, Any]) -> _System:
    if p["kind"] == "problem":
        return _problem_system(p["name"])
    arrays = {k: np.asarray(v, dtype=np.float64) for k, v in p["arrays"].items()}
    batch = RandomSystemBatch(n=int(p["n"]), m=int(p["m"]), count=1, **arrays)
    return _System("random", _BatchMember(batch), float(p["L_df"]), float(p["L_g"]), f"random n={p['n']} m={p['m']}")


@functools.lru_cache(maxsize=8)
def _problem_system(name: str) -> _System:
    from prts_verify.problems import builtin_problem

    prob = builtin_problem(name)
    return _System("problem", prob.system(), float(prob.L_df), float(prob.L_g), name, prob)


@functools.lru_cache(maxsize=64)
def _draw_system(seed: int, j: int, dims: tuple[int, ...], problems: tuple[str, ...], problem_fraction: float
                 ) -> _System:
    rng = np.random.default_rng(np.random.SeedSequence([seed, j]))
    use_problem = bool(problems) and rng.random() < problem_fraction
    pick = int(rng.integers(len(problems))) if problems else 0
    if use_problem:
        sysm = _problem_system(problems[pick])
        if sysm.truth.n in dims:
            return sysm
    n = int(dims[int(rng.integers(len(dims)))])
    # m = 3 only in 3-D and rarely: the Farkas side enumerates 2^m orthant pieces with many
    # rows each, and the batched enumeration backend grows combinatorially with them.
    m = int(rng.choice(_M_CHOICES[n][0], p=_M_CHOICES[n][1]))
    batch = random_system_batch(rng, 1, n, m)
    return _System("random", _BatchMember(batch), float(batch.L_df[0]), float(batch.L_g[0]), f"random n={n} m={m}")


def _dyadic(x: np.ndarray | float) -> np.ndarray:
    return np.round(np.asarray(x, dtype=np.float64) / _GRID) * _GRID


# ----------------------------------------------------------------------------- case geometry
@dataclass(frozen=True, eq=False)
class _Case:
    partition: GridPartition
    P_u: ControlSet
    pairs: list[tuple[tuple[int, ...], tuple[int, ...]]]
    u_desc: dict[str, Any]


def _random_P_u(rng: np.random.Generator, m: int) -> tuple[ControlSet, dict[str, Any]]:
    if m >= 2 and rng.random() < 0.1:
        # A general polytope: the hull of random dyadic points around a random centre.
        for _ in range(10):
            ctr = _dyadic(rng.uniform(-1.0, 1.0, m))
            pts = _dyadic(ctr + rng.normal(0.0, 2.0, (2 * m + 2, m)))
            try:
                P = Polytope.from_float_vrep(pts)
            except PrtsError:
                continue
            if P.volume > 0:
                return ControlSet.from_polytope(P), {"vertices": pts.tolist()}
    lo = _dyadic(np.where(rng.random(m) < 0.8, -np.exp(rng.uniform(np.log(0.25), np.log(6.0), m)),
                          rng.uniform(-2.0, 1.0, m)))
    hi = _dyadic(lo + np.exp(rng.uniform(np.log(0.25), np.log(8.0), m)))
    hi = np.maximum(hi, lo + _GRID)
    return ControlSet.box(lo.tolist(), hi.tolist()), {"lower": lo.tolist(), "upper": hi.tolist()}


def _draw_case(rng: np.random.Generator, sysm: _System, settings: CampaignSettings) -> _Case:
    n, m = sysm.truth.n, sysm.truth.m
    k_pairs = max(1, settings.pairs // {2: 1, 3: 2, 4: 4}[n])
    if sysm.kind == "problem" and rng.random() < 0.5:
        part = sysm.problem.partition
        if rng.random() < 0.5:
            U = ControlSet.from_polytope(sysm.problem.P_u)
            udesc = {"problem": sysm.name}
        else:
            U, udesc = _random_P_u(rng, m)
    else:
        if sysm.kind == "problem":
            dom_lo = np.array([float(x) for x in sysm.problem.partition.lower])
            dom_hi = np.array([float(x) for x in sysm.problem.partition.upper])
        else:
            dom_lo, dom_hi = np.full(n, -6.0), np.full(n, 6.0)
        shape = {2: (3, 7), 3: (3, 5), 4: (2, 4)}[n]
        sh = rng.integers(shape[0], shape[1], n)
        width = np.exp(rng.uniform(np.log(0.05), np.log(1.5))) * np.exp(rng.uniform(-0.4, 0.4, n))
        width = np.maximum(_dyadic(width), _GRID)
        span = width * sh
        lo = _dyadic(dom_lo + rng.random(n) * np.maximum(dom_hi - dom_lo - span, 0.0))
        part = GridPartition(lo.tolist(), (lo + width * sh).tolist(), [int(s) for s in sh])
        U, udesc = _random_P_u(rng, m)
    shape_arr = np.array(part.shape)
    pairs = []
    for _ in range(k_pairs):
        s = tuple(int(i) for i in (rng.random(len(shape_arr)) * shape_arr).astype(int))
        if rng.random() < 0.75:
            nb = sorted(part.neighbors(s).items())
            r = nb[int(rng.integers(len(nb)))][1]
        else:  # a farther reference (diagonal or two steps): larger d, weaker bounds
            off = rng.integers(-2, 3, len(shape_arr))
            r = tuple(int(i) for i in np.clip(np.array(s) + off, 0, shape_arr - 1))
            if r == s:
                continue
        pairs.append((r, s))
    return _Case(part, U, pairs, udesc)


def _cell_box(part: GridPartition, c: tuple[int, ...]) -> dict[str, Any]:
    lo, hi = part.cell(c).box_float
    return {"id": list(c), "lower": lo.tolist(), "upper": hi.tolist()}
