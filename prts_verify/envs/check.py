"""Check a world against the Environment protocol: the battery every shipped world passes.

A planner trusts a world for three things: shapes and times as the protocol states them
(:class:`~prts_verify.envs.base.Environment`), determinism under a seed (a mission and its log
replay bit for bit), and a closed-loop rollout that stops on the region's boundary or at its time
limit. :func:`check_world` runs those checks on a world you built -- your own MJCF model, a
wrapper around hardware logs, a new simulator -- and returns a :class:`WorldReport` that says
which passed and why the others did not; the package's own conformance test runs the same
function on every shipped world.

Example
-------
>>> import numpy as np, sympy as sp
>>> from prts_verify.envs.check import check_world, box_region
>>> from prts_verify.envs.ode_world import ODEWorld
>>> from prts_verify.dynamics.system import ControlAffineSystem
>>> x1, x2, u1 = sp.symbols("x1 x2 u1")
>>> system = ControlAffineSystem([x1, x2], [u1], [x2, -x1], [[0], [1]])
>>> report = check_world(lambda noise: ODEWorld(system, domain=([-4, -4], [4, 4]), noise=noise),
...                      x0=[0.1, 0.0], u=[0.5], dt=0.05, region=box_region([-1, -1], [1, 1]),
...                      policy=lambda x: np.array([3.0]), t_max=10.0, t_short=0.05)
>>> report.ok
True
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from prts_verify.envs.base import Environment, Observation, Rollout, StepResult
from prts_verify.errors import DimensionError, NonFiniteError, PrtsError

__all__ = ["WorldCheck", "WorldReport", "box_region", "check_world"]


def box_region(lower: Sequence[float], upper: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """``(H, h)`` of the box ``[lower, upper]`` with rows ``-x_1, +x_1, -x_2, +x_2, ...`` (the box
    facet order of the partitions).

    Parameters
    ----------
    lower, upper : sequence of float
        The box's corners.
    """
    lo, hi = np.asarray(lower, dtype=float).reshape(-1), np.asarray(upper, dtype=float).reshape(-1)
    if lo.shape != hi.shape:
        raise DimensionError(f"box_region: lower and upper differ in shape: {lo.shape} and {hi.shape}")
    n = lo.size
    H = np.zeros((2 * n, n))
    h = np.zeros(2 * n)
    for k in range(n):
        H[2 * k, k], h[2 * k] = -1.0, -lo[k]
        H[2 * k + 1, k], h[2 * k + 1] = 1.0, hi[k]
    return H, h


@dataclass(frozen=True)
class WorldCheck:
    """One check of :func:`check_world`: its ``name``, whether it ``passed`` (None: it does not
    apply, ``detail`` says why) and what went wrong."""

    name: str
    passed: bool | None
    detail: str = ""


@dataclass(frozen=True)
class WorldReport:
    """The outcome of :func:`check_world`, one :class:`WorldCheck` per check."""

    checks: tuple[WorldCheck, ...]

    @property
    def ok(self) -> bool:
        """Whether no check failed (checks that do not apply do not count)."""
        return all(c.passed is not False for c in self.checks)

    @property
    def failures(self) -> list[WorldCheck]:
        """The checks that failed."""
        return [c for c in self.checks if c.passed is False]

    def __str__(self) -> str:
        mark = {True: "pass", False: "FAIL", None: "n/a "}
        return "\n".join(f"{mark[c.passed]}  {c.name}" + (f": {c.detail}" if c.detail else "") for c in self.checks)

    def _repr_html_(self) -> str:
        import html

        color = {True: "green", False: "red", None: "gray"}
        word = {True: "pass", False: "FAIL", None: "n/a"}
        rows = "".join(f"<tr><td style='color:{color[c.passed]}'>{word[c.passed]}</td><td>{html.escape(c.name)}</td>"
                       f"<td style='text-align:left'>{html.escape(c.detail)}</td></tr>" for c in self.checks)
        head = "conforms" if self.ok else f"{len(self.failures)} check(s) failed"
        return f"<b>WorldReport</b>: {head}<table>{rows}</table>"


class _CheckFailedError(Exception):
    """A check's finding (never leaves this module)."""


def _require(cond: bool, what: str) -> None:
    if not cond:
        raise _CheckFailedError(what)


def _float_vector(a: Any, n: int, what: str) -> None:
    _require(isinstance(a, np.ndarray) and a.dtype == np.float64 and a.shape == (n,),
             f"{what}: expected a float64 array of shape ({n},), got {type(a).__name__} "
             f"{getattr(a, 'dtype', '')} {getattr(a, 'shape', '')}")
    _require(bool(np.all(np.isfinite(a))), f"{what}: not finite")


