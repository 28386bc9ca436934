"""Randomized checks of every inequality of Appendix A, erratum 4, Prop. 1-2 and the
nonlinear margin, on random systems whose Lipschitz constants are known by construction
(:mod:`prts_verify.dynamics.random_systems`).

The bounds are computed by the shipped code (:func:`prts_verify.bounds.difference_bound`,
:func:`prts_verify.bounds.nonlinear_margin`), the true quantities from the random systems'
exact formulas, evaluated in float. A check passes when ``actual <= bound * (1 + tol)``
for every sample, ``tol = CHECK_EVAL_RTOL`` covering the float evaluation of the actual side;
the largest ratio ``actual / bound`` is reported (near 1: the bound is tight).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from proofs_check.core import CheckKind, CheckResult, Status
from prts_verify.bounds import difference_bound, nonlinear_margin
from prts_verify.dynamics.random_systems import random_system_batch
from prts_verify.numeric import CHECK_CANCEL_TOL, CHECK_EVAL_RTOL

__all__ = ["Draw", "draw", "numeric_checks", "DIMENSIONS"]

#: (n, m) combinations drawn; the samples are split evenly among them.
DIMENSIONS: tuple[tuple[int, int], ...] = tuple((n, m) for n in (2, 3, 4) for m in (1, 2, 3, 4))

#: Vertices per system (around the source centre, cell half-widths up to 1, one far away).
_VERTICES = 4


@dataclass(frozen=True, eq=False)
class Draw:
    """All samples of one (n, m) group, with the true quantities and the shipped bounds."""

    n: int
    m: int
    count: int
    d: np.ndarray  # (S,)
    dA: np.ndarray  # ||A_s - A_r||
    dB: np.ndarray
    df: np.ndarray  # ||f_s - f_r||
    dc: np.ndarray
    taylor: np.ndarray  # ||R||
    vterm: np.ndarray  # (S, P) ||(A_s v + c_s) - (A_r v + c_r)||
    eps_A: np.ndarray
    eps_B: np.ndarray
    eps_c: np.ndarray
    A_r_norm: np.ndarray
    L_df: np.ndarray
    L_g: np.ndarray
    delta_paper: np.ndarray  # (S, P)
    delta_tight: np.ndarray  # (S, P)
    S_val: np.ndarray  # (S, P) n^T (A_s v + B_s u + c_s)
    R_val: np.ndarray  # (S, P) n^T (A_r v + B_r u + c_r)
    nB: np.ndarray  # (S, P) ||n|| eps_B ||u||_1
    n_norm: np.ndarray  # (S, P)
    S_drift: np.ndarray  # n^T (A_s v + c_s)
    R_drift: np.ndarray  # n^T (A_r v + c_r)
    margin_actual: np.ndarray  # (S,) nonlinear residual
    margin_bound: np.ndarray  # (S,)
    # magnitudes of the terms cancelled in each float difference (for the absolute slack)
    mag_A: np.ndarray
    mag_B: np.ndarray
    mag_f: np.ndarray
    mag_c: np.ndarray
    mag_taylor: np.ndarray
    mag_vterm: np.ndarray  # (S, P)
    mag_vel: np.ndarray  # (S, P)
    mag_margin: np.ndarray


def draw(samples: int, seed: int, *, constant_scale: float = 1.0) -> list[Draw]:
    """Draw ``samples`` random systems (split over :data:`DIMENSIONS`) and evaluate everything.

    ``constant_scale`` multiplies the constants handed to the bounds (1: the true ones; < 1
    understates them, which must make the checks FAIL).
    """
    rng = np.random.default_rng(seed)
    groups = []
    per = max(1, -(-int(samples) // len(DIMENSIONS)))
    for n, m in DIMENSIONS:
        S, P = per, _VERTICES
        batch = random_system_batch(rng, S, n, m)
        x_r = rng.normal(0.0, 5.0, size=(S, n))
        direction = rng.normal(size=(S, n))
        direction /= np.linalg.norm(direction, axis=1, keepdims=True)
        d = np.exp(rng.uniform(np.log(1e-3), np.log(3.0), size=S))
        # half the pairs are neighbouring grid cells of width 1 (d = 1 along an axis)
        half = S // 2
        axis = rng.integers(0, n, size=half)
        direction[:half] = np.eye(n)[axis] * rng.choice([-1.0, 1.0], size=(half, 1))
        d[:half] = 1.0
        x_s = x_r + d[:, None] * direction
        V = x_s[:, None, :] + rng.uniform(-1.0, 1.0, size=(S, P, n))
        V[:, -1] = x_s + rng.normal(0.0, 5.0, size=(S, n))
        X = np.stack([x_r, x_s], axis=1)  # (S, 2, n)
        F, J, G = batch.f(X), batch.grad_f(X), batch.g(X)
        f_r, f_s, A_r, A_s, B_r, B_s = F[:, 0], F[:, 1], J[:, 0], J[:, 1], G[:, 0], G[:, 1]
        c_r = f_r - np.einsum("sij,sj->si", A_r, x_r)
        c_s = f_s - np.einsum("sij,sj->si", A_s, x_s)
        L_df = batch.L_df * constant_scale
        L_g = batch.L_g * constant_scale
        eps = np.empty((S, 4))
        dp = np.empty((S, P))
        dt = np.empty((S, P))
        for i in range(S):
            bp = difference_bound(x_r[i], x_s[i], A_r[i], L_df[i], L_g[i], bounds="paper")
            bt = difference_bound(x_r[i], x_s[i], A_r[i], L_df[i], L_g[i], bounds="tight")
            eps[i] = (bp.eps_A, bp.eps_B, bp.eps_c, bp.A_r_norm)
            dp[i] = bp.delta(V[i])
            dt[i] = bt.delta(V[i])
        drift_s = np.einsum("sij,spj->spi", A_s, V) + c_s[:, None]
        drift_r = np.einsum("sij,spj->spi", A_r, V) + c_r[:, None]
        # a random facet normal and a random input per vertex (Prop. 1-2 rows)
        nrm = rng.normal(size=(S, P, n)) * np.exp(rng.uniform(-1, 1, size=(S, P, 1)))
        u = rng.uniform(-5.0, 5.0, size=(S, P, m))
        vel_s = drift_s + np.einsum("sij,spj->spi", B_s, u)
        vel_r = drift_r + np.einsum("sij,spj->spi", B_r, u)
        n_norm = np.linalg.norm(nrm, axis=-1)
        # nonlinear margin: points within R of x_s, inputs with ||u|| <= u_max
        R = np.exp(rng.uniform(np.log(0.01), np.log(2.0), size=S))
        u_max = np.exp(rng.uniform(np.log(0.1), np.log(10.0), size=S))
        w = rng.normal(size=(S, n))
        w *= (rng.uniform(size=(S, 1)) ** (1.0 / n)) / np.linalg.norm(w, axis=1, keepdims=True)
        xq = x_s + R[:, None] * w
        uq = rng.normal(size=(S, m))
        uq *= (u_max * rng.uniform(size=S) ** (1.0 / m) / np.linalg.norm(uq, axis=1))[:, None]
        true_v = batch.velocity(xq[:, None], uq[:, None])[:, 0]
        lin_v = np.einsum("sij,sj->si", A_s, xq) + np.einsum("sij,sj->si", B_s, uq) + c_s
        mb = np.array([nonlinear_margin(R[i], L_df[i], L_g[i], u_max[i]) for i in range(S)])
        # |A| |x| terms are the largest intermediate magnitudes of c = f - A x
        mag_Ax = (np.abs(A_s) + np.abs(A_r)).sum(axis=1).max(axis=1) * (
            np.abs(x_s).sum(-1) + np.abs(x_r).sum(-1) + np.abs(xq).sum(-1)
        )
        mag_Av = (np.abs(A_s) + np.abs(A_r)).sum(axis=1).max(axis=1)[:, None] * np.abs(V).sum(-1)
        groups.append(
            Draw(
                n=n,
                m=m,
                count=S,
                d=d,
                dA=np.linalg.norm(A_s - A_r, ord=2, axis=(-2, -1)),
                dB=np.linalg.norm(B_s - B_r, ord=2, axis=(-2, -1)),
                df=np.linalg.norm(f_s - f_r, axis=-1),
                dc=np.linalg.norm(c_s - c_r, axis=-1),
                taylor=np.linalg.norm(f_s - f_r - np.einsum("sij,sj->si", A_r, x_s - x_r), axis=-1),
                vterm=np.linalg.norm(drift_s - drift_r, axis=-1),
                eps_A=eps[:, 0],
                eps_B=eps[:, 1],
                eps_c=eps[:, 2],
                A_r_norm=eps[:, 3],
                L_df=L_df,
                L_g=L_g,
                delta_paper=dp,
                delta_tight=dt,
                S_val=np.einsum("spi,spi->sp", nrm, vel_s),
                R_val=np.einsum("spi,spi->sp", nrm, vel_r),
                nB=n_norm * eps[:, 1, None] * np.sum(np.abs(u), axis=-1),
                n_norm=n_norm,
                S_drift=np.einsum("spi,spi->sp", nrm, drift_s),
                R_drift=np.einsum("spi,spi->sp", nrm, drift_r),
                margin_actual=np.linalg.norm(true_v - lin_v, axis=-1),
                margin_bound=mb,
                mag_A=np.abs(A_s).sum(axis=(1, 2)) + np.abs(A_r).sum(axis=(1, 2)),
                mag_B=np.abs(B_s).sum(axis=(1, 2)) + np.abs(B_r).sum(axis=(1, 2)),
                mag_f=np.abs(f_s).sum(-1) + np.abs(f_r).sum(-1),
                mag_c=np.abs(c_s).sum(-1) + np.abs(c_r).sum(-1) + n * mag_Ax,
                mag_taylor=np.abs(f_s).sum(-1) + np.abs(f_r).sum(-1) + n * mag_Ax,
                mag_vterm=np.abs(drift_s).sum(-1) + np.abs(drift_r).sum(-1) + n * (mag_Av + mag_Ax[:, None]),
                mag_vel=n_norm * (np.abs(vel_s).sum(-1) + np.abs(vel_r).sum(-1) + n * (mag_Av + mag_Ax[:, None])),
                mag_margin=np.abs(true_v).sum(-1) + np.abs(lin_v).sum(-1) + n * mag_Ax,
            )
        )
    return groups


def _cat(groups: list[Draw], fn) -> np.ndarray:
    return np.concatenate([np.ravel(fn(g)) for g in groups])


def _ratio_check(
    name: str,
    lemma: str,
    actual: np.ndarray,
    bound: np.ndarray,
    samples: int,
    what: str,
    magnitude: np.ndarray,
    *,
    tol: float = CHECK_EVAL_RTOL,
    cancel_tol: float = CHECK_CANCEL_TOL,
    errata: tuple[int, ...] = (),
) -> CheckResult:
    slack = cancel_tol * magnitude
    excess = np.maximum(actual - slack, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(bound > 0, excess / bound, np.where(excess > 0, np.inf, 0.0))
    worst = float(np.max(ratio))
    fails = int(np.sum(actual > bound * (1.0 + tol) + slack))
    ok = fails == 0
    detail = f"{what}: {actual.size} cases, {fails} violations"
    if not ok:
        detail += f" (worst ratio {worst:.4g} > 1: the bound does NOT hold)"
    return CheckResult(
        name=name,
        lemma=lemma,
        kind=CheckKind.NUMERIC,
        status=Status.PASS if ok else Status.FAIL,
        detail=detail,
        samples=samples,
        worst_ratio=worst,
        errata=errata if ok else (),
    )


def _implication_check(groups: list[Draw], samples: int, kind: str, prop: int, tol: float) -> CheckResult:
    delta = _cat(groups, lambda g: g.delta_paper if kind == "paper" else g.delta_tight)
    S = _cat(groups, lambda g: g.S_val)
    Rr = _cat(groups, lambda g: g.R_val)
    margin = _cat(groups, lambda g: g.n_norm) * delta + _cat(groups, lambda g: g.nB)
    slack = tol * margin + CHECK_CANCEL_TOL * _cat(groups, lambda g: g.mag_vel)
    if prop == 1:
        # (narrow ineq) rows => (simple condition) rows
        prem_plus, prem_minus = Rr - margin > slack, Rr + margin <= -slack
        bad = int(np.sum(prem_plus & ~(S > 0)) + np.sum(prem_minus & ~(S <= 0)))
        premises = int(np.sum(prem_plus) + np.sum(prem_minus))
        name, lemma, what = f"prop1_narrow_implies_simple_{kind}", "Prop. 1", "(narrow ineq) row => (simple condition) row"
    else:
        prem_plus, prem_minus = S > slack, S <= -slack
        bad = int(np.sum(prem_plus & ~(Rr + margin > 0)) + np.sum(prem_minus & ~(Rr - margin <= 0)))
        premises = int(np.sum(prem_plus) + np.sum(prem_minus))
        name, lemma, what = f"prop2_simple_implies_expand_{kind}", "Prop. 2", "(simple condition) row => (expand ineq) row"
    with np.errstate(divide="ignore", invalid="ignore"):
        excess = np.maximum(np.abs(S - Rr) - CHECK_CANCEL_TOL * _cat(groups, lambda g: g.mag_vel), 0.0)
        worst = float(np.max(np.where(margin > 0, excess / margin, np.where(excess > 0, np.inf, 0.0))))
    ok = bad == 0 and premises > 0
    return CheckResult(
        name=name,
        lemma=lemma + f" ({kind} delta)",
        kind=CheckKind.NUMERIC,
        status=Status.PASS if ok else Status.FAIL,
        detail=f"{what}, both I+ and I- rows, per vertex with random normals and inputs: "
        f"{premises} premises held, {bad} conclusions failed",
        samples=samples,
        worst_ratio=worst,
        errata=(4,) if kind == "tight" and ok else (),
    )


def _proof_sign_finding(groups: list[Draw], samples: int, tol: float) -> CheckResult:
    """App. C ends with '... >= n^T (A_s v + c_s)'; the step needed is '>= -n^T(A_s v + c_s)'."""
    rhs_paper = -_cat(groups, lambda g: g.R_drift) + _cat(groups, lambda g: g.n_norm * g.delta_paper)
    S_drift = _cat(groups, lambda g: g.S_drift)
    scale = tol * (np.abs(rhs_paper) + np.abs(S_drift))
    printed_fails = int(np.sum(rhs_paper < S_drift - scale))
    corrected_fails = int(np.sum(rhs_paper < -S_drift - scale))
    ok = printed_fails > 0 and corrected_fails == 0
    return CheckResult(
        name="prop1_proof_last_step_sign",
        lemma="App. C, last chain",
        kind=CheckKind.FINDING,
        status=Status.PASS if ok else Status.FAIL,
        detail=f"printed step '-n^T(A_r v + c_r) + ||n||(eps_A||v|| + eps_c) >= n^T(A_s v + c_s)' fails in "
        f"{printed_fails} of {S_drift.size} cases; corrected '>= -n^T(A_s v + c_s)' fails in {corrected_fails} "
        "(erratum 5: the proof ends with a sign error, the statement holds)",
        samples=samples,
        errata=(5,) if ok else (),
    )


def numeric_checks(
    samples: int = 10_000, seed: int = 0, *, constant_scale: float = 1.0, tol: float = CHECK_EVAL_RTOL
) -> list[CheckResult]:
    """Run every randomized check on ``samples`` random systems.

    Parameters
    ----------
    samples : int
        Number of random systems (split over the (n, m) groups, n in 2..4, m in 1..4).
    seed : int
    constant_scale : float
        Multiplies the true constants before they reach the bounds; < 1 must produce FAILs.
    tol : float
        Relative slack for the float evaluation of the actual side.
    """
    groups = draw(samples, seed, constant_scale=constant_scale)
    N = sum(g.count for g in groups)
    cat = lambda fn: _cat(groups, fn)  # noqa: E731
    out = [
        _ratio_check("appendix_a_eps_A", "App. A, ||A2-A1|| <= eps_A", cat(lambda g: g.dA), cat(lambda g: g.eps_A), N,
                     "||A_s - A_r|| <= L_df d", cat(lambda g: g.mag_A), tol=tol),
        _ratio_check("appendix_a_eps_B", "App. A, ||B2-B1|| <= eps_B", cat(lambda g: g.dB), cat(lambda g: g.eps_B), N,
                     "||B_s - B_r|| <= L_g d", cat(lambda g: g.mag_B), tol=tol),
        _ratio_check("appendix_a_f_difference", "App. A, (eq2)+(eq1)", cat(lambda g: g.df),
                     cat(lambda g: g.A_r_norm * g.d + 0.5 * g.L_df * g.d**2), N,
                     "||f(x_s) - f(x_r)|| <= ||A_r|| d + L_df d^2/2", cat(lambda g: g.mag_f), tol=tol, errata=(3,)),
        _ratio_check("appendix_a_eps_c", "App. A, ||c2-c1|| <= eps_c", cat(lambda g: g.dc), cat(lambda g: g.eps_c), N,
                     "||c_s - c_r|| <= 2||A_r|| d + L_df d^2/2 + L_df d ||x_s||", cat(lambda g: g.mag_c),
                     tol=tol),
        _ratio_check("prop1_vertex_term_paper", "Prop. 1, eps_A||v|| + eps_c", cat(lambda g: g.vterm),
                     cat(lambda g: g.delta_paper), N, "||(A_s v + c_s) - (A_r v + c_r)|| <= eps_A ||v|| + eps_c",
                     cat(lambda g: g.mag_vterm), tol=tol),
        _ratio_check("erratum4_taylor_remainder", "docs/specification.md#erratum-4, ||R||", cat(lambda g: g.taylor),
                     cat(lambda g: 0.5 * g.L_df * g.d**2), N, "||f(x_s) - f(x_r) - A_r (x_s - x_r)|| <= L_df d^2/2",
                     cat(lambda g: g.mag_taylor), tol=tol, errata=(4,)),
        _ratio_check("erratum4_tight_delta", "docs/specification.md#erratum-4, delta(v)", cat(lambda g: g.vterm),
                     cat(lambda g: g.delta_tight), N, "||(A_s v + c_s) - (A_r v + c_r)|| <= L_df d^2/2 + L_df d ||v - x_s||",
                     cat(lambda g: g.mag_vterm), tol=tol, errata=(4,)),
    ]
    tight, paper = cat(lambda g: g.delta_tight), cat(lambda g: g.delta_paper)
    r = _ratio_check("erratum4_tight_le_paper", "docs/specification.md#erratum-4, tight <= paper", tight, paper, N,
                     "delta_tight(v) <= eps_A ||v|| + eps_c", np.zeros_like(tight), tol=tol, errata=(4,))
    med = float(np.median(tight / paper))
    out.append(CheckResult(**{**r.__dict__, "detail": r.detail + f"; median tight/paper = {med:.3g}"}))
    out.append(
        _ratio_check("nonlinear_margin", "docs/specification.md#soundness-levels, rho", cat(lambda g: g.margin_actual),
                     cat(lambda g: g.margin_bound), N,
                     "||f(x)+g(x)u - (A x + B u + c)|| <= L_df R^2/2 + L_g R ||u||max",
                     cat(lambda g: g.mag_margin), tol=tol)
    )
    for kind in ("paper", "tight"):
        out.append(_implication_check(groups, N, kind, 1, tol))
        out.append(_implication_check(groups, N, kind, 2, tol))
    out.append(_proof_sign_finding(groups, N, tol))
    return out
