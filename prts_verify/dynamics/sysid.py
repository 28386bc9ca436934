"""Affine system identification (paper Algorithm 2), numerically stable, with an error bound.

The agent excites the world with small random inputs for ``N`` steps of length ``dt``,
records ``(x_i, u_i, xdot_i)`` (state and velocity at the end of each step, as in the
``Environment`` protocol of docs/ARCHITECTURE.md) and regresses the velocity on the local regressor
:math:`z_i = [x_i - x_c;\\ u_i;\\ 1]` around the cell centre :math:`x_c`:

.. math::  \\dot x_i \\approx A (x_i - x_c) + B u_i + c_{loc},\\qquad c = c_{loc} - A x_c .

Differences from the paper's Algorithm 2 (docs/specification.md#erratum-10): the paper solves the normal
equations :math:`\\dot X X^\\top (X X^\\top)^{-1}` on :math:`[x; u; 1]`, whose condition number is
the square of an already bad one (1e8-1e12 in the example). Here the regressor is local (the
constant column is not swamped by :math:`x_c`), its columns are scaled to unit max-norm, and
the least-squares problem is solved by an SVD (``numpy.linalg.lstsq``), never the normal
equations. Rank deficiency (a singular value below ``SYSID_RANK_TOL`` times the largest) or
too few samples raise :class:`~prts_verify.errors.IdentificationError`. When the cell is
given, inputs that push the state back toward the centre are used whenever it comes close to
the boundary, so that the samples stay in the cell (and excite every direction of x).

The world is any object with the :class:`prts_verify.envs.base.Environment` methods
``state`` and ``step(u, dt)``; this module does not import ``prts_verify.envs`` (the layering
puts dynamics below envs), it only calls those methods. Identification starts from the
world's *current* state (the agent is wherever it entered the cell); it never resets it.

Why one module of about 650 lines: excitation, the local regressor, the SVD fit and merging
rounds of samples are Algorithm 2 and its diagnostics; the data-driven error bound is apart
(:mod:`prts_verify.dynamics.data_bounds`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from prts_verify.dynamics.affine import AffineModel
from prts_verify.errors import DimensionError, IdentificationError, NonFiniteError
from prts_verify.numeric import SYSID_RANK_TOL, UNIT_ROUNDOFF, gamma_bound, readonly, round_up

__all__ = ["Identification", "identify", "fit_affine", "merge_identifications", "velocity_error_bound"]

#: The state is steered back toward the centre once its distance to the cell boundary falls
#: below this fraction of the centre's distance to the boundary.
_RECENTRE_FRACTION = 0.5
#: Without control bounds, the steering input back toward the centre is at most this many times
#: the excitation (``u_scale``) in each entry: beyond it the running fit, not the world, decides.
_STEER_CAP = 10.0
#: Steering aims to return to the centre in this many steps.
_RECENTRE_STEPS = 10.0


class _World(Protocol):
    """The part of :class:`prts_verify.envs.base.Environment` that identification uses."""

    @property
    def state(self) -> np.ndarray: ...

    @property
    def control_dim(self) -> int: ...

    def step(self, u: np.ndarray, dt: float) -> Any: ...


@dataclass(frozen=True, eq=False)
class Identification:
    """Result of one run of Algorithm 2.

    Attributes
    ----------
    model : AffineModel
        ``source="identified"``, ``x_e`` = the centre; ``diagnostics`` holds rank, condition
        number, residual norm, displacement and sample count.
    rank : int
        Numerical rank of the (column-scaled) regressor; equals ``n + m + 1`` on success.
    condition_number : float
        Of the column-scaled regressor :math:`[x - x_c, u, 1]`.
    residual_norm : float
        Frobenius norm of :math:`\\dot X - Z \\hat\\Theta^\\top`.
    displacement : float
        Largest distance of a sample from the starting state.
    samples : int
    center : (n,) array
    X, U, Xdot : (N, n), (N, m), (N, n) arrays
        The raw data: states and measured velocities at the end of each step, inputs.
    singular_values : (n + m + 1,) array
        Of the column-scaled regressor.
    column_scale : (n + m + 1,) array
        The scaling applied to the regressor's columns.
    recentred : int
        Number of steps whose input was steered toward the centre.
    dt, u_scale, noise : float
    bilinear : bool
        Whether the regression had the extra columns :math:`(x - x_c)_k u_l` (:func:`fit_affine`).
    """

    model: AffineModel
    rank: int
    condition_number: float
    residual_norm: float
    displacement: float
    samples: int
    center: np.ndarray
    X: np.ndarray
    U: np.ndarray
    Xdot: np.ndarray
    singular_values: np.ndarray
    column_scale: np.ndarray
    recentred: int
    dt: float
    u_scale: float
    noise: float
    bilinear: bool = False

    @property
    def n(self) -> int:
        """State dimension."""
        return int(self.X.shape[1])

    @property
    def m(self) -> int:
        """Control dimension."""
        return int(self.U.shape[1])

    def regressor(self) -> np.ndarray:
        """The unscaled local regressor :math:`Z = [X - x_c, U, 1]` (then the products
        :math:`(x - x_c)_k u_l` when ``bilinear``), shape (N, p)."""
        return _regressor(self.X, self.U, self.center, bilinear=self.bilinear)


def _regressor(X: np.ndarray, U: np.ndarray, center: np.ndarray, *, bilinear: bool = False) -> np.ndarray:
    dX = X - center
    cols = [dX, U, np.ones((X.shape[0], 1))]
    if bilinear:
        cols.append((dX[:, :, None] * U[:, None, :]).reshape(X.shape[0], -1))
    return np.hstack(cols)


def fit_affine(
    X: object,
    U: object,
    Xdot: object,
    center: object,
    *,
    rank_tol: float = SYSID_RANK_TOL,
    bilinear: bool = False,
    ridge: float = 0.0,
) -> tuple[AffineModel, dict]:
    """Fit :math:`\\dot x = A x + B u + c` to data by least squares in local coordinates.

    Parameters
    ----------
    X : (N, n) array
        States.
    U : (N, m) array
        Inputs.
    Xdot : (N, n) array
        Velocities measured at ``X`` under ``U``.
    center : (n,) array
        The centre of the local coordinates (the cell centre).
    rank_tol : float
        Relative singular-value threshold for rank deficiency.
    bilinear : bool
        Also regress on the products :math:`(x - x_c)_k u_l` and discard their coefficients.
        The data of a control-affine system contain the term :math:`Dg(x_c)[x - x_c] u`; when
        the inputs have a non-zero mean (holding the state in a cell against a drift) an
        affine fit folds it into :math:`A` (an error of order :math:`L_g \\|\\bar u\\|`), while
        the extra columns absorb it, so :math:`A, B, c` estimate the centre linearization
        (:math:`u_e = 0`) itself. Needs ``N >= n + m + 1 + n m``.
    ridge : float
        Tikhonov weight :math:`\\lambda \\ge 0` on the state-dependent coefficients (``A`` and
        the bilinear terms): minimizes :math:`\\|Y - Z\theta\\|^2 + \\lambda N \\|\theta_x\\|^2`,
        i.e. shrinks ``A`` toward 0 (a constant drift over the cell). Worth it where the
        samples barely move the state and the velocities are noisy (contact chatter in
        MuJoCo): there an unregularized ``A`` is fitted to noise (errors of order 1 where the
        true ``A`` is 1e-2). 0 (default) is plain least squares.

    Returns
    -------
    (AffineModel, diagnostics)
        ``diagnostics``: ``rank``, ``condition_number``, ``residual_norm``,
        ``singular_values``, ``column_scale``.

    Raises
    ------
    DimensionError, NonFiniteError
        Inconsistent or non-finite data.
    IdentificationError
        ``N < n + m + 1`` or rank-deficient data.
    """
    Xa = np.asarray(X, dtype=np.float64)
    Ua = np.asarray(U, dtype=np.float64)
    Ya = np.asarray(Xdot, dtype=np.float64)
    xc = np.asarray(center, dtype=np.float64)
    if Xa.ndim != 2 or Ua.ndim != 2 or Ya.ndim != 2:
        raise DimensionError(
            f"fit_affine: X, U, Xdot must be 2-D (N, n), (N, m), (N, n); got {Xa.shape}, {Ua.shape}, {Ya.shape}"
        )
    N, n = Xa.shape
    m = Ua.shape[1]
    if Ua.shape[0] != N or Ya.shape != (N, n) or xc.shape != (n,):
        raise DimensionError(
            f"fit_affine: inconsistent shapes X {Xa.shape}, U {Ua.shape}, Xdot {Ya.shape}, center {xc.shape}"
        )
    for name, arr in (("X", Xa), ("U", Ua), ("Xdot", Ya), ("center", xc)):
        if not np.all(np.isfinite(arr)):
            raise NonFiniteError(f"fit_affine: {name} has non-finite entries")
    p = n + m + 1 + (n * m if bilinear else 0)
    if N < p:
        what = "n + m + 1 + n m" if bilinear else "n + m + 1"
        raise IdentificationError(
            f"fit_affine: {N} samples cannot determine the {p} = {what} (n = {n}, m = {m}) "
            f"parameters per state of (A, B, c); need at least {p}"
        )
    Z = _regressor(Xa, Ua, xc, bilinear=bilinear)
    scale = np.max(np.abs(Z), axis=0)
    zero_cols = np.flatnonzero(scale == 0.0)
    labels = [f"x{k + 1} - center" for k in range(n)] + [f"u{k + 1}" for k in range(m)] + ["1"]
    labels += [f"(x{k + 1} - center) u{l + 1}" for k in range(n) for l in range(m)] if bilinear else []
    if zero_cols.size:
        raise IdentificationError(
            f"fit_affine: rank-deficient data: the regressor columns {[labels[k] for k in zero_cols]} "
            "are identically zero (no excitation)"
        )
    if not (math.isfinite(ridge) and ridge >= 0):
        raise DimensionError(f"fit_affine: ridge must be a finite number >= 0, got {ridge!r}")
    Zs = Z / scale
    Yfit = Ya
    if ridge > 0:
        # Augmented rows sqrt(lambda N) * e_k (in unscaled units) for every state-dependent column.
        xcols = list(range(n)) + (list(range(n + m + 1, p)) if bilinear else [])
        aug = np.zeros((len(xcols), p))
        for r, k in enumerate(xcols):
            aug[r, k] = math.sqrt(ridge * N) / scale[k]
        Zs = np.vstack([Zs, aug])
        Yfit = np.vstack([Ya, np.zeros((len(xcols), n))])
    sv = np.linalg.svd(Zs, compute_uv=False)
    rank = int(np.sum(sv > rank_tol * sv[0]))
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
    if rank < p:
        raise IdentificationError(
            f"fit_affine: rank-deficient data: rank {rank} < {p} parameters (relative singular-value "
            f"threshold {rank_tol:g}, condition number {cond:.3g} of the column-scaled regressor); "
            "excite every state direction and every input"
        )
    theta_s, *_ = np.linalg.lstsq(Zs, Yfit, rcond=None)
    theta = theta_s / scale[:, None]  # (p, n): rows are the coefficients of z
    A = theta[:n].T
    B = theta[n : n + m].T
    c_loc = theta[n + m]
    c = c_loc - A @ xc
    residual = float(np.linalg.norm(Ya - Z @ theta))
    diagnostics = {
        "bilinear": bool(bilinear),
        "ridge": float(ridge),
        "rank": rank,
        "condition_number": cond,
        "residual_norm": residual,
        "singular_values": readonly(sv),
        "column_scale": readonly(scale),
        "samples": N,
    }
    model = AffineModel(A=A, B=B, c=c, x_e=xc, source="identified", diagnostics=dict(diagnostics))
    return model, diagnostics


def _cell(cell: object, n: int, center: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    try:
        H, h = cell  # type: ignore[misc]
    except (TypeError, ValueError) as e:
        raise DimensionError("identify: cell must be a pair (H, h) describing H x <= h") from e
    H = np.asarray(H, dtype=np.float64)
    h = np.asarray(h, dtype=np.float64).reshape(-1)
    if H.ndim != 2 or H.shape[1] != n or h.shape != (H.shape[0],):
        raise DimensionError(f"identify: cell (H, h) must have shapes (K, {n}) and (K,), got {H.shape}, {h.shape}")
    if not (np.all(np.isfinite(H)) and np.all(np.isfinite(h))):
        raise NonFiniteError("identify: cell (H, h) has non-finite entries")
    norms = np.linalg.norm(H, axis=1)
    if np.any(norms == 0):
        raise DimensionError("identify: cell has a zero row in H")
    if np.any(H @ center >= h):
        raise DimensionError("identify: the centre is not in the interior of the cell")
    return H / norms[:, None], h / norms


def identify(
    env: _World,
    *,
    center: object,
    samples: int = 100,
    dt: float = 0.01,
    u_scale: float = 0.5,
    seed: int = 0,
    cell: tuple[object, object] | None = None,
    noise: float = 0.0,
    u_bounds: tuple[object, object] | None = None,
    bilinear: bool = True,
    ridge: float = 0.0,
    prior: AffineModel | None = None,
    hold: bool = False,
    base: Callable[[np.ndarray], np.ndarray] | None = None,
    anchor_ridge: float = 0.0,
) -> Identification:
    """Identify the affine model of the current cell from the world (paper Algorithm 2).

    Parameters
    ----------
    env : Environment
        The world, in its current state (not reset here).
    center : (n,) array
        Cell centre: the local coordinates' origin and the model's ``x_e``.
    samples : int
        ``N``, the number of steps (>= n + m + 1).
    dt : float
        Step length ``T`` (> 0).
    u_scale : float
        Excitation amplitude: each input adds :math:`u_{scale}\\,\\xi`, :math:`\\xi` uniform in
        :math:`[-1, 1]^m` (> 0).
    seed : int
        Seeds the excitation and the measurement noise.
    cell : (H, h), optional
        The cell :math:`H x \\le h`. When given, each input is steered toward the centre (using
        the running fit) while the state is within half the centre's distance of the boundary.
    noise : float
        Standard deviation of Gaussian noise added to every measured velocity component
        (to study robustness; 0 for the world's own measurements).
    u_bounds : (lower, upper), optional
        Clip every input to this box (e.g. :math:`P_u`).
    bilinear : bool
        Regress also on :math:`(x - x_c)_k u_l` and discard those coefficients (default; see
        :func:`fit_affine`). In the paper's example (strong drift, inputs near 4.5 hold the
        state in the cell) this cuts the error in :math:`A` from about 0.15 to about 3e-4;
        ``False`` is the plain regression on :math:`[x - x_c; u; 1]`, which needs only
        ``N >= n + m + 1`` samples.
    ridge : float
        Tikhonov weight on ``A`` (see :func:`fit_affine`); 0 is plain least squares.
    prior : AffineModel, optional
        A model to steer with until the running fit is determined (e.g. the neighbouring
        cell's): against a strong drift the first ``p + 1`` unsteered samples can carry the
        state out of the cell. It only chooses inputs; the fit uses the data alone.
    hold : bool
        Steer toward the centre at *every* step (inputs = holding input + excitation), not
        only near the boundary: for worlds whose drift crosses a cell within a few steps.
    base : callable x -> u, optional
        A feedback whose input the excitation is added to, instead of steering toward the
        centre: a mission crossing a cell its controls can barely hold identifies it on the
        way out, under a guessed law toward the next cell of its path
        (:class:`~prts_verify.planning.algorithm1.PlannerConfig` ``transit``). The fit uses
        the data alone, as with ``prior``. With ``cell`` given, sampling stops where the state
        leaves the cell (fewer than ``samples`` then; an ``IdentificationError`` when fewer
        than the parameters).
    anchor_ridge : float
        Tikhonov weight pulling ``A`` toward ``prior``'s (needs ``prior``; 0: off). Samples of
        a crossing lie near one line, so the data barely determine ``A`` across it (measured
        on the paper's example: errors of 1.2 where ``A`` is 0.07); the Lipschitz bound of
        :math:`\\partial f` keeps the neighbour's ``A`` within :math:`L_{df} d` of this cell's,
        which makes it the natural prior.

    Returns
    -------
    Identification

    Raises
    ------
    DimensionError, NonFiniteError
        Bad parameters; a world whose state or velocity is not finite.
    IdentificationError
        Too few samples or rank-deficient data.

    Notes
    -----
    Paper: Appendix B, Algorithm 2; docs/specification.md#erratum-10. Without noise and for an affine world
    the fit is exact up to rounding. With velocity noise :math:`\\sigma`, the coefficient
    error is about :math:`\\sigma \\|Z^+\\|_F` per state (``Z`` the unscaled regressor): small
    excitation (``u_scale``, ``dt``) makes :math:`\\|Z^+\\|` large and the error grows
    accordingly.
    """
    xc = np.asarray(center, dtype=np.float64).reshape(-1)
    x0 = np.asarray(env.state, dtype=np.float64).reshape(-1)
    n = x0.shape[0]
    if xc.shape != (n,):
        raise DimensionError(f"identify: center must have shape ({n},) like the world's state, got {xc.shape}")
    if not (np.all(np.isfinite(xc)) and np.all(np.isfinite(x0))):
        raise NonFiniteError("identify: center and the world's state must be finite")
    m = int(env.control_dim)
    if int(samples) != samples or samples < 1:
        raise DimensionError(f"identify: samples must be a positive integer, got {samples!r}")
    N = int(samples)
    p = n + m + 1 + (n * m if bilinear else 0)
    if N < p:
        raise IdentificationError(
            f"identify: samples = {N} is smaller than the number of parameters per state "
            f"{'n + m + 1 + n m' if bilinear else 'n + m + 1'} = {p}"
        )
    for name, val in (("dt", dt), ("u_scale", u_scale)):
        if not (isinstance(val, (int, float)) and math.isfinite(val) and val > 0):
            raise DimensionError(f"identify: {name} must be a positive finite number, got {val!r}")
    if not (math.isfinite(noise) and noise >= 0):
        raise DimensionError(f"identify: noise must be a finite number >= 0, got {noise!r}")
    lo_u = hi_u = None
    if u_bounds is not None:
        lo_u = np.asarray(u_bounds[0], dtype=np.float64).reshape(-1)
        hi_u = np.asarray(u_bounds[1], dtype=np.float64).reshape(-1)
        if lo_u.shape != (m,) or hi_u.shape != (m,) or np.any(lo_u > hi_u):
            raise DimensionError(f"identify: u_bounds must be two ({m},) arrays with lower <= upper")
    Hn = hn = None
    if cell is not None:
        Hn, hn = _cell(cell, n, xc)
        d_center = float(np.min(hn - Hn @ xc))
    rng = np.random.default_rng(seed)
    X = np.empty((N, n))
    U = np.empty((N, m))
    Y = np.empty((N, n))
    x = x0
    recentred = 0
    warmup = p + 1
    for i in range(N):
        u = u_scale * rng.uniform(-1.0, 1.0, size=m)
        if base is not None:
            u = u + np.asarray(base(x), dtype=np.float64).reshape(-1)
        elif Hn is not None and (i >= warmup or prior is not None):
            dist = float(np.min(hn - Hn @ x))
            if hold or dist < _RECENTRE_FRACTION * d_center:
                if hold:
                    # Where the world's drift is close to the inputs' authority (a MuJoCo rover on
                    # a slope) full excitation near the boundary pushes the state out of the cell,
                    # and then out of the box: shrink it with the distance left to the boundary.
                    u = u * float(np.clip(dist / (_RECENTRE_FRACTION * d_center), 0.25, 1.0))
                steer = (_steer(X[:i], U[:i], Y[:i], xc, x, dt, bilinear, ridge) if i >= warmup
                         else _steer_with(prior, xc, x, dt))
                if lo_u is None:
                    # no control bounds to clip to: a running fit from few samples can have a nearly
                    # singular B, and its steering input then throws the state out of any region
                    # (found by the property test: inputs of 2e5 against an excitation of 0.5)
                    big = float(np.max(np.abs(steer), initial=0.0))
                    cap = _STEER_CAP * float(u_scale)
                    if big > cap:
                        steer = steer * (cap / big)
                u = u + steer
                recentred += 1
        if lo_u is not None:
            u = np.clip(u, lo_u, hi_u)
        res = env.step(u, float(dt))
        x = np.asarray(res.x, dtype=np.float64).reshape(-1)
        xdot = np.asarray(res.xdot, dtype=np.float64).reshape(-1)
        u_applied = np.asarray(getattr(res, "u", u), dtype=np.float64).reshape(-1)
        if x.shape != (n,) or xdot.shape != (n,) or u_applied.shape != (m,):
            raise DimensionError(f"identify: the world's step returned x {x.shape}, xdot {xdot.shape}, u {u_applied.shape}")
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(xdot))):
            raise NonFiniteError(f"identify: the world returned a non-finite state or velocity at step {i}")
        if base is not None and Hn is not None and np.any(Hn @ x > hn):
            # A crossing ends at the cell's boundary: samples beyond it belong to another cell.
            N = i
            if N < p:
                raise IdentificationError(
                    f"identify: the state left the cell after {N} samples, fewer than the {p} parameters per state")
            X, U, Y = X[:N], U[:N], Y[:N]
            break
        X[i], U[i], Y[i] = x, u_applied, xdot
    if noise > 0:
        Y = Y + noise * rng.normal(size=Y.shape)
    if anchor_ridge > 0 and prior is not None:
        # Fit the deviation from the prior's A with the ridge on it, then add the prior back.
        A0 = np.asarray(prior.A, dtype=np.float64)
        dev, diag = fit_affine(X, U, Y - (X - xc) @ A0.T, xc, bilinear=bilinear, ridge=anchor_ridge)
        model = AffineModel(A=dev.A + A0, B=dev.B, c=dev.c - A0 @ xc, x_e=xc, source="identified")
        diag = {**diag, "anchor_ridge": float(anchor_ridge)}
    else:
        model, diag = fit_affine(X, U, Y, xc, bilinear=bilinear, ridge=ridge)
    displacement = float(np.max(np.linalg.norm(X - x0, axis=1)))
    diag = {**diag, "displacement": displacement, "recentred": recentred, "dt": float(dt),
            "u_scale": float(u_scale), "noise": float(noise)}
    model = AffineModel(A=model.A, B=model.B, c=model.c, x_e=xc, source="identified", diagnostics=diag)
    return Identification(
        model=model,
        rank=diag["rank"],
        condition_number=diag["condition_number"],
        residual_norm=diag["residual_norm"],
        displacement=displacement,
        samples=N,
        center=readonly(xc.copy()),
        X=readonly(X),
        U=readonly(U),
        Xdot=readonly(Y),
        singular_values=diag["singular_values"],
        column_scale=diag["column_scale"],
        recentred=recentred,
        dt=float(dt),
        u_scale=float(u_scale),
        noise=float(noise),
        bilinear=bool(bilinear),
    )


def merge_identifications(first: Identification, more: Identification, *, ridge: float = 0.0) -> Identification:
    """Algorithm 2 continued: one fit over the data of two runs in the same cell.

    An identification whose error bound is too wide to decide its cell's edges collects more
    samples from where it stopped (:class:`~prts_verify.planning.algorithm1.Mission`); the bound
    of :mod:`prts_verify.dynamics.data_bounds` is computed from all of them.

    Parameters
    ----------
    first, more : Identification
        Two runs with the same centre, dimensions and regression (``bilinear``).
    ridge : float
        Tikhonov weight of the combined fit (:func:`fit_affine`).

    Raises
    ------
    DimensionError
        Different centres, dimensions or regressions.
    IdentificationError
        The combined data are rank-deficient.
    """
    if (first.n, first.m, first.bilinear) != (more.n, more.m, more.bilinear) or not np.array_equal(first.center,
                                                                                                    more.center):
        raise DimensionError("merge_identifications: the runs differ in centre, dimensions or regression")
    X = np.vstack([first.X, more.X])
    U = np.vstack([first.U, more.U])
    Y = np.vstack([first.Xdot, more.Xdot])
    xc = first.center
    model, diag = fit_affine(X, U, Y, xc, bilinear=first.bilinear, ridge=ridge)
    displacement = max(first.displacement, more.displacement)
    recentred = first.recentred + more.recentred
    diag = {**diag, "displacement": displacement, "recentred": recentred, "dt": first.dt, "u_scale": more.u_scale,
            "noise": first.noise}
    model = AffineModel(A=model.A, B=model.B, c=model.c, x_e=xc, source="identified", diagnostics=diag)
    return Identification(
        model=model, rank=diag["rank"], condition_number=diag["condition_number"],
        residual_norm=diag["residual_norm"], displacement=displacement, samples=int(X.shape[0]),
        center=xc, X=readonly(X), U=readonly(U), Xdot=readonly(Y), singular_values=diag["singular_values"],
        column_scale=diag["column_scale"], recentred=recentred, dt=first.dt, u_scale=more.u_scale,
        noise=first.noise, bilinear=first.bilinear,
    )


def _steer(
    X: np.ndarray, U: np.ndarray, Y: np.ndarray, xc: np.ndarray, x: np.ndarray, dt: float, bilinear: bool,
    ridge: float = 0.0,
) -> np.ndarray:
    """An input that moves the state toward the centre under the running fit (zero if none).

    The running fit uses the identification's ridge: with contact noise an unregularized ``A``
    from a few samples steers the wrong way."""
    try:
        model, _ = fit_affine(X, U, Y, xc, bilinear=bilinear, ridge=ridge)
    except IdentificationError:
        return np.zeros(U.shape[1])
    return _steer_with(model, xc, x, dt)


def _steer_with(model: AffineModel, xc: np.ndarray, x: np.ndarray, dt: float) -> np.ndarray:
    """The input that moves the state toward the centre in ``_RECENTRE_STEPS`` steps under ``model``."""
    want = (xc - x) / (_RECENTRE_STEPS * dt)
    drift = model.A @ x + model.c
    u, *_ = np.linalg.lstsq(model.B, want - drift, rcond=None)
    return u


def velocity_error_bound(
    identification: Identification,
    vertices: object,
    L_df: float,
    L_g: float,
    *,
    controls: object,
    noise_bound: float = 0.0,
) -> np.ndarray:
    """Bound the velocity error of the identified model against the centre linearization.

    For every vertex :math:`v_j` of the cell,

    .. math::
        \\sup_{u \\in \\mathrm{conv}(controls)} \\|(\\hat A v_j + \\hat B u + \\hat c)
        - (\\bar A v_j + \\bar B u + \\bar c)\\| \\;\\le\\; \\beta_j,

    :math:`(\\bar A, \\bar B, \\bar c)` the true centre linearization (eq. (piecewise affine)).

    Parameters
    ----------
    identification : Identification
    vertices : (M, n) array
        Points at which to bound the error (the cell's vertices).
    L_df, L_g : float
        Lipschitz constants (>= 0).
    controls : (K, m) array
        Vertices of the control set (e.g. of :math:`P_u`); the bound holds on their convex hull.
    noise_bound : float
        A bound :math:`\\eta` on the norm of each velocity measurement's error (0 for exact
        measurements). Gaussian noise has none; pass a high-probability bound and say so.

    Returns
    -------
    (M,) array
        :math:`\\beta_j`, rounded up.

    Notes
    -----
    Derivation. The true velocity of sample ``i`` is
    :math:`\\dot x_i = \\bar\\Theta z_i + e_i` with :math:`z_i = [x_i - x_c; u_i; 1]`,
    :math:`\\bar\\Theta = [\\bar A, \\bar B, f(x_c)]` and the residual of the centre linearization
    :math:`e_i = [f(x_i) - f(x_c) - \\bar A(x_i - x_c)] + [g(x_i) - g(x_c)] u_i`, so
    :math:`\\|e_i\\| \\le \\rho_i = \\tfrac12 L_{df} r_i^2 + L_g r_i \\|u_i\\|` (+ :math:`\\eta`),
    :math:`r_i = \\|x_i - x_c\\|`. With full column rank, :math:`Z^+ Z = I` and
    :math:`\\hat\\Theta^\\top - \\bar\\Theta^\\top = Z^+ E`, so the error at :math:`z = [v - x_c; u; 1]`
    is :math:`\\sum_i \\alpha_i e_i` with :math:`\\alpha = (Z^+)^\\top z`, bounded by
    :math:`\\sum_i |\\alpha_i| \\rho_i`, a convex function of ``u``, maximal at a control
    vertex. Rigorous in exact arithmetic for noise-free data; the floating-point error of the
    solve is added as a first-order term :math:`\\kappa\\, p\\, N\\, u\\, \\|\\hat\\Theta\\|_F \\|z\\|`
    (``kappa`` the scaled condition number, ``u`` the unit roundoff), and the rounding of
    :math:`c = c_{loc} - A x_c` is added exactly. Large bounds are returned as they are: with
    small excitation they can exceed the Lipschitz margins (docs/specification.md#erratum-10).
    """
    ident = identification
    n, m = ident.n, ident.m
    V = np.asarray(vertices, dtype=np.float64)
    Uc = np.asarray(controls, dtype=np.float64)
    if V.ndim != 2 or V.shape[1] != n:
        raise DimensionError(f"velocity_error_bound: vertices must have shape (M, {n}), got {V.shape}")
    if Uc.ndim != 2 or Uc.shape[1] != m or Uc.shape[0] == 0:
        raise DimensionError(f"velocity_error_bound: controls must have shape (K, {m}), got {Uc.shape}")
    if not (np.all(np.isfinite(V)) and np.all(np.isfinite(Uc))):
        raise NonFiniteError("velocity_error_bound: vertices and controls must be finite")
    vals = []
    for name, val in (("L_df", L_df), ("L_g", L_g), ("noise_bound", noise_bound)):
        fv = float(val)
        if not math.isfinite(fv):
            raise NonFiniteError(f"velocity_error_bound: {name} must be finite, got {val!r}")
        if fv < 0:
            raise NonFiniteError(f"velocity_error_bound: {name} must be non-negative, got {val!r}")
        vals.append(fv)
    Ldf, Lg, eta = vals
    xc = ident.center
    r = np.linalg.norm(ident.X - xc, axis=1)
    rho = round_up(0.5 * Ldf * r**2 + Lg * r * np.linalg.norm(ident.U, axis=1) + eta)
    Zs = ident.regressor() / ident.column_scale
    pinv = np.linalg.pinv(Zs)  # (p, N)
    M, K = V.shape[0], Uc.shape[0]
    z = np.concatenate(
        [
            np.broadcast_to((V - xc)[:, None, :], (M, K, n)),
            np.broadcast_to(Uc[None, :, :], (M, K, m)),
            np.ones((M, K, 1)),
            np.zeros((M, K, n * m if ident.bilinear else 0)),
        ],
        axis=-1,
    )
    alpha = np.einsum("mkp,pN->mkN", z / ident.column_scale, pinv)
    stat = np.einsum("mkN,N->mk", np.abs(alpha), rho) * (1.0 + gamma_bound(ident.samples + n + m + 2))
    p = ident.column_scale.shape[0]
    model = ident.model
    theta_norm = float(np.linalg.norm(np.hstack([model.A, model.B, (model.c + model.A @ xc)[:, None]])))
    kappa = ident.condition_number
    float_err = kappa * p * ident.samples * UNIT_ROUNDOFF * theta_norm * np.linalg.norm(z, axis=-1)
    c_round = gamma_bound(n + 2) * float(np.linalg.norm(2.0 * np.abs(model.A) @ np.abs(xc) + np.abs(model.c)))
    total = np.max(stat + float_err, axis=1) + c_round
    return np.asarray(round_up(total))