def _raises(kind: type[PrtsError], call: Callable[[], object], what: str) -> None:
    try:
        call()
    except kind:
        return
    except Exception as e:  # noqa: BLE001 - the finding is which error came instead
        raise _CheckFailedError(f"{what}: raised {type(e).__name__} ({e}), expected {kind.__name__}") from None
    raise _CheckFailedError(f"{what}: accepted, expected {kind.__name__}")


@dataclass(frozen=True, eq=False)
class _Case:
    make: Callable[[float], Environment]
    x0: np.ndarray
    u: np.ndarray
    dt: float
    region: tuple[np.ndarray, np.ndarray]
    policy: Callable[[np.ndarray], np.ndarray]
    t_max: float
    t_short: float
    noise: float
    boundary_tol: float


def _protocol(c: _Case) -> None:
    env = c.make(0.0)
    _require(isinstance(env, Environment), f"{type(env).__name__} lacks a method or property of the Environment protocol")
    _require(isinstance(env.state_dim, int) and env.state_dim == c.x0.size,
             f"state_dim is {env.state_dim!r}, the start point has {c.x0.size} coordinates")
    _require(isinstance(env.control_dim, int) and env.control_dim == c.u.size,
             f"control_dim is {env.control_dim!r}, the control has {c.u.size} entries")


def _shapes(c: _Case) -> None:
    env = c.make(0.0)
    n, m = env.state_dim, env.control_dim
    obs = env.reset(c.x0, seed=0)
    _require(isinstance(obs, Observation), f"reset returned {type(obs).__name__}, not an Observation")
    _require(obs.t == 0.0 and env.time == 0.0, f"time after reset is {obs.t!r} / {env.time!r}, not 0")
    _float_vector(obs.x, n, "reset: x")
    _float_vector(obs.xdot, n, "reset: xdot")
    _require(bool(np.allclose(env.state, c.x0, rtol=0, atol=1e-12)), "state after reset is not x0")
    for k in range(1, 4):
        res = env.step(c.u, c.dt)
        _require(isinstance(res, StepResult), f"step returned {type(res).__name__}, not a StepResult")
        _float_vector(res.x, n, f"step {k}: x")
        _float_vector(res.xdot, n, f"step {k}: xdot")
        _float_vector(res.u, m, f"step {k}: u")
        _require(math.isclose(res.t, k * c.dt, rel_tol=1e-12) and env.time == res.t,
                 f"step {k}: time {res.t!r}, expected {k * c.dt!r}")
        _require(bool(np.array_equal(env.state, res.x)), f"step {k}: state and the step's x differ")
        _require(bool(np.array_equal(res.u, c.u)), f"step {k}: the applied control is not the one given")
    _require(not np.allclose(env.state, c.x0), "three steps did not move the state")


def _trace(c: _Case, seed: int) -> tuple[Observation, list[StepResult], Rollout]:
    env = c.make(c.noise)
    obs = env.reset(c.x0, seed=seed)
    steps = [env.step(c.u, c.dt) for _ in range(3)]
    return obs, steps, env.run_feedback(c.policy, t_max=c.t_max, region=c.region)


def _same_seed(c: _Case) -> None:
    (o1, s1, r1), (o2, s2, r2) = _trace(c, 7), _trace(c, 7)
    _require(bool(np.array_equal(o1.xdot, o2.xdot)), "the same seed gave another first measurement")
    for k, (a, b) in enumerate(zip(s1, s2, strict=True)):
        _require(a.t == b.t and np.array_equal(a.x, b.x) and np.array_equal(a.xdot, b.xdot),
                 f"the same seed gave another step {k + 1}")
    for attr in ("t", "x", "u"):
        _require(bool(np.array_equal(getattr(r1, attr), getattr(r2, attr))), f"the same seed gave another rollout {attr}")
    _require((r1.exited, r1.reason) == (r2.exited, r2.reason), "the same seed ended the rollout differently")


def _other_seed(c: _Case) -> None:
    (o1, s1, _), (o2, s2, _) = _trace(c, 1), _trace(c, 2)
    _require(not np.array_equal(o1.xdot, o2.xdot) and not np.array_equal(s1[0].xdot, s2[0].xdot),
             f"seeds 1 and 2 gave the same noisy measurements (noise {c.noise})")


