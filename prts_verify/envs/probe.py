"""Probing a world without analytic ``f, g``: local affine fits and Lipschitz estimates.

Works for any world with ``reset(x0)`` and ``step(u, dt)`` (the terrain world, a user's MJCF
model); no mujoco here. The same functions serve ``prts-verify lipschitz --env mujoco`` and
the mission's world construction (:func:`prts_verify.planning.worlds.make_world`), so the
constants a mission assumes are exactly the ones the command reports.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from prts_verify.dynamics.sysid import fit_affine
from prts_verify.errors import DimensionError, IdentificationError, NonFiniteError
from prts_verify.numeric import readonly

__all__ = [
    "Authority",
    "FiniteDifferenceModel",
    "LocalFit",
    "LipschitzEstimate",
    "control_authority",
    "estimate_lipschitz",
    "finite_difference_model",
    "identify_local",
]


#: Finite differences divide by the measured end-point spread, floored at this fraction of
#: ``delta_x`` so a world that barely moves (stuck against a wall) gives no division by ~0.
_MIN_SPREAD = 1e-3


def _vector(value: object, n: int, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64).reshape(-1)
    if arr.shape != (n,):
        raise DimensionError(f"{name}: expected shape ({n},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise NonFiniteError(f"{name}: expected finite entries, got {arr.tolist()}")
    return arr


@dataclass(frozen=True, eq=False)
class LocalFit:
    """A local affine model ``xdot ~ A (x - x0) + B u + c0`` identified about ``x0``.

    ``residual_rms`` is the RMS of the regression residual, ``condition`` the condition
    number of the (column-scaled) regressor, ``samples`` the sample count; ``X``, ``U``,
    ``Xdot`` the samples (states, commands, measured velocities).
    """

    x0: np.ndarray
    A: np.ndarray
    B: np.ndarray
    c0: np.ndarray
    residual_rms: float
    condition: float
    samples: int
    # the samples themselves (states, commands, measured velocities): what a stated velocity
    # error is checked against (prts_verify.dynamics.data_bounds.velocity_error_lower_bound)
    X: np.ndarray | None = None
    U: np.ndarray | None = None
    Xdot: np.ndarray | None = None

    @property
    def c(self) -> np.ndarray:
        """Offset of the global form ``xdot = A x + B u + c``."""
        return self.c0 - self.A @ self.x0


def identify_local(
    world: Any,
    x0: object,
    *,
    samples: int = 30,
    radius: float | np.ndarray = 0.25,
    u_nominal: object | None = None,
    u_spread: float = 1.0,
    duration: float | None = None,
    seed: int = 0,
    clip: tuple[np.ndarray, np.ndarray] | None = None,
) -> LocalFit:
    """Identify a local affine model about ``x0`` by least squares (paper Alg. 2, local form).

    .. math::  \\dot x_s \\approx A (x_s - x_0) + B u_s + c_0,\\qquad s = 1..N

    Each sample holds a random command ``u_s = u_nominal + U(-u_spread, u_spread)^m`` for
    ``duration`` (default ``world.settling_time``, so the actuators have settled) and records
    the final ``(x_s, xdot_s)``. To keep ``x_s`` near ``x0`` despite the motion, a pre-roll
    measures the displacement ``D`` from a target point ``p_s`` (uniform in the box of
    half-width ``radius`` about ``x0``) and the sample restarts at ``p_s - D`` (clipped to
    ``clip``) -- the physics is deterministic, so the end point lands close to ``p_s``.
    The fit is :func:`prts_verify.dynamics.sysid.fit_affine` (Algorithm 2 in local coordinates,
    column-scaled, by SVD) with centre ``x0``, so the probe and the planner's identification
    share one least-squares path.

    Parameters
    ----------
    samples : int
        Number of samples ``N`` (>= n + m + 2).
    seed : int
        Seeds the sample points and commands.

    Raises
    ------
    IdentificationError
        Rank-deficient data (e.g. ``u_spread = 0``).
    """
    n, m = int(world.state_dim), int(world.control_dim)
    x0 = _vector(x0, n, "identify_local: x0")
    u_nom = np.zeros(m) if u_nominal is None else _vector(u_nominal, m, "identify_local: u_nominal")
    if int(samples) != samples or samples < n + m + 2:
        raise DimensionError(
            f"identify_local: need an integer samples >= {n + m + 2} ({n + m + 1} unknowns per row), got {samples!r}"
        )
    rad = np.broadcast_to(np.asarray(radius, dtype=np.float64), (n,))
    if not (np.all(np.isfinite(rad)) and np.all(rad > 0)):
        raise DimensionError(f"identify_local: radius must be positive and finite, got {radius!r}")
    u_spread = float(u_spread)
    if not math.isfinite(u_spread) or u_spread < 0:
        raise DimensionError(f"identify_local: u_spread must be finite and >= 0, got {u_spread!r}")
    dtp = float(world.dt_physics)
    dur = float(world.settling_time) if duration is None else float(duration)
    dur = dtp * max(1, round(dur / dtp))
    rng = np.random.default_rng(seed)
    X, Us, Y = [], [], []
    for _ in range(int(samples)):
        p = x0 + rng.uniform(-rad, rad)
        u = u_nom + rng.uniform(-u_spread, u_spread, size=m)
        world.reset(p)
        disp = world.step(u, dur).x - p
        start = p - disp
        if clip is not None:
            start = np.clip(start, clip[0], clip[1])
        world.reset(start)
        r = world.step(u, dur)
        X.append(r.x)
        Us.append(u)
        Y.append(r.xdot)
    try:
        model, diag = fit_affine(np.array(X), np.array(Us), np.array(Y), x0)
    except IdentificationError as e:
        # fit_affine knows the regressor, not how the samples were drawn: say which knob helps
        raise IdentificationError(
            f"identify_local: regressor [x - x0, u, 1] is rank deficient at x0={x0.tolist()}; "
            f"increase radius or u_spread ({e})"
        ) from e
    A = np.asarray(model.A)
    return LocalFit(
        x0=readonly(x0.copy()),
        A=readonly(A.copy()),
        B=readonly(np.asarray(model.B).copy()),
        c0=readonly(np.asarray(model.c) + A @ x0),
        residual_rms=float(diag["residual_norm"] / math.sqrt(int(samples) * n)),
        condition=float(diag["condition_number"]),
        samples=int(samples),
        X=readonly(np.array(X)),
        U=readonly(np.array(Us)),
        Xdot=readonly(np.array(Y)),
    )


@dataclass(frozen=True, eq=False)
class LipschitzEstimate:
    """Empirical Lipschitz constants of ``grad f`` and ``g`` from local fits on a grid.

    ``L_df = max ||A_i - A_j||_2 / ||x_i - x_j||`` and ``L_g`` likewise with ``B``, over
    grid neighbours. These are *estimates* (lower bounds on the true constants, plus
    identification noise), not bounds: use :meth:`with_safety` before feeding them to a
    sound computation. ``samples`` counts the world runs behind the estimate (two per local
    sample: the pre-roll and the measurement).
    """

    L_df: float
    L_g: float
    points: np.ndarray
    fits: tuple[LocalFit, ...]
    max_residual: float

    @property
    def samples(self) -> int:
        """Local samples over all probe points (each one a pre-roll plus a measured run)."""
        return int(sum(f.samples for f in self.fits))

    def with_safety(self, factor: float = 2.0) -> tuple[float, float]:
        """Return ``(factor * L_df, factor * L_g)``.

        The grid samples pairs at one spacing; curvature between grid points and friction
        seams inside a spacing are missed, hence a factor >= 1 (2 by default, a common
        engineering margin; it is a judgement, not a guarantee).
        """
        f = float(factor)
        if not math.isfinite(f) or f < 1:
            raise DimensionError(f"LipschitzEstimate.with_safety: factor must be finite and >= 1, got {f!r}")
        return f * self.L_df, f * self.L_g


def estimate_lipschitz(
    world: Any,
    lower: object,
    upper: object,
    *,
    grid: tuple[int, ...] = (5, 5),
    seed: int = 0,
    samples: int = 30,
    radius: float | None = None,
    u_nominal: object | None = None,
    u_spread: float = 1.0,
    duration: float | None = None,
) -> LipschitzEstimate:
    """Estimate ``L_df`` and ``L_g`` by probing: local fits on a grid, differences of neighbours.

    .. math::  \\hat L_{df} = \\max_{i \\sim j} \\frac{\\|A_i - A_j\\|}{\\|x_i - x_j\\|},\\qquad
               \\hat L_g = \\max_{i \\sim j} \\frac{\\|B_i - B_j\\|}{\\|x_i - x_j\\|}

    Parameters
    ----------
    world : a world with ``reset``, ``step``, ``state_dim``, ``control_dim``, ``dt_physics``,
        ``settling_time``
    lower, upper : (n,) array_like
        Box to probe; the grid points are the centres of a ``grid`` partition of it.
    grid : tuple of int
        Points per axis (>= 2 on some axis).
    seed : int
        Seeds every local fit (fit ``k`` uses ``seed + k``).
    samples, radius, u_nominal, u_spread, duration
        Passed to :func:`identify_local` (``radius`` default: a quarter of a grid spacing).
        Choose ``u_spread`` large enough to overcome static friction.

    Notes
    -----
    Paper: Assumption (Lip ass), Appendix A. Feeds ``prts-verify lipschitz --env mujoco``.
    """
    n = int(world.state_dim)
    lo = _vector(lower, n, "estimate_lipschitz: lower")
    hi = _vector(upper, n, "estimate_lipschitz: upper")
    if not np.all(hi > lo):
        raise DimensionError(f"estimate_lipschitz: expected lower < upper, got {lo.tolist()}, {hi.tolist()}")
    g = tuple(int(k) for k in grid)
    if len(g) != n or min(g) < 1 or max(g) < 2:
        raise DimensionError(f"estimate_lipschitz: grid must be {n} positive counts, one >= 2, got {grid!r}")
    step = (hi - lo) / np.array(g)
    rad = 0.25 * step if radius is None else radius
    axes = [lo[k] + (np.arange(g[k]) + 0.5) * step[k] for k in range(n)]
    fits: dict[tuple[int, ...], LocalFit] = {}
    for k, idx in enumerate(np.ndindex(*g)):
        x0 = np.array([axes[d][idx[d]] for d in range(n)])
        fits[idx] = identify_local(
            world, x0, samples=samples, radius=rad, u_nominal=u_nominal, u_spread=u_spread,
            duration=duration, seed=seed + k, clip=(lo, hi),
        )
    L_df = 0.0
    L_g = 0.0
    for idx, fa in fits.items():
        for d in range(n):
            nb = tuple(i + (1 if j == d else 0) for j, i in enumerate(idx))
            fb = fits.get(nb)
            if fb is None:
                continue
            dist = float(np.linalg.norm(fa.x0 - fb.x0))
            L_df = max(L_df, float(np.linalg.norm(fa.A - fb.A, 2)) / dist)
            L_g = max(L_g, float(np.linalg.norm(fa.B - fb.B, 2)) / dist)
    ordered = tuple(fits[k] for k in sorted(fits))
    return LipschitzEstimate(
        L_df=L_df,
        L_g=L_g,
        points=readonly(np.array([f.x0 for f in ordered])),
        fits=ordered,
        max_residual=max(f.residual_rms for f in ordered),
    )


@dataclass(frozen=True, eq=False)
class Authority:
    """Steady velocities a world reaches from rest under each corner command, at each point.

    ``velocity[i, j]`` is the mean velocity at ``points[i]`` over the last ``average``
    seconds of holding ``commands[j]`` for ``hold`` seconds. :meth:`best` gives, per point
    and direction ``n``, the largest ``n^T xdot`` any corner command achieves; over a box
    ``P_u`` the reachable velocity set of an affine ``xdot = a + B u`` is the hull of the
    corners, so a negative best means no admissible command moves the state along ``n``
    there (up to the affine approximation of the world at that point).
    """

    points: np.ndarray
    commands: np.ndarray
    velocity: np.ndarray
    hold: float

    def best(self, n: object) -> np.ndarray:
        """The largest speed reachable in each direction (the control-authority figure's value).

        Parameters
        ----------
        n : (n,) array_like
            The direction.
        """
        nv = np.asarray(n, dtype=np.float64).reshape(-1)
        return np.max(self.velocity @ nv, axis=1)


def control_authority(world: Any, points: object, commands: object, *, hold: float = 1.0, average: float = 0.2) -> Authority:
    """Measure :class:`Authority`: reset at every point, hold every command, record the velocity.

    Parameters
    ----------
    world : world
        Any world with ``reset`` and ``step``.
    points : (k, n) array_like
        Where to measure.
    commands : (c, m) array_like
        The commands to hold (e.g. the corners of ``P_u``).
    hold : float
        Seconds each command is held.
    average : float
        Seconds at the end of the hold over which the velocity is averaged.
    """
    P = np.atleast_2d(np.asarray(points, dtype=np.float64))
    U = np.atleast_2d(np.asarray(commands, dtype=np.float64))
    dtp = float(world.control_dt) if hasattr(world, "control_dt") else float(world.dt_physics)
    k_avg = max(1, round(average / dtp))
    pre = max(dtp, round((hold - average) / dtp) * dtp)
    V = np.empty((P.shape[0], U.shape[0], P.shape[1]))
    for i, p in enumerate(P):
        for j, u in enumerate(U):
            world.reset(p)
            world.step(u, pre)
            V[i, j] = np.mean([world.step(u, dtp).xdot for _ in range(k_avg)], axis=0)
    return Authority(points=readonly(P), commands=readonly(U), velocity=readonly(V), hold=float(hold))


@dataclass(frozen=True, eq=False)
class FiniteDifferenceModel:
    """``A, B, c`` of a world at ``x0`` by central differences of steady velocities.

    Each velocity is the end velocity of a short run (the world's settling time) whose start is
    placed by a pre-roll so that it ends at the evaluation point (as in :func:`identify_local`).
    ``runs`` counts the world runs behind the model.
    """

    x0: np.ndarray
    u0: np.ndarray
    A: np.ndarray
    B: np.ndarray
    c: np.ndarray
    runs: int

    def velocity(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The finite-difference model's velocity at ``x`` under ``u``."""
        return self.A @ np.asarray(x) + self.B @ np.asarray(u) + self.c


def _placed_velocity(world: Any, p: np.ndarray, u: np.ndarray, dur: float) -> tuple[np.ndarray, np.ndarray]:
    world.reset(p)
    disp = world.step(u, dur).x - p
    world.reset(p - disp)
    r = world.step(u, dur)
    return r.x, r.xdot


def finite_difference_model(
    world: Any, x0: object, u0: object, *, delta_x: float = 0.1, delta_u: float = 0.5, duration: float | None = None
) -> FiniteDifferenceModel:
    """Central-difference model of ``world`` about ``(x0, u0)`` from ``2 (n + m) + 1`` placed runs.

    .. math::  A_{:,k} \\approx \\frac{\\dot x(x_0 + \\delta e_k, u_0) - \\dot x(x_0 - \\delta e_k, u_0)}
               {(x_0 + \\delta e_k)_k^{end} - (x_0 - \\delta e_k)_k^{end}}

    (the denominators use the measured end points), ``B`` likewise in ``u``, and ``c`` so that
    the model reproduces the velocity at ``(x0, u0)``. The reference against which
    identification errors are reported (``prts-verify mission --env mujoco``).

    Parameters
    ----------
    delta_x, delta_u : float
        Half-widths of the state and input differences.
    duration : float, optional
        Length of each run (default ``world.settling_time``).
    """
    n, m = int(world.state_dim), int(world.control_dim)
    x0 = _vector(x0, n, "finite_difference_model: x0")
    u0 = _vector(u0, m, "finite_difference_model: u0")
    dtp = float(world.dt_physics)
    dur = float(world.settling_time) if duration is None else float(duration)
    dur = dtp * max(1, round(dur / dtp))
    xe, v0 = _placed_velocity(world, x0, u0, dur)
    A = np.empty((n, n))
    for k in range(n):
        e = np.zeros(n)
        e[k] = delta_x
        xp, vp = _placed_velocity(world, x0 + e, u0, dur)
        xm, vm = _placed_velocity(world, x0 - e, u0, dur)
        A[:, k] = (vp - vm) / max(xp[k] - xm[k], _MIN_SPREAD * delta_x)
    B = np.empty((n, m))
    for k in range(m):
        e = np.zeros(m)
        e[k] = delta_u
        _, vp = _placed_velocity(world, x0, u0 + e, dur)
        _, vm = _placed_velocity(world, x0, u0 - e, dur)
        B[:, k] = (vp - vm) / (2 * delta_u)
    c = v0 - A @ xe - B @ u0
    return FiniteDifferenceModel(readonly(x0), readonly(u0), readonly(A), readonly(B), readonly(c), 2 * (2 * (n + m) + 1))
