"""Soundness campaigns: check every verdict of the reach layer against the truth.

A campaign draws random control-affine systems whose Lipschitz constants are known by
construction (:func:`prts_verify.dynamics.random_systems.random_system_batch`), and the
shipped problems with their stated constants; on each it draws random grid partitions (2-D,
3-D, 4-D), random ``P_u`` (boxes, some not containing 0, and a few general polytopes) and
random (reference ``r``, source ``s``) pairs, predicts every edge out of ``s`` from the
*true* centre linearization of ``r`` (Prop. 1-2) and checks each claim:

``soundness="pwa"`` (the paper's guarantee, relative to the centre linearization of ``s``)
    * **CERTAIN** -- the certified vertex controls satisfy the vertex conditions (1a)-(2b) of
      the TRUE centre linearization of ``s``: :meth:`Certificate.verify` of a certificate
      re-stated on the true-model :func:`edge_problem` (rigorous float path; a sample is also
      checked exactly in rationals). The own-model decision of the true linearization must
      not be ABSENT.
    * **ABSENT** -- the own-model decision of the true linearization is not CERTAIN, and an
      independent LP oracle (scipy HiGHS on the true-model vertex system at the refuting
      vertex, no code shared with the reach engine) finds no positive margin.
``soundness="nonlinear"`` (relative to the true ``f(x) + g(x) u``)
    * **CERTAIN** -- all the ``pwa`` checks, and closed-loop simulations of the TRUE dynamics
      (:class:`~prts_verify.envs.ode_world.ODEWorld`) under :func:`synthesize_feedback` of the
      certificate from random starts in ``s`` leave through the intended facet within
      :func:`time_bound` ``T0``. Own-model CERTAIN verdicts of the true linearization at
      ``nonlinear`` (the explored-cell case) are simulated the same way.
    * **ABSENT** -- as for ``pwa`` (ABSENT is a statement about the model, never tightened).

Determinism: case ``k`` of system ``j`` draws everything from
``numpy.random.SeedSequence([seed, j, k])`` (the system from ``[seed, j]``), each case is
decided in its own batch, and results are aggregated in (system, case) order, so neither the
chunking, nor the executor, nor the number of workers, nor a resume changes the result.

Resumability: every completed chunk (a range of systems) is appended as one JSON line to the
checkpoint next to the output; ``resume=True`` reads it, skips the chunks already done, and
gives a result identical to an uninterrupted run.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from prts_verify.dynamics.affine import AffineModel
from prts_verify.dynamics.random_systems import RandomSystemBatch, random_system_batch
from prts_verify.envs.ode_world import ODEWorld
from prts_verify.errors import DimensionError, OptionError, PrtsError
from prts_verify.geometry import Polytope
from prts_verify.graph import EdgeClass
from prts_verify.numeric import SIM_EVENT_TOL
from prts_verify.partition import GridPartition
from prts_verify.reach import (
    Certificate,
    CertificateKind,
    ControlSet,
    classify_edges,
    edge_problem,
    predict_edges,
    synthesize_feedback,
    time_bound,
)
from prts_verify.reach.certificates import check_controls_float
from prts_verify.reach.rows import flatten

__all__ = [
    "CampaignResult",
    "CampaignSettings",
    "replay_reproducer",
    "run_case",
    "run_soundness_campaign",
]

#: The independent LP oracle calls a vertex system clearly feasible above this margin (relative
#: to the row size); between 0 and it the oracle is inconclusive (never a violation, counted).
ORACLE_MARGIN_TOL: float = 1e-7
#: Relative slack on ``T0`` for the integrator's event location (SIM_RTOL-level errors).
T0_REL_TOL: float = 1e-6
#: Dyadic grid of every random geometry number, so that cells and ``P_u`` are float-exact.
_GRID = 2.0**-8
_CHECKPOINT_VERSION = 1
#: Input dimensions drawn per state dimension, with their probabilities.
_M_CHOICES = {2: ((1, 2), (0.3, 0.7)), 3: ((1, 2, 3), (0.3, 0.55, 0.15)), 4: ((1, 2), (0.3, 0.7))}


# ----------------------------------------------------------------------------- settings
@dataclass(frozen=True)
class CampaignSettings:
    """Everything that determines a campaign's result (``to_json`` is stored in the checkpoint).

    Parameters
    ----------
    systems : int
        Number of systems (random, or a shipped problem with probability ``problem_fraction``).
    cases : int
        Cases per system: one random grid partition, ``P_u`` and set of (r, s) pairs each.
    seed : int
    dims : tuple of int
        State dimensions to draw from (2, 3, 4).
    bounds : tuple of {"paper", "tight"}
    soundness : tuple of {"pwa", "nonlinear"}
        Every case is predicted at every (bounds, soundness) combination.
    problems : tuple of str
        Shipped problems (:func:`prts_verify.problems.builtin_problem`) mixed in.
    problem_fraction : float
    pairs : int
        (r, s) pairs per case (halved in 3-D, quartered in 4-D).
    starts : int
        Closed-loop starts per simulated CERTAIN verdict.
    max_trajectories : int
        Cap on simulated CERTAIN verdicts per case and setting (spread evenly over them).
    oracle_checks : int
        ABSENT verdicts per case checked by the scipy LP oracle (-1: all).
    exact_checks : int
        CERTAIN verdicts per case re-verified exactly in rationals (besides the rigorous float
        check that every one gets).
    chunk_size : int
        Systems per task (checkpoint granularity).
    t_cap : float
        Simulated-time cap per trajectory; a trajectory with ``T0 > t_cap`` that has not left
        by then is inconclusive (counted), never a violation.
    family : {"random", "adversarial"}
        ``"random"``: the random and shipped systems above (truth: enclosed float
        linearizations). ``"adversarial"``: polynomial systems at coordinates up to 1e10, widths
        down to 1e-6 and exact ties, checked against an exact rational oracle
        (:mod:`prts_verify.campaigns.adversarial`); ``dims``, ``problems`` and the closed-loop
        settings do not apply there (2-D, no simulation).
    """

    systems: int = 20
    cases: int = 4
    seed: int = 0
    dims: tuple[int, ...] = (2, 3, 4)
    bounds: tuple[str, ...] = ("paper", "tight")
    soundness: tuple[str, ...] = ("pwa", "nonlinear")
    problems: tuple[str, ...] = ("paper",)
    problem_fraction: float = 0.1
    pairs: int = 24
    starts: int = 2
    max_trajectories: int = 8
    oracle_checks: int = 16
    exact_checks: int = 1
    chunk_size: int = 1
    t_cap: float = 200.0
    family: str = "random"

    def __post_init__(self) -> None:
        for name in ("systems", "cases", "pairs", "chunk_size"):
            if int(getattr(self, name)) < 1:
                raise DimensionError(f"campaign: {name} must be >= 1, got {getattr(self, name)!r}")
        for name in ("dims", "bounds", "soundness", "problems"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        if not self.dims or any(d not in (2, 3, 4) for d in self.dims):
            raise DimensionError(f"campaign: dims must be a non-empty subset of (2, 3, 4), got {self.dims}")
        if not self.bounds or any(b not in ("paper", "tight") for b in self.bounds):
            raise OptionError(f"campaign: bounds must be 'paper' and/or 'tight', got {self.bounds}")
        if not self.soundness or any(s not in ("pwa", "nonlinear") for s in self.soundness):
            raise OptionError(f"campaign: soundness must be 'pwa' and/or 'nonlinear', got {self.soundness}")
        if self.family not in ("random", "adversarial"):
            raise OptionError(f"campaign: family must be 'random' or 'adversarial', got {self.family!r}")
        if not 0.0 <= self.problem_fraction <= 1.0:
            raise DimensionError(f"campaign: problem_fraction must be in [0, 1], got {self.problem_fraction}")

    @property
    def chunks(self) -> int:
        """Number of chunks (tasks) of ``chunk_size`` systems."""
        return -(-self.systems // self.chunk_size)

    def to_json(self) -> dict[str, Any]:
        """The settings as a JSON object (tuples as lists)."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(self).items()}

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> CampaignSettings:
        """Settings from :meth:`to_json` (unknown keys are ignored)."""
        names = {f.name for f in dataclasses.fields(cls)}
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in d.items() if k in names})

    def digest(self) -> str:
        """A short hash of the settings (checkpoints must match it)."""
        return hashlib.sha256(json.dumps(self.to_json(), sort_keys=True).encode()).hexdigest()[:16]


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