def _noise_free(c: _Case) -> None:
    e1, e2 = c.make(0.0), c.make(0.0)
    e1.reset(c.x0, seed=1)
    e2.reset(c.x0, seed=2)
    _require(bool(np.array_equal(e1.step(c.u, c.dt).xdot, e2.step(c.u, c.dt).xdot)),
             "without noise the measurement depends on the seed")


def _stops_on_boundary(c: _Case) -> None:
    env = c.make(0.0)
    env.reset(c.x0, seed=0)
    H, h = c.region
    roll = env.run_feedback(c.policy, t_max=c.t_max, region=c.region, record_dt=0.05)
    _require(isinstance(roll, Rollout), f"run_feedback returned {type(roll).__name__}, not a Rollout")
    _require(roll.exited and roll.reason == "exited",
             f"the policy did not leave the region within t_max = {c.t_max} (reason {roll.reason!r})")
    k = roll.t.size
    _require(roll.x.shape == (k, env.state_dim) and roll.u.shape == (k, env.control_dim) and k >= 2,
             f"rollout shapes t {roll.t.shape}, x {roll.x.shape}, u {roll.u.shape}")
    _require(bool(np.allclose(roll.x[0], c.x0, atol=1e-12)), "the rollout does not start at the state")
    _require(bool(np.all(np.diff(roll.t) > 0)) and roll.t[0] == 0.0, "rollout times do not increase from 0")
    dist = (roll.x @ H.T - h) / np.linalg.norm(H, axis=1)
    _require(abs(float(np.max(dist[-1]))) <= c.boundary_tol,
             f"the rollout ends {float(np.max(dist[-1])):.3g} from the boundary (tolerance {c.boundary_tol})")
    _require(bool(np.all(dist[:-1] <= c.boundary_tol)), "the rollout left the region before its last point")
    if roll.exit_row is not None:
        _require(abs(float(dist[-1, roll.exit_row])) <= c.boundary_tol, f"exit_row {roll.exit_row} is not the facet crossed")
    _require(0 < roll.duration < c.t_max, f"duration {roll.duration} outside (0, t_max)")
    _require(math.isclose(env.time, float(roll.t[-1]), rel_tol=1e-9, abs_tol=1e-12)
             and np.array_equal(env.state, roll.final_state), "the world's time or state is not the rollout's end")
    for x, u in zip(roll.x, roll.u, strict=True):
        _require(bool(np.allclose(u, c.policy(x), rtol=1e-12, atol=1e-12)), "a recorded control is not policy(x)")


def _stops_at_time(c: _Case) -> None:
    env = c.make(0.0)
    env.reset(c.x0, seed=0)
    roll = env.run_feedback(c.policy, t_max=c.t_short, region=c.region)
    _require(not roll.exited and roll.reason == "time" and roll.exit_row is None,
             f"within t_short = {c.t_short} the rollout ended by {roll.reason!r}, expected 'time'")
    _require(math.isclose(roll.duration, c.t_short, rel_tol=1e-12), f"duration {roll.duration}, expected {c.t_short}")


def _bad_inputs(c: _Case) -> None:
    env = c.make(0.0)
    n, m = env.state_dim, env.control_dim
    H, h = c.region
    _raises(DimensionError, lambda: env.reset(np.zeros(n + 1)), "reset with n + 1 coordinates")
    _raises(NonFiniteError, lambda: env.reset(np.full(n, np.nan)), "reset at NaN")
    env.reset(c.x0, seed=0)
    _raises(DimensionError, lambda: env.step(np.zeros(m + 1), c.dt), "step with m + 1 controls")
    _raises(NonFiniteError, lambda: env.step(np.full(m, np.inf), c.dt), "step with an infinite control")
    for dt in (0.0, -c.dt):
        _raises(DimensionError, lambda dt=dt: env.step(c.u, dt), f"step with dt = {dt}")
    _raises(NonFiniteError, lambda: env.step(c.u, float("nan")), "step with dt = NaN")
    _raises(DimensionError, lambda: env.run_feedback(lambda x: np.zeros(m + 1), t_max=c.t_max, region=c.region),
            "a policy returning m + 1 controls")
    _raises(NonFiniteError, lambda: env.run_feedback(lambda x: np.full(m, np.nan), t_max=c.t_max, region=c.region),
            "a policy returning NaN")
    _raises(DimensionError, lambda: env.run_feedback(c.policy, t_max=c.t_max, region=(H[:, :-1], h)),
            "a region with n - 1 columns")
    _raises(DimensionError, lambda: env.run_feedback(c.policy, t_max=c.t_max, region=(H, h[:-1])),
            "a region whose h is one row short")
    _raises(DimensionError, lambda: env.run_feedback(c.policy, t_max=-1.0, region=c.region), "t_max < 0")
    _raises(DimensionError, lambda: env.run_feedback(c.policy, t_max=c.t_max, region=c.region, record_dt=0.0),
            "record_dt = 0")
    _require(bool(np.allclose(env.state, c.x0, atol=1e-12)) and env.time == 0.0,
             "a refused call moved the world")


