"""A world that integrates the true dynamics :math:`\\dot x = f(x) + g(x) u` with scipy.

Paper: eq. (dynamical system). The planner sees the world only through the
:class:`~prts_verify.envs.base.Environment` protocol (state, velocity, time); ``f`` and ``g``
stay inside. Integration is :func:`scipy.integrate.solve_ivp` (DOP853 by default) at the tight
tolerances :data:`~prts_verify.numeric.SIM_RTOL`, :data:`~prts_verify.numeric.SIM_ATOL`; a
closed-loop run stops at the first crossing of a facet of the region (event detection, one
event per row of ``H x <= h``) or of the domain box.

Determinism: the integration itself is deterministic; the only randomness is the optional
Gaussian measurement noise on ``xdot``, drawn from a ``numpy.random.Generator`` seeded by
:meth:`ODEWorld.reset`. The same seed and the same calls give bitwise identical results.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp

from prts_verify.envs.base import (
    BoxWorld,
    Observation,
    Policy,
    Rollout,
    RolloutReason,
    StatedVelocityBound,
    StepResult,
    positive_number,
)
from prts_verify.errors import DimensionError, NonFiniteError, ResetNeededError, SimulationDivergedError
from prts_verify.numeric import SIM_ATOL, SIM_EVENT_TOL, SIM_RTOL

__all__ = ["DEFAULT_MAX_SPEED", "ODEWorld", "active_rows", "exit_row"]

#: Default speed (max-norm of ``xdot``) above which the simulation counts as diverged.
DEFAULT_MAX_SPEED: float = 1e8

# Dormand-Prince 5(4) (the tableau of scipy's RK45): stages, 5th-order weights, error weights.
_DP_A = (
    (),
    (1 / 5,),
    (3 / 40, 9 / 40),
    (44 / 45, -56 / 15, 32 / 9),
    (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729),
    (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656),
)
_DP_B = (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84)
_DP_E = (-71 / 57600, 0.0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40)
_METHODS = ("DOP853", "RK45", "Radau", "BDF", "LSODA")


def _vector(value: object, length: int, name: str) -> np.ndarray:
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise DimensionError(f"{name}: expected a numeric vector of length {length}, got {value!r}") from e
    if arr.shape != (length,):
        raise DimensionError(f"{name}: expected shape ({length},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise NonFiniteError(f"{name}: expected finite entries, got {arr}")
    return arr


def _region(region: object, n: int) -> tuple[np.ndarray, np.ndarray]:
    try:
        H, h = region  # type: ignore[misc]
    except (TypeError, ValueError) as e:
        raise DimensionError(f"region: expected a pair (H, h) with H x <= h, got {region!r}") from e
    H = np.array(H, dtype=np.float64)
    h = np.array(h, dtype=np.float64)
    if H.ndim != 2 or H.shape[1] != n or H.shape[0] == 0:
        raise DimensionError(f"region: H must have shape (K, {n}) with K >= 1, got {H.shape}")
    if h.shape != (H.shape[0],):
        raise DimensionError(f"region: h must have shape ({H.shape[0]},), got {h.shape}")
    if not (np.all(np.isfinite(H)) and np.all(np.isfinite(h))):
        raise NonFiniteError("region: H and h must be finite")
    if np.any(np.linalg.norm(H, axis=1) == 0):
        raise DimensionError("region: H has a zero row (no facet normal)")
    return H, h


def active_rows(
    H: np.ndarray, h: np.ndarray, x: np.ndarray, *, tol: float = SIM_EVENT_TOL
) -> tuple[int, ...]:
    """Rows ``i`` of ``H x <= h`` with :math:`(n_i^T x - h_i)/\\|n_i\\| \\ge -tol` (on or past facet i).

    Parameters
    ----------
    H, h : array_like
        The region ``H x <= h`` (rows are the facets' outward normals :math:`n_i`).
    x : array_like
        A state, typically the final state of a :class:`~prts_verify.envs.base.Rollout`.
    tol : float
        Distance tolerance, relative to the row norm.
    """
    H, h = _region((H, h), np.shape(H)[1] if np.ndim(H) == 2 else -1)
    xa = _vector(x, H.shape[1], "x")
    dist = (H @ xa - h) / np.linalg.norm(H, axis=1)
    return tuple(int(i) for i in np.flatnonzero(dist >= -tol))


def exit_row(H: np.ndarray, h: np.ndarray, x: np.ndarray, *, tol: float = SIM_EVENT_TOL) -> int | None:
    """The facet (row of ``H x <= h``) through which the state ``x`` has left, or None.

    The row of largest signed distance :math:`(n_i^T x - h_i)/\\|n_i\\|`, if that distance is
    at least ``-tol`` (``x`` on or past the facet); ``None`` when ``x`` is strictly inside.
    At a corner several rows qualify; the first of the largest is returned and
    :func:`active_rows` lists them all.
    """
    H, h = _region((H, h), np.shape(H)[1] if np.ndim(H) == 2 else -1)
    xa = _vector(x, H.shape[1], "x")
    dist = (H @ xa - h) / np.linalg.norm(H, axis=1)
    i = int(np.argmax(dist))
    return i if dist[i] >= -tol else None


class ODEWorld(BoxWorld, StatedVelocityBound):
    """The true control-affine system integrated by scipy, behind the Environment protocol.

    .. math:: \\dot x = f(x) + g(x) u

    Parameters
    ----------
    system : object
        Duck-typed: integer attributes ``n``, ``m`` and vectorized ``f(x) -> (..., n)``,
        ``g(x) -> (..., n, m)`` (e.g. :class:`prts_verify.dynamics.system.ControlAffineSystem`).
    domain : (lower, upper)
        The state box; :meth:`run_feedback` stops with reason ``"left_domain"`` on leaving it.
    rtol, atol : float
        Integrator tolerances.
    noise : float
        Standard deviation of the Gaussian measurement noise added to every reported
        ``xdot`` (the state is exact; only the velocity measurement is noisy).
    max_speed : float
        A velocity (max-norm) above this counts as divergence.
    method : str
        A :func:`scipy.integrate.solve_ivp` method; an explicit high-order one by default.

    Raises
    ------
    DimensionError, NonFiniteError
        Bad system shapes, a bad domain or bad options.

    Notes
    -----
    A run's exit state comes from the integrator's dense output at the located event time,
    so it lies on the crossed facet to about the integrator tolerance (see
    :data:`~prts_verify.numeric.SIM_EVENT_TOL`) -- possibly a hair inside or outside.
    """

    def __init__(
        self,
        system: Any,
        *,
        domain: tuple[Any, Any],
        rtol: float = SIM_RTOL,
        atol: float = SIM_ATOL,
        noise: float = 0.0,
        max_speed: float = DEFAULT_MAX_SPEED,
        method: str = "DOP853",
    ) -> None:
        n, m = getattr(system, "n", None), getattr(system, "m", None)
        if not (isinstance(n, int) and isinstance(m, int) and n > 0 and m > 0):
            raise DimensionError(f"system: expected positive integer attributes n, m; got n={n!r}, m={m!r}")
        if not (callable(getattr(system, "f", None)) and callable(getattr(system, "g", None))):
            raise DimensionError("system: expected callables f(x) and g(x)")
        self._system = system
        self._n, self._m = n, m
        try:
            lower, upper = domain
        except (TypeError, ValueError) as e:
            raise DimensionError(f"domain: expected (lower, upper), got {domain!r}") from e
        self._lower = _vector(lower, n, "domain lower")
        self._upper = _vector(upper, n, "domain upper")
        if not np.all(self._lower < self._upper):
            raise DimensionError(f"domain: expected lower < upper, got {self._lower} and {self._upper}")
        self._rtol = positive_number(rtol, "rtol")
        self._atol = positive_number(atol, "atol")
        noise_f = float(noise)
        if not math.isfinite(noise_f) or noise_f < 0:
            raise DimensionError(f"noise: expected a finite standard deviation >= 0, got {noise!r}")
        self._noise = noise_f
        self._max_speed = positive_number(max_speed, "max_speed", allow_inf=True)
        if method not in _METHODS:
            raise DimensionError(f"method: expected one of {_METHODS}, got {method!r}")
        self._method = method
        # Probe the system once at the domain centre so shape errors surface here, not mid-run.
        centre = (self._lower + self._upper) / 2
        fx, gx = np.asarray(system.f(centre)), np.asarray(system.g(centre))
        if fx.shape != (n,) or gx.shape != (n, m):
            raise DimensionError(
                f"system: f(x) must have shape ({n},) and g(x) ({n}, {m}) at a state x of shape ({n},); "
                f"got {fx.shape} and {gx.shape}"
            )
        self._x = centre
        self._t = 0.0
        self._rng = np.random.default_rng(0)
        self._ready = False

    # ------------------------------------------------------------------ protocol
    @property
    def time(self) -> float:
        """Simulated time since the last ``reset``."""
        return self._t

    @property
    def state(self) -> np.ndarray:
        """The current state (a copy)."""
        out = self._x.copy()
        out.setflags(write=False)
        return out

    def reset(self, x0: np.ndarray, *, seed: int | None = None) -> Observation:
        """Place the system at ``x0`` at time 0 and reseed the measurement noise.

        ``xdot`` of the observation is the velocity under ``u = 0`` (plus noise).

        Parameters
        ----------
        seed : int, optional
            Seed of the measurement noise (``None``: fresh entropy).

        Raises
        ------
        DimensionError, NonFiniteError
            ``x0`` of the wrong length or with non-finite entries.
        """
        x = _vector(x0, self._n, "x0")
        self._rng = np.random.default_rng(seed)
        self._x = x
        self._t = 0.0
        self._ready = True
        xdot = self._measure(self._velocity(x, np.zeros(self._m)))
        return Observation(t=0.0, x=self._frozen(x), xdot=xdot)

    def step(self, u: np.ndarray, dt: float) -> StepResult:
        """Apply the constant control ``u`` for ``dt`` seconds.

        Returns
        -------
        StepResult
            State and measured velocity (under ``u``) at the end of the step.

        Raises
        ------
        DimensionError, NonFiniteError
            ``u`` of the wrong length or non-finite, ``dt`` not a positive finite number.
        ResetNeededError
            :meth:`reset` not called yet.
        SimulationDivergedError
            Non-finite or exploding state or velocity, or an integrator failure.
        """
        self._require_reset()
        ua = _vector(u, self._m, "u")
        dt_f = positive_number(dt, "dt")
        done = self._dopri_step(ua, dt_f)
        if done is None:
            sol = self._solve(lambda _t, x: self._velocity(x, ua), dt_f, events=None, t_eval=None)
            x = self._checked_state(sol.y[:, -1])
            xdot = self._velocity(x, ua)
        else:
            x, xdot = done
        self._x = x
        self._t += dt_f
        return StepResult(t=self._t, x=self._frozen(x), xdot=self._measure(xdot), u=self._frozen(ua))

    def _dopri_step(self, u: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray] | None:
        """``(x, xdot)`` after ``dt`` under constant ``u`` by one Dormand-Prince 5(4) step, or ``None``.

        Algorithm 2 takes hundreds of steps of a millisecond: ``solve_ivp``'s set-up and its
        initial step selection cost more than the integration (measured: 21 right-hand sides
        and ~3.6 ms per step). One embedded 5(4) step whose error estimate meets the world's
        ``rtol``/``atol`` (the same acceptance test as ``solve_ivp``'s) is as accurate for
        such steps; ``None`` (the error test failed) sends the step to ``solve_ivp``.
        """
        x0 = self._x
        fast = getattr(self._system, "velocity_point", None)
        if fast is None:
            return None
        k1 = self._velocity(x0, u)  # checked; the inner stages are checked through x1 and k7
        with np.errstate(over="ignore", invalid="ignore"):
            try:
                return self._dopri_rest(fast, x0, u, dt, k1)
            except (NonFiniteError, OverflowError, FloatingPointError):
                return None

    def _dopri_rest(self, f: Any, x0: np.ndarray, u: np.ndarray, dt: float, k1: np.ndarray) -> Any:
        k2 = f(x0 + dt * (_DP_A[1][0] * k1), u)
        k3 = f(x0 + dt * (_DP_A[2][0] * k1 + _DP_A[2][1] * k2), u)
        k4 = f(x0 + dt * (_DP_A[3][0] * k1 + _DP_A[3][1] * k2 + _DP_A[3][2] * k3), u)
        k5 = f(x0 + dt * (_DP_A[4][0] * k1 + _DP_A[4][1] * k2 + _DP_A[4][2] * k3 + _DP_A[4][3] * k4), u)
        k6 = f(x0 + dt * (_DP_A[5][0] * k1 + _DP_A[5][1] * k2 + _DP_A[5][2] * k3 + _DP_A[5][3] * k4
                          + _DP_A[5][4] * k5), u)
        b = _DP_B
        x1 = x0 + dt * (b[0] * k1 + b[2] * k3 + b[3] * k4 + b[4] * k5 + b[5] * k6)
        if not np.all(np.isfinite(x1)):
            return None
        k7 = self._velocity(x1, u)
        e = _DP_E
        err = dt * (e[0] * k1 + e[2] * k3 + e[3] * k4 + e[4] * k5 + e[5] * k6 + e[6] * k7)
        scale = self._atol + self._rtol * np.maximum(np.abs(x0), np.abs(x1))
        if float(np.sqrt(np.mean((err / scale) ** 2))) > 1.0:
            return None
        return x1, k7

    def run_feedback(
        self,
        policy: Policy,
        *,
        t_max: float,
        region: tuple[np.ndarray, np.ndarray],
        record_dt: float = 0.05,
    ) -> Rollout:
        """Run ``u = policy(x)`` until the state leaves ``region`` or the domain, or ``t_max`` passes.

        Parameters
        ----------
        policy : callable
            ``x (n,) -> u (m,)``, evaluated wherever the integrator needs the velocity.
        t_max : float
            Time limit (seconds).
        region : (H, h)
            The region ``H x <= h`` (a cell); one terminal event per row, triggered when
            :math:`n_i^T x - h_i` crosses zero upwards.
        record_dt : float
            Sampling period of the recorded trajectory; also the integrator's largest step, so
            that an exit and re-entry within one step cannot go unnoticed at that scale.

        Returns
        -------
        Rollout
            Samples every ``record_dt`` from the start, plus the end point (the exit state on
            the boundary, or the state at ``t_max``). ``reason`` is ``"exited"`` (left the
            region), ``"left_domain"`` (left the domain box; ``exited`` tells whether it left
            the region at the same time) or ``"time"``. A start already outside the region
            by more than :data:`~prts_verify.numeric.SIM_EVENT_TOL` ends at once with
            ``"exited"`` (outside the domain: ``"left_domain"``). The world's state and time
            advance to the end point. ``exit_row`` is the region row whose event stopped the
            run (at a corner: the first located), else the row of largest signed distance.

        Raises
        ------
        DimensionError, NonFiniteError
            Bad region, times, or a policy value of the wrong shape or non-finite.
        SimulationDivergedError
            Non-finite or exploding state or velocity, or an integrator failure.
        """
        self._require_reset()
        if not callable(policy):
            raise DimensionError(f"policy: expected a callable x -> u, got {policy!r}")
        H, h = _region(region, self._n)
        t_max_f = positive_number(t_max, "t_max")
        rec = positive_number(record_dt, "record_dt")
        x0 = self._x.copy()
        t0 = self._t

        def control(x: np.ndarray) -> np.ndarray:
            try:
                u = np.asarray(policy(x), dtype=np.float64)
            except (TypeError, ValueError) as e:
                raise DimensionError(f"policy: returned a non-numeric value at x = {x} ({e})") from e
            if u.shape != (self._m,):
                raise DimensionError(
                    f"policy: expected a control of shape ({self._m},), got {u.shape} at x = {x}"
                )
            if not np.isfinite(u).all():  # the method, not np.all: this runs at every RHS evaluation
                raise NonFiniteError(f"policy: returned non-finite control {u} at x = {x}")
            return u

        # Event functions: region rows, then the domain box (upper faces, lower faces). A start
        # on a facet up to the tolerance is shifted onto it, so a run starting a hair outside
        # its entry facet still sees that facet's crossing.
        G = np.vstack([H, np.eye(self._n), -np.eye(self._n)])
        b = np.concatenate([h, self._upper, -self._lower])
        norms = np.linalg.norm(G, axis=1)
        dist0 = (G @ x0 - b) / norms
        n_region = H.shape[0]
        if np.any(dist0 > SIM_EVENT_TOL):
            exited, reason, row = self._classify_end(dist0, n_region, None)
            u0 = control(x0)
            return Rollout(
                t=self._frozen(np.array([t0])),
                x=self._frozen(x0[None, :]),
                u=self._frozen(u0[None, :]),
                exited=exited,
                reason=RolloutReason(reason),
                exit_row=row,
            )
        b_eff = b + np.maximum(dist0, 0.0) * norms
        events = [self._event(G[i], b_eff[i]) for i in range(G.shape[0])]
        t_eval = np.arange(int(t_max_f // rec) + 1) * rec
        t_eval = t_eval[t_eval <= t_max_f]  # the end point t_max is appended below if missing
        sol = self._solve(
            lambda _t, x: self._velocity(x, control(x)), t_max_f, events=events, t_eval=t_eval, max_step=rec
        )
        ts = list(sol.t)
        xs = [sol.y[:, j] for j in range(sol.y.shape[1])]
        fired = [i for i, te in enumerate(sol.t_events) if len(te)]
        if sol.status == 1:  # a terminal event: append the located crossing
            t_hit = min(float(sol.t_events[i][0]) for i in fired)
            i_hit = next(i for i in fired if float(sol.t_events[i][0]) == t_hit)
            x_hit = np.asarray(sol.y_events[i_hit][0])
            if not ts or t_hit > ts[-1]:
                ts.append(t_hit)
                xs.append(x_hit)
            exited, reason, row = self._classify_end((G @ x_hit - b) / norms, n_region, i_hit)
        else:
            if not ts or ts[-1] < t_max_f:
                ts.append(t_max_f)
                xs.append(sol.sol(t_max_f) if sol.sol is not None else sol.y[:, -1])
            exited, reason, row = False, "time", None
        X = np.array([self._checked_state(x) for x in xs])
        U = np.array([control(x) for x in X])
        T = t0 + np.array(ts)
        self._x = X[-1].copy()
        self._t = float(T[-1])
        return Rollout(
            t=self._frozen(T),
            x=self._frozen(X),
            u=self._frozen(U),
            exited=exited,
            reason=RolloutReason(reason),
            exit_row=row,
        )

    def __repr__(self) -> str:
        return (
            f"ODEWorld(n={self._n}, m={self._m}, domain=({self._lower.tolist()}, {self._upper.tolist()}), "
            f"noise={self._noise:g}, method={self._method!r}, t={self._t:g})"
        )

    # ------------------------------------------------------------------ internals
    @staticmethod
    def _frozen(a: np.ndarray) -> np.ndarray:
        out = np.array(a, dtype=np.float64)
        out.setflags(write=False)
        return out

    @staticmethod
    def _event(row: np.ndarray, offset: float) -> Callable[[float, np.ndarray], float]:
        def event(_t: float, x: np.ndarray) -> float:
            return float(row @ x - offset)

        event.terminal = True  # type: ignore[attr-defined]
        event.direction = 1.0  # type: ignore[attr-defined]
        return event

    @staticmethod
    def _classify_end(dist: np.ndarray, n_region: int, fired: int | None) -> tuple[bool, str, int | None]:
        """(exited, reason, exit_row) of an end point from its signed facet distances.

        ``dist`` lists the region rows, then the domain rows. Decided geometrically, with the
        fired event as a tie-breaker, because the event roots of two facets crossed at once
        (a region facet on the domain boundary, a corner) differ by rounding.
        """
        on = dist >= -SIM_EVENT_TOL
        exited = (fired is not None and fired < n_region) or bool(np.any(on[:n_region]))
        left_domain = (fired is not None and fired >= n_region) or bool(np.any(on[n_region:]))
        row: int | None = None
        if fired is not None and fired < n_region:
            row = int(fired)
        elif exited:
            row = int(np.argmax(dist[:n_region]))
        return exited, ("left_domain" if left_domain else "exited"), row

    def _require_reset(self) -> None:
        if not self._ready:
            # No subclass of the hierarchy fits "used before reset"; the root class keeps it typed.
            raise ResetNeededError("ODEWorld: call reset(x0) before step or run_feedback")

    def _velocity(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        # Array methods, not np.all / np.max: called at every RHS evaluation, their dispatch cost
        # is paid thousands of times a segment.
        if not np.isfinite(x).all():
            raise SimulationDivergedError(f"ODEWorld: the state became non-finite ({x}) at t ~ {self._t:g}")
        try:
            with np.errstate(over="ignore", invalid="ignore"):
                fast = getattr(self._system, "velocity_point", None)
                if fast is not None:
                    v = fast(x, u)
                else:
                    v = (
                        np.asarray(self._system.f(x), dtype=np.float64)
                        + np.asarray(self._system.g(x), dtype=np.float64) @ u
                    )
        except (NonFiniteError, OverflowError, FloatingPointError) as e:
            raise SimulationDivergedError(f"ODEWorld: f or g not finite at x = {x}: {e}") from e
        if not np.isfinite(v).all() or np.abs(v).max() > self._max_speed:
            raise SimulationDivergedError(
                f"ODEWorld: velocity {v} at x = {x} is non-finite or exceeds max_speed = {self._max_speed:g}"
            )
        return v

    def _checked_state(self, x: np.ndarray) -> np.ndarray:
        x = np.array(x, dtype=np.float64)
        if not np.all(np.isfinite(x)):
            raise SimulationDivergedError(f"ODEWorld: the state became non-finite ({x})")
        return x

    def velocity_errors(self, X: np.ndarray, U: np.ndarray, Xdot: np.ndarray) -> np.ndarray | None:
        """Rigorous bounds :math:`\\varepsilon_k \\ge \\|\\dot x_k - (f(x_k) + g(x_k) u_k)\\|_2` of reported velocities.

        The world reports the float value of :math:`f + g u` at the very state it records (the
        integrator's error moves the state, not the pair), so the only error is the rounding of
        that evaluation: enclosed by interval arithmetic on the exact expressions at the point
        ``x_k``. ``None`` (no bound) with measurement noise -- a Gaussian has no bound -- or for a
        system without exact expressions (:mod:`prts_verify.dynamics.data_bounds` uses this).

        Parameters
        ----------
        X, U, Xdot : (N, n), (N, m), (N, n) arrays
            Recorded states, applied inputs and reported velocities.
        """
        stated = self._stated_velocity_error
        if self._noise > 0:
            # a Gaussian has no bound: only a stated one ([world] velocity_error) gives one
            return None if stated is None else np.full(np.asarray(X).shape[0], stated)
        rigorous = self._rigorous_velocity_errors(X, U, Xdot)
        if rigorous is None or stated is None:
            return rigorous
        return np.asarray(rigorous) + stated

    def _rigorous_velocity_errors(self, X: np.ndarray, U: np.ndarray, Xdot: np.ndarray) -> np.ndarray | None:
        sysm = self._system
        f_expr, g_expr, state = (getattr(sysm, a, None) for a in ("f_expr", "g_expr", "state"))
        if f_expr is None or g_expr is None or state is None:
            return None
        from prts_verify.dynamics.interval import Interval, evaluate_intervals
        from prts_verify.errors import UnsupportedExpressionError

        X = np.asarray(X, dtype=np.float64)
        U = np.asarray(U, dtype=np.float64)
        Y = np.asarray(Xdot, dtype=np.float64)
        n, m = self._n, self._m
        env = {s: Interval(X[:, k], X[:, k]) for k, s in enumerate(state)}
        try:
            ivs = evaluate_intervals([*f_expr, *g_expr], env)
        except UnsupportedExpressionError:
            return None
        err = np.empty((X.shape[0], n))
        for i in range(n):
            acc = ivs[i]
            for j in range(m):
                acc = acc + ivs[n + i * m + j] * Interval(U[:, j], U[:, j])
            lo = np.broadcast_to(acc.lo, (X.shape[0],))
            hi = np.broadcast_to(acc.hi, (X.shape[0],))
            with np.errstate(invalid="ignore", over="ignore"):
                e = np.maximum(np.nextafter(Y[:, i] - lo, np.inf), np.nextafter(hi - Y[:, i], np.inf))
            err[:, i] = np.where(np.isfinite(e), np.maximum(e, 0.0), np.inf)
        if not np.all(np.isfinite(err)):
            return None
        from prts_verify.numeric import round_up

        return np.asarray(round_up(np.sqrt(round_up(np.sum(err * err, axis=1)))))

    def _measure(self, xdot: np.ndarray) -> np.ndarray:
        if self._noise > 0:
            xdot = xdot + self._rng.normal(0.0, self._noise, size=xdot.shape)
        return self._frozen(xdot)

    def _solve(
        self,
        rhs: Callable[[float, np.ndarray], np.ndarray],
        duration: float,
        *,
        events: list[Callable[[float, np.ndarray], float]] | None,
        t_eval: np.ndarray | None,
        max_step: float = math.inf,
    ) -> Any:
        # Integrate in time relative to the start: the system is autonomous, and a relative
        # clock keeps the step sequence independent of the absolute time (determinism).
        sol = solve_ivp(
            rhs,
            (0.0, duration),
            self._x.copy(),
            method=self._method,
            t_eval=t_eval,
            events=events,
            rtol=self._rtol,
            atol=self._atol,
            max_step=max_step,
            dense_output=t_eval is not None,
        )
        if sol.status == -1:
            raise SimulationDivergedError(f"ODEWorld: the integrator failed: {sol.message}")
        return sol