# ----------------------------------------------------------------------------- oracles
def _oracle_lp(cell: Polytope, facet: int, model: AffineModel, U: ControlSet, j: int
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """The oracle's LP at vertex ``j``: ``max obj @ u + const`` s.t. ``A_ub u <= b_ub``."""
    v = cell.vertices_float[j]
    N = cell.A_float
    A, B, c = np.asarray(model.A), np.asarray(model.B), np.asarray(model.c)
    drift = A @ v + c
    rows = [i for i in cell.W[j] if i != facet]
    A_ub = [N[i] @ B for i in rows]
    b_ub = [-(N[i] @ drift) for i in rows]
    H, h = U.H_float, U.h_float
    A_ub = np.vstack([np.asarray(A_ub).reshape(-1, B.shape[1]), H])
    b_ub = np.concatenate([np.asarray(b_ub, dtype=float), h])
    return N[facet] @ B, A_ub, b_ub, float(N[facet] @ drift)


def _oracle_margin(obj: np.ndarray, x: np.ndarray, const: float) -> float:
    val = float(obj @ x + const)
    scale = 1.0 + float(np.abs(obj).sum() * np.abs(x).max(initial=0.0) + abs(const))
    return val / scale


_INFEASIBLE = np.zeros(0)


class _FastHighs:
    """``scipy.optimize.linprog(method="highs")`` for the oracle LP without its per-call
    option checking: the same HiGHS build (scipy's), the same options (presolve on, dual
    simplex, no output), the same CSC model, a fresh solver per LP, and linprog's own
    ``_check_result`` on the solution. Only an optimal, checked solution or HiGHS's
    "infeasible" (linprog's status 2) is answered here; every other outcome returns None and
    the caller asks ``linprog`` itself (so the rare statuses and NaN stay linprog's). ``tests/unit/test_campaign_speed.py`` compares the margins with
    :func:`_oracle_vertex_margin` bit for bit."""

    def __init__(self) -> None:
        import scipy.optimize._highspy._core as h
        from scipy.optimize._linprog_util import _check_result
        from scipy.sparse import csc_array

        self._h, self._check, self._csc = h, _check_result, csc_array
        opts = h.HighsOptions()
        opts.presolve = "on"
        opts.highs_debug_level = h.HighsDebugLevel.kHighsDebugLevelNone
        opts.log_to_console = False
        opts.output_flag = False
        opts.simplex_strategy = h.simplex_constants.SimplexStrategy.kSimplexStrategyDual
        self._opts = opts
        self._inf = float(h.kHighsInf)

    def solve(self, obj: np.ndarray, A_ub: np.ndarray, b_ub: np.ndarray) -> np.ndarray | None:
        """The optimal ``x`` of ``max obj @ u`` s.t. ``A_ub u <= b_ub`` as linprog returns it,
        ``_INFEASIBLE`` where linprog reports status 2, else None (ask linprog)."""
        h = self._h
        c = -np.asarray(obj, dtype=np.float64)
        A = self._csc(np.asarray(A_ub, dtype=np.float64))
        rhs = np.asarray(b_ub, dtype=np.float64).copy()
        n, mrows = c.size, rhs.size
        rhs[np.isinf(rhs)] = np.sign(rhs[np.isinf(rhs)]) * self._inf
        lp = h.HighsLp()
        lp.num_col_ = n
        lp.num_row_ = mrows
        lp.a_matrix_.num_col_ = n
        lp.a_matrix_.num_row_ = mrows
        lp.a_matrix_.format_ = h.MatrixFormat.kColwise
        lp.col_cost_ = c
        lp.col_lower_ = np.full(n, -self._inf)
        lp.col_upper_ = np.full(n, self._inf)
        lp.row_lower_ = np.full(mrows, -self._inf)
        lp.row_upper_ = rhs
        lp.a_matrix_.start_ = A.indptr
        lp.a_matrix_.index_ = A.indices
        lp.a_matrix_.value_ = A.data
        hs = h._Highs()
        if hs.passOptions(self._opts) == h.HighsStatus.kError or hs.passModel(lp) == h.HighsStatus.kError:
            return None
        if hs.run() == h.HighsStatus.kError:
            return None
        status = hs.getModelStatus()
        if status == h.HighsModelStatus.kInfeasible:  # linprog: status 2, no x
            return _INFEASIBLE
        if status != h.HighsModelStatus.kOptimal:
            return None
        sol = hs.getSolution()
        x = np.array(sol.col_value)
        slack = rhs - sol.row_value
        bounds = np.array([[-np.inf, np.inf]] * n)
        status, _msg = self._check(x, hs.getInfo().objective_function_value, 0, slack, np.array([]), bounds, 1e-9,
                                   "", None)
        return x if status == 0 else None


@functools.lru_cache(maxsize=1)
def _fast_highs() -> _FastHighs | None:
    try:
        return _FastHighs()
    except (ImportError, AttributeError):  # another scipy layout: linprog answers every LP
        return None


def _oracle_vertex_margin_fast(cell: Polytope, facet: int, model: AffineModel, U: ControlSet, j: int) -> float:
    """:func:`_oracle_vertex_margin` with the optimal case through :class:`_FastHighs`."""
    fast = _fast_highs()
    if fast is not None:
        obj, A_ub, b_ub, const = _oracle_lp(cell, facet, model, U, j)
        x = fast.solve(obj, A_ub, b_ub)
        if x is _INFEASIBLE:  # as in _oracle_vertex_margin: the vertex system is infeasible too
            return -math.inf
        if x is not None:
            return _oracle_margin(obj, x, const)
    return _oracle_vertex_margin(cell, facet, model, U, j)


def _oracle_vertex_margin(cell: Polytope, facet: int, model: AffineModel, U: ControlSet, j: int) -> float:
    """Independent LP oracle (scipy HiGHS): max of the strict row at vertex ``j`` over the
    non-strict rows and ``P_u`` of the TRUE model, relative to the row size (NaN if it failed)."""
    from scipy.optimize import linprog

    obj, A_ub, b_ub, const = _oracle_lp(cell, facet, model, U, j)
    res = linprog(-obj, A_ub=A_ub, b_ub=b_ub, bounds=[(None, None)] * obj.shape[0], method="highs")
    if res.status == 2:  # the non-strict rows and P_u are infeasible: the vertex system is too
        return -math.inf
    if res.status != 0:
        return math.nan
    val = float(obj @ res.x + const)
    scale = 1.0 + float(np.abs(obj).sum() * np.abs(res.x).max(initial=0.0) + abs(const))
    return val / scale


def _cell_key(c: Any) -> Any:
    return list(c) if isinstance(c, tuple) else c


def _cell_box(part: GridPartition, c: tuple[int, ...]) -> dict[str, Any]:
    P = part.cell(c)
    V = P.vertices_float
    return {"id": list(c), "lower": V.min(axis=0).tolist(), "upper": V.max(axis=0).tolist()}


class _World:
    """The TRUE system behind ODEWorld, one per case (the integrator is the project's)."""

    def __init__(self, truth: Any, part: GridPartition) -> None:
        lo = np.array([float(x) for x in part.lower])
        hi = np.array([float(x) for x in part.upper])
        pad = np.maximum(hi - lo, 1.0)
        self.env = ODEWorld(truth, domain=(lo - pad, hi + pad))


def _simulate(world: _World, verdict: Any, P: Polytope, x0: np.ndarray, t_cap: float) -> dict[str, Any]:
    """One closed loop from ``x0``: returns {"ok", "inconclusive", details}."""
    law = synthesize_feedback(verdict.certificate)
    T0 = time_bound(verdict, x0)
    horizon = min(T0 * (1.0 + T0_REL_TOL) + 1e-9, t_cap)
    env = world.env
    env.reset(x0, seed=0)
    region = (P.A_float, P.b_float)
    rec = max(horizon / 40.0, 1e-6)
    try:
        roll = env.run_feedback(law, t_max=horizon, region=region, record_dt=rec)
    except PrtsError as e:
        return {"ok": False, "inconclusive": False, "why": f"simulation error: {e}", "T0": T0}
    xf = roll.final_state
    e = verdict.facet
    on_e = (P.A_float[e] @ xf - P.b_float[e]) / np.linalg.norm(P.A_float[e]) >= -10 * SIM_EVENT_TOL
    t_exit = float(roll.duration)
    info = {"T0": T0, "t_exit": t_exit, "exit_row": roll.exit_row, "reason": roll.reason, "x0": x0.tolist(),
            "x_final": xf.tolist()}
    if roll.exited and (roll.exit_row == e or on_e) and t_exit <= T0 * (1.0 + T0_REL_TOL) + 1e-9:
        return {"ok": True, "inconclusive": False, **info}
    if roll.reason == "time" and T0 > t_cap:
        return {"ok": True, "inconclusive": True, **info}
    why = "no exit within T0" if roll.reason == "time" else f"left through facet {roll.exit_row}, not {e}"
    return {"ok": False, "inconclusive": False, "why": why, **info}


# ----------------------------------------------------------------------------- batched checks
def _verify_controls_float_batch(certs: list[Certificate], U: ControlSet) -> list[bool]:
    """``[c.verify(exact=False) for c in certs]`` (vertex-controls certificates sharing ``U``)
    with one :func:`flatten` and one :func:`check_controls_float` per row count for all of them.

    Every vertex system is checked by the same elementwise float operations as in
    ``Certificate.verify`` (the rigorous sums run along the term axis, per system), so each
    result is the per-certificate one; certificates that ``verify`` sends elsewhere are left to
    it: inexact normals or ``P_u`` (the exact check), and cells with off-grid vertices (whose
    vertex error term ``verify`` adds per certificate). tests/unit/test_campaign_speed.py
    compares the two on every certificate of a campaign."""
    out: list[bool | None] = [None] * len(certs)
    batch = []
    for q, c in enumerate(certs):
        cell = c.problem.cell
        if cell.normals_exact and c.problem.P_u.float_exact and not np.any(cell.vertex_error):
            batch.append(q)
        else:
            out[q] = c.verify(exact=False)
    if batch:
        probs = [certs[q].problem for q in batch]
        good = np.ones(len(batch), dtype=bool)
        for rows in flatten(probs).values():
            u = np.stack([certs[batch[i]].controls[jj] for i, jj in zip(rows.job.tolist(), rows.j.tolist())])
            ok, _ = check_controls_float(rows, u, U)
            good[rows.job[~ok]] = False
        for i, q in enumerate(batch):
            out[q] = bool(good[i])
    return [bool(x) for x in out]


# ----------------------------------------------------------------------------- one case
def _fails_for_every_model(cell: Polytope, facet: int, model: AffineModel, U: ControlSet, controls: Any) -> bool:
    """Whether the vertex controls violate the conditions for EVERY model within the truth's
    enclosure radius (exact rows of the float truth, widened by ``||n|| mu(v)``). Without an
    enclosure the float truth is the truth (a plain exact check)."""
    from fractions import Fraction

    from prts_verify.reach.conditions import CellGeometry, EdgeProblem, Side

    geom = CellGeometry.of(cell)
    enc = getattr(model, "enclosure", None)
    mu = np.zeros(geom.M) if enc is None else enc.radius(geom.vertices_float, U.abs_max_upper, v_err=geom.vertex_error)
    plain = AffineModel(model.A, model.B, model.c, x_e=model.x_e, source=model.source)
    mu.setflags(write=False)
    prob = EdgeProblem(geom, int(facet), plain, U, 0.0, mu, 0.0)
    C = np.asarray(controls, dtype=np.float64)
    for j in range(geom.M):
        uq = tuple(Fraction(float(x)) for x in C[j])
        if not U.contains_exact(uq):
            return True
        g, r = prob.row_affine_exact(j, int(facet), Side.EXPANDED, None)
        if not sum((a * x for a, x in zip(g, uq)), Fraction(0)) + r > 0:
            return True
        for i in prob.nonstrict_facets(j):
            g, r = prob.row_affine_exact(j, i, Side.EXPANDED, None)
            if sum((a * x for a, x in zip(g, uq)), Fraction(0)) + r > 0:
                return True
    return False


def _empty_counts() -> dict[str, int]:
    return {c.value: 0 for c in EdgeClass}


def run_case(settings: CampaignSettings, j: int, k: int) -> dict[str, Any]:
    """Run case ``k`` of system ``j`` and check every verdict (see the module docstring).

    Returns a JSON-able dict: ``counts`` per "bounds/soundness" setting, ``checks`` (numbers
    of checks done, per kind) and ``violations`` (each with everything a reproducer needs).
    """
    sysm = _draw_system(settings.seed, j, settings.dims, settings.problems, settings.problem_fraction)
    rng = np.random.default_rng(np.random.SeedSequence([settings.seed, j, k]))
    case = _draw_case(rng, sysm, settings)
    part, U, truth = case.partition, case.P_u, sysm.truth
    checks = {"certain_verified": 0, "certain_exact": 0, "absent_vs_own": 0, "absent_oracle": 0,
              "oracle_inconclusive": 0, "trajectories": 0, "trajectories_inconclusive": 0,
              "own_nonlinear_certain": 0}
    counts: dict[str, dict[str, int]] = {}
    violations: list[dict[str, Any]] = []
    if not case.pairs:
        return {"system": j, "case": k, "counts": counts, "checks": checks, "violations": violations}
    cells = sorted({c for p in case.pairs for c in p})
    # the truth: float linearizations with their rigorous enclosures (grid centres are dyadic
    # here, so the float centres are the exact ones)
    if hasattr(truth, "linearize_many"):
        models = dict(zip(cells, truth.linearize_many(np.stack([part.center_float(c) for c in cells]))))
    else:
        models = {c: truth.linearize(part.center_float(c)) for c in cells}
    sources = sorted({s for _r, s in case.pairs})
    own_edges = [(s, t) for s in sources for _i, t in sorted(part.neighbors(s).items())]
    own = classify_edges(part, models, U, edges=own_edges)
    world: _World | None = None

    def record(kind: str, bounds: str, sound: str, key: tuple, v: Any, detail: dict[str, Any]) -> None:
        r, s, t = key
        violations.append({
            "kind": kind, "seed": settings.seed, "system": j, "case": k, "bounds": bounds, "soundness": sound,
            "source": _cell_box(part, s), "target": _cell_key(t), "reference": _cell_box(part, r),
            "facet": v.facet if v is not None else None,
            "verdict": v.edge_class.value if v is not None else None,
            "margin": None if v is None or not math.isfinite(v.margin) else v.margin,
            "reason": v.reason if v is not None else "", "detail": detail,
            "partition": {"lower": [float(x) for x in part.lower], "upper": [float(x) for x in part.upper],
                          "shape": list(part.shape)},
            "P_u": case.u_desc, "system_params": sysm.params(),
        })

    for bounds in settings.bounds:
        for sound in settings.soundness:
            V = predict_edges(part, case.pairs, models, U, L_df=sysm.L_df, L_g=sysm.L_g, bounds=bounds,
                              soundness=sound)
            cnt = counts.setdefault(f"{bounds}/{sound}", _empty_counts())
            certain_keys, absent_keys = [], []
            for key, v in V.items():
                cnt[v.edge_class.value] += 1
                if v.edge_class is EdgeClass.CERTAIN:
                    certain_keys.append(key)
                elif v.edge_class is EdgeClass.ABSENT:
                    absent_keys.append(key)
            # CERTAIN: the controls certify the TRUE centre linearization of s (Prop. 1).
            certs = [Certificate(CertificateKind.VERTEX_CONTROLS,
                                 edge_problem(part.cell(key[1]), V[key].facet, models[key[1]], U),
                                 controls=V[key].certificate.controls) for key in certain_keys]
            float_ok = _verify_controls_float_batch(certs, U)
            for q, key in enumerate(certain_keys):
                _r, s, t = key
                v = V[key]
                cert = certs[q]
                ok = float_ok[q]
                checks["certain_verified"] += 1
                if q < settings.exact_checks:
                    ok_exact = cert.verify(exact=True)
                    checks["certain_exact"] += 1
                    if ok_exact != ok and ok:
                        record("float_exact_disagree", bounds, sound, key, v, {})
                    ok = ok and ok_exact
                if not ok:
                    # the strong check holds the controls against EVERY model of the truth's
                    # enclosure; a violation needs them to fail for every one of them
                    if _fails_for_every_model(part.cell(s), v.facet, models[s], U, v.certificate.controls):
                        record("prop1_controls_fail_true_model", bounds, sound, key, v,
                               {"controls": np.asarray(v.certificate.controls).tolist()})
                    else:
                        checks["certain_within_enclosure"] = checks.get("certain_within_enclosure", 0) + 1
                if own[(s, t)].edge_class is EdgeClass.ABSENT:
                    record("prop1_certain_vs_own_absent", bounds, sound, key, v, {})
            # ABSENT: the true model has no certificate (own decision, independent LP oracle).
            n_or = len(absent_keys) if settings.oracle_checks < 0 else min(settings.oracle_checks, len(absent_keys))
            oracle_idx = set(np.linspace(0, len(absent_keys) - 1, n_or).round().astype(int).tolist()) if n_or else set()
            for q, key in enumerate(absent_keys):
                _r, s, t = key
                v = V[key]
                checks["absent_vs_own"] += 1
                if own[(s, t)].edge_class is EdgeClass.CERTAIN:
                    record("prop2_absent_vs_own_certain", bounds, sound, key, v, {})
                if q in oracle_idx:
                    jv = int(v.certificate.vertex)
                    val = _oracle_vertex_margin_fast(part.cell(s), v.facet, models[s], U, jv)
                    checks["absent_oracle"] += 1
                    if math.isnan(val) or 0.0 < val <= ORACLE_MARGIN_TOL:
                        checks["oracle_inconclusive"] += 1
                    elif val > ORACLE_MARGIN_TOL:
                        record("prop2_absent_vs_lp_oracle", bounds, sound, key, v, {"vertex": jv, "oracle": val})
            # nonlinear CERTAIN: closed loop of the TRUE dynamics.
            if sound == "nonlinear" and certain_keys:
                world = world or _World(truth, part)
                n_sim = min(settings.max_trajectories, len(certain_keys))
                pick = np.linspace(0, len(certain_keys) - 1, n_sim).round().astype(int)
                for q in sorted(set(pick.tolist())):
                    key = certain_keys[q]
                    _sim_verdict(settings, rng, world, part, key, V[key], bounds, sound, checks, record)
    if "nonlinear" in settings.soundness:
        own_nl = classify_edges(part, models, U, edges=own_edges, soundness="nonlinear", L_df=sysm.L_df,
                                L_g=sysm.L_g)
        cert = [(s, t) for (s, t), v in own_nl.items() if v.edge_class is EdgeClass.CERTAIN]
        checks["own_nonlinear_certain"] += len(cert)
        if cert:
            world = world or _World(truth, part)
            n_sim = min(settings.max_trajectories, len(cert))
            for q in sorted(set(np.linspace(0, len(cert) - 1, n_sim).round().astype(int).tolist())):
                s, t = cert[q]
                _sim_verdict(settings, rng, world, part, (s, s, t), own_nl[(s, t)], "own", "nonlinear", checks,
                             record)
    return {"system": j, "case": k, "counts": counts, "checks": checks, "violations": violations}


def _sim_verdict(settings: CampaignSettings, rng: np.random.Generator, world: _World, part: GridPartition,
                 key: tuple, v: Any, bounds: str, sound: str, checks: dict[str, int],
                 record: Callable[..., None]) -> None:
    _r, s, _t = key
    P = part.cell(s)
    V = P.vertices_float
    lo, hi = V.min(axis=0), V.max(axis=0)
    for _ in range(settings.starts):
        x0 = lo + (hi - lo) * rng.uniform(0.02, 0.98, len(lo))
        out = _simulate(world, v, P, x0, settings.t_cap)
        checks["trajectories"] += 1
        if out["inconclusive"]:
            checks["trajectories_inconclusive"] += 1
        if not out["ok"]:
            record("closed_loop", bounds, sound, key, v, {k2: out[k2] for k2 in out if k2 not in ("ok",)}
                   | {"controls": np.asarray(v.certificate.controls).tolist()})


def run_chunk(settings_json: dict[str, Any], chunk: int) -> dict[str, Any]:
    """Task entry point (picklable): every case of the systems of one chunk."""
    settings = CampaignSettings.from_json(settings_json)
    t0 = time.perf_counter()
    first = chunk * settings.chunk_size
    last = min(settings.systems, first + settings.chunk_size)
    if settings.family == "adversarial":
        from prts_verify.campaigns.adversarial import run_adversarial_case as run
    else:
        run = run_case
    cases = [run(settings, j, k) for j in range(first, last) for k in range(settings.cases)]
    return {"chunk": chunk, "cases": cases, "elapsed": time.perf_counter() - t0}


# ----------------------------------------------------------------------------- aggregation
@dataclass(frozen=True, eq=False)
class CampaignResult:
    """Aggregate of a campaign; ``to_json`` has the SPEC section 4 keys of ``soundness``."""

    settings: CampaignSettings
    cases: int
    counts: dict[str, dict[str, int]]
    checks: dict[str, int]
    violations: list[dict[str, Any]]
    chunks_done: int
    wall_time: float
    compute_time: float
    executor: str = "in-process"
    workers: int = 1
    reproducer_files: list[str] = field(default_factory=list)
    checkpoint: str | None = None

    @property
    def complete(self) -> bool:
        """Whether every chunk has run."""
        return self.chunks_done == self.settings.chunks

    @property
    def verdicts(self) -> dict[str, int]:
        """Verdict counts per class over all settings."""
        out = _empty_counts()
        for c in self.counts.values():
            for k, v in c.items():
                out[k] += v
        return out

    @property
    def total_verdicts(self) -> int:
        """Number of verdicts checked."""
        return sum(self.verdicts.values())

    @property
    def decided_fraction(self) -> float:
        """Fraction of verdicts that are CERTAIN or ABSENT."""
        v = self.verdicts
        return (v["certain"] + v["absent"]) / max(1, sum(v.values()))

    def deterministic_json(self) -> dict[str, Any]:
        """The part of :meth:`to_json` that depends only on the settings (no timings, paths)."""
        v = self.verdicts
        return {
            "cases": self.cases,
            "verdicts": v,
            "total_verdicts": sum(v.values()),
            "violations": len(self.violations),
            "violation_cases": [{k: x[k] for k in ("kind", "seed", "system", "case", "bounds", "soundness")}
                                | {"source": x["source"]["id"], "target": x["target"], "facet": x["facet"]}
                                for x in self.violations],
            "decided_fraction": self.decided_fraction,
            "by_setting": self.counts,
            "checks": self.checks,
            "complete": self.complete,
            "chunks": {"done": self.chunks_done, "total": self.settings.chunks},
            "settings": self.settings.to_json(),
        }

    def to_json(self) -> dict[str, Any]:
        """The SPEC section 4 ``soundness`` object, with throughput and the reproducing command."""
        d = self.deterministic_json()
        for vc, f in zip(d["violation_cases"], self.reproducer_files or [None] * len(self.violations)):
            vc["file"] = f
        t = max(self.wall_time, 1e-12)
        d["throughput"] = {
            "verdicts_per_s": self.total_verdicts / t,
            "trajectories_per_s": self.checks.get("trajectories", 0) / t,
            "cases_per_s": self.cases / t,
            "wall_time": self.wall_time,
            "compute_time": self.compute_time,
            "executor": self.executor,
            "workers": self.workers,
        }
        d["checkpoint"] = self.checkpoint
        d["reproduce"] = _command(self.settings)
        return d

    def summary(self) -> str:
        """One line for the CLI: cases, verdicts, violations, throughput."""
        v = self.verdicts
        c = self.checks
        return (f"{self.cases} cases, {sum(v.values())} verdicts (certain {v['certain']}, absent {v['absent']}, "
                f"uncertain {v['uncertain']}; decided {self.decided_fraction:.1%}), {c.get('trajectories', 0)} "
                f"closed-loop trajectories, {len(self.violations)} violations; "
                f"{self.total_verdicts / max(self.wall_time, 1e-12):.0f} verdicts/s over {self.wall_time:.1f} s"
                + ("" if self.complete else f" [partial: {self.chunks_done}/{self.settings.chunks} chunks]"))


def _command(s: CampaignSettings) -> str:
    """The CLI line of these settings; settings without a CLI flag follow as ``--name value``
    (``python -c`` with :func:`run_soundness_campaign` accepts them all as keywords)."""
    dims = " ".join(str(d) for d in s.dims)
    line = (f"prts-verify soundness --systems {s.systems} --cases {s.cases} --seed {s.seed} --dim {dims} "
            f"--bounds {','.join(s.bounds)} --soundness {','.join(s.soundness)}")
    default = CampaignSettings()
    for f in dataclasses.fields(s):
        if f.name in ("systems", "cases", "seed", "dims", "bounds", "soundness"):
            continue
        val = getattr(s, f.name)
        if val != getattr(default, f.name):
            line += f" --{f.name.replace('_', '-')} {','.join(map(str, val)) if isinstance(val, tuple) else val}"
    return line + " --json OUT"


def _aggregate(settings: CampaignSettings, chunks: dict[int, dict[str, Any]]) -> tuple[int, dict, dict, list]:
    counts: dict[str, dict[str, int]] = {}
    checks: dict[str, int] = {}
    violations: list[dict[str, Any]] = []
    cases = 0
    for ch in sorted(chunks):
        for case in sorted(chunks[ch]["cases"], key=lambda c: (c["system"], c["case"])):
            cases += 1
            for key, cnt in case["counts"].items():
                tgt = counts.setdefault(key, _empty_counts())
                for k, v in cnt.items():
                    tgt[k] += v
            for k, v in case["checks"].items():
                checks[k] = checks.get(k, 0) + v
            violations.extend(case["violations"])
    counts = {k: counts[k] for k in sorted(counts)}
    return cases, counts, checks, violations


def _read_checkpoint(path: Path, settings: CampaignSettings) -> dict[int, dict[str, Any]]:
    done: dict[int, dict[str, Any]] = {}
    if not path.exists():
        return done
    with path.open(encoding="utf-8") as fh:
        lines = fh.read().splitlines()
    if not lines:
        return done
    head = json.loads(lines[0])
    if head.get("digest") != settings.digest():
        raise DimensionError(f"checkpoint {path} belongs to other settings ({head.get('settings')}); "
                             "remove it or run without --resume")
    for line in lines[1:]:
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            break  # a line cut by an interruption: that chunk is simply redone
        done[int(rec["chunk"])] = rec
    return done


def checkpoint_path(out: str | Path) -> Path:
    """The checkpoint (JSON lines) next to the output ``out``: ``OUT.checkpoint.jsonl``."""
    p = Path(out)
    return p.with_name(p.name + ".checkpoint.jsonl")


def write_reproducers(violations: list[dict[str, Any]], directory: str | Path) -> list[str]:
    """Write one JSON reproducer per violation; returns the paths."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    out = []
    for i, v in enumerate(violations):
        p = d / f"violation_s{v['seed']}_sys{v['system']}_case{v['case']}_{i}.json"
        p.write_text(json.dumps(v, indent=1) + "\n", encoding="utf-8")
        out.append(str(p))
    return out


def run_soundness_campaign(
    systems: int = 20,
    cases: int = 4,
    *,
    seed: int = 0,
    dims: tuple[int, ...] | list[int] | int = (2, 3, 4),
    bounds: tuple[str, ...] | list[str] | str = ("paper", "tight"),
    soundness: tuple[str, ...] | list[str] | str = ("pwa", "nonlinear"),
    workers: int | None = None,
    scheduler: str | None = None,
    out: str | Path | None = None,
    resume: bool = False,
    max_chunks: int | None = None,
    progress: bool | None = None,
    executor: Any = None,
    **options: Any,
) -> CampaignResult:
    """Run a soundness campaign (module docstring) and return its result.

    Parameters
    ----------
    systems, cases, seed, dims, bounds, soundness
        See :class:`CampaignSettings` (a single value is accepted for the tuples).
    workers, scheduler
        In-process (default), a Dask LocalCluster of ``workers``, or a running scheduler.
    out : path, optional
        Where the JSON result goes (written here when given); the checkpoint
        ``OUT.checkpoint.jsonl`` and the reproducers ``OUT.reproducers/`` sit next to it.
    resume : bool
        Continue from the checkpoint (same settings required); else it is started afresh.
    max_chunks : int, optional
        Run at most this many new chunks, then return a partial result (``complete`` False).
    progress : bool, optional
        tqdm bar on stderr; default: only when stderr is a TTY.
    executor : object, optional
        An executor from :func:`prts_verify.campaigns.distributed.make_executor` (overrides
        ``workers``/``scheduler``; the caller closes it).
    **options
        Other :class:`CampaignSettings` fields (``pairs``, ``starts``, ``chunk_size``, ...).

    Returns
    -------
    CampaignResult
    """
    from prts_verify.campaigns.distributed import make_executor

    def tup(x: Any) -> tuple:
        return (x,) if isinstance(x, (int, str)) else tuple(x)

    settings = CampaignSettings(systems=systems, cases=cases, seed=seed, dims=tup(dims), bounds=tup(bounds),
                                soundness=tup(soundness), **options)
    t_start = time.perf_counter()
    ck = checkpoint_path(out) if out is not None else None
    done: dict[int, dict[str, Any]] = {}
    if ck is not None:
        ck.parent.mkdir(parents=True, exist_ok=True)
        if resume:
            done = _read_checkpoint(ck, settings)
        if not resume or not ck.exists() or ck.stat().st_size == 0:
            ck.write_text(json.dumps({"version": _CHECKPOINT_VERSION, "digest": settings.digest(),
                                      "settings": settings.to_json()}) + "\n", encoding="utf-8")
        else:  # rewrite without a possibly cut last line, so appends stay parseable
            head = ck.read_text(encoding="utf-8").splitlines()[0]
            with ck.open("w", encoding="utf-8") as fh:
                fh.write(head + "\n")
                for ch in sorted(done):
                    fh.write(json.dumps(done[ch]) + "\n")
    todo = [c for c in range(settings.chunks) if c not in done]
    if max_chunks is not None:
        todo = todo[: max(0, int(max_chunks))]
    show = sys.stderr.isatty() if progress is None else progress
    own_exec = executor is None
    ex = executor if executor is not None else make_executor(workers, scheduler)
    compute = sum(float(c.get("elapsed", 0.0)) for c in done.values())
    try:
        from tqdm import tqdm

        bar = tqdm(total=settings.chunks, initial=len(done), disable=not show, unit="chunk", desc="soundness")
        sj = settings.to_json()
        with bar:
            for rec in ex.imap_unordered(run_chunk, [(sj, c) for c in todo]):
                done[int(rec["chunk"])] = rec
                compute += float(rec["elapsed"])
                if ck is not None:
                    with ck.open("a", encoding="utf-8") as fh:
                        fh.write(json.dumps(rec) + "\n")
                        fh.flush()
                        os.fsync(fh.fileno())
                bar.update(1)
                nv = sum(len(c["violations"]) for c in rec["cases"])
                if nv:
                    bar.write(f"chunk {rec['chunk']}: {nv} violation(s)")
    finally:
        if own_exec:
            ex.close()
    n_cases, counts, checks, violations = _aggregate(settings, done)
    files: list[str] = []
    if out is not None and violations:
        files = write_reproducers(violations, Path(str(out) + ".reproducers"))
    res = CampaignResult(settings, n_cases, counts, checks, violations, len(done), time.perf_counter() - t_start,
                         compute, getattr(ex, "name", "custom"), int(getattr(ex, "workers", 1)), files,
                         str(ck) if ck is not None else None)
    if out is not None:
        Path(out).write_text(json.dumps(res.to_json(), indent=1) + "\n", encoding="utf-8")
    return res


# ----------------------------------------------------------------------------- replay
def replay_reproducer(path: str | Path) -> dict[str, Any]:
    """Re-run the case of a reproducer file and return its fresh violations.

    The file names the settings-independent seed triple ``(seed, system, case)``; the system
    parameters, cell, facet, reference and verdict stored beside it document the violation
    without the toolbox. The replay uses the stored system parameters (so it also works after
    the random family changes) with the campaign defaults for everything else.
    """
    rec = json.loads(Path(path).read_text(encoding="utf-8"))
    sysm = _system_from_params(rec["system_params"])
    part = GridPartition(rec["partition"]["lower"], rec["partition"]["upper"], rec["partition"]["shape"])
    pu = rec["P_u"]
    if "problem" in pu:
        U = ControlSet.from_polytope(sysm.problem.P_u)
    elif "vertices" in pu:
        U = ControlSet.from_polytope(Polytope.from_float_vrep(np.asarray(pu["vertices"])))
    else:
        U = ControlSet.box(pu["lower"], pu["upper"])
    r, s = tuple(rec["reference"]["id"]), tuple(rec["source"]["id"])
    t = tuple(rec["target"])
    models = {c: sysm.truth.linearize(part.center_float(c)) for c in {r, s}}
    out: dict[str, Any] = {"file": str(path), "kind": rec["kind"]}
    if rec["bounds"] == "own":
        v = classify_edges(part, {s: models[s]}, U, edges=[(s, t)], soundness="nonlinear", L_df=sysm.L_df,
                           L_g=sysm.L_g)[(s, t)]
    else:
        V = predict_edges(part, [(r, s)], models, U, L_df=sysm.L_df, L_g=sysm.L_g, bounds=rec["bounds"],
                          soundness=rec["soundness"])
        v = V[(r, s, t)]
    out["verdict"] = v.edge_class.value
    own = classify_edges(part, {s: models[s]}, U, edges=[(s, t)])[(s, t)]
    out["own_model"] = own.edge_class.value
    if v.edge_class is EdgeClass.CERTAIN:
        prob = edge_problem(part.cell(s), v.facet, models[s], U)
        out["controls_verify_true_model"] = Certificate(
            CertificateKind.VERTEX_CONTROLS, prob, controls=v.certificate.controls).verify(exact=True)
        if rec["kind"] == "closed_loop" and "x0" in rec["detail"]:
            sim = _simulate(_World(sysm.truth, part), v, part.cell(s), np.asarray(rec["detail"]["x0"]), 1e9)
            out["closed_loop"] = sim
    elif v.edge_class is EdgeClass.ABSENT:
        out["oracle"] = _oracle_vertex_margin(part.cell(s), v.facet, models[s], U, int(v.certificate.vertex))
    return out