def _replays(c: _Case) -> None:
    env = c.make(c.noise)

    def run() -> np.ndarray:
        env.reset(c.x0, seed=3)
        xs = [env.step(c.u, c.dt).xdot for _ in range(2)]
        r = env.run_feedback(c.policy, t_max=c.t_max, region=c.region)
        return np.concatenate([*xs, r.x.ravel(), r.t])

    _require(bool(np.array_equal(run(), run())), "reset with the same seed does not replay on the same world")


#: The checks in the order they run: (name, function, applies when the world has noise only).
CHECKS: tuple[tuple[str, Callable[[_Case], None], bool], ...] = (
    ("implements the protocol", _protocol, False),
    ("reset and step: shapes, types and time", _shapes, False),
    ("same seed, same trajectory (bit for bit)", _same_seed, False),
    ("different seed, different noise", _other_seed, True),
    ("noise-free measurements do not depend on the seed", _noise_free, False),
    ("run_feedback stops on the region boundary", _stops_on_boundary, False),
    ("run_feedback stops at the time limit", _stops_at_time, False),
    ("bad inputs raise typed errors and leave the world as it was", _bad_inputs, False),
    ("reset with the same seed replays on one world", _replays, False),
)


def check_world(
    make: Callable[[float], Environment],
    *,
    x0: Sequence[float],
    u: Sequence[float],
    dt: float,
    region: tuple[np.ndarray, np.ndarray],
    policy: Callable[[np.ndarray], np.ndarray],
    t_max: float,
    t_short: float,
    noise: float = 1e-3,
    boundary_tol: float = 1e-7,
    only: Sequence[str] | None = None,
) -> WorldReport:
    """Run the conformance checks on a world; every check runs, a failure never stops the others.

    Parameters
    ----------
    make : callable
        ``make(noise)`` builds a fresh world whose velocity measurements carry noise of that
        standard deviation (``make(0.0)``: noise-free).
    x0 : sequence of float
        A start point strictly inside ``region``.
    u : sequence of float
        A control that moves the state within three steps of ``dt``.
    dt : float
        The step length of the step checks.
    region : (H, h)
        A polytope ``H x <= h`` around ``x0`` (:func:`box_region` for a box).
    policy : callable
        ``u = policy(x)``; it must leave ``region`` within ``t_max`` but not within ``t_short``.
    t_max, t_short : float
        The long and the short time limit of the rollout checks.
    noise : float
        The noise of the determinism checks (0 skips the different-seed check).
    boundary_tol : float
        How far from the region's boundary a rollout may end (the world's event tolerance).
    only : sequence of str, optional
        Run only the checks of these names (:data:`CHECKS`).

    Returns
    -------
    WorldReport
        One :class:`WorldCheck` per check; ``report.ok`` when none failed.
    """
    names = {name for name, _f, _n in CHECKS}
    if only is not None and not set(only) <= names:
        raise DimensionError(f"check_world: unknown checks {sorted(set(only) - names)}; known: {sorted(names)}")
    H, h = (np.asarray(a, dtype=float) for a in region)
    case = _Case(make, np.asarray(x0, dtype=float).reshape(-1), np.asarray(u, dtype=float).reshape(-1), float(dt),
                 (H, h), policy, float(t_max), float(t_short), float(noise), float(boundary_tol))
    out = []
    for name, check, needs_noise in CHECKS:
        if only is not None and name not in only:
            continue
        if needs_noise and case.noise == 0:
            out.append(WorldCheck(name, None, "noise = 0: nothing to compare"))
            continue
        try:
            check(case)
        except _CheckFailedError as e:
            out.append(WorldCheck(name, False, str(e)))
        except Exception as e:  # noqa: BLE001 - a world that crashes a check fails it, with the error named
            out.append(WorldCheck(name, False, f"raised {type(e).__name__}: {e}"))
        else:
            out.append(WorldCheck(name, True))
    return WorldReport(tuple(out))
