"""Checks on the paper's example (Sec. V): its stated Lipschitz constants and the Appendix A
bounds on its 20 x 20 grid."""

from __future__ import annotations

import numpy as np
import sympy as sp

from proofs_check.core import CheckKind, CheckResult, Status
from prts_verify.bounds import difference_bound
from prts_verify.dynamics.lipschitz import rigorous_lipschitz, sampled_lipschitz
from prts_verify.dynamics.system import ControlAffineSystem
from prts_verify.numeric import CHECK_CANCEL_TOL, CHECK_EVAL_RTOL

__all__ = ["paper_system", "check_paper_constants", "check_paper_grid_bounds", "PAPER_L_DF", "PAPER_L_G"]

PAPER_L_DF = 0.03
PAPER_L_G = 0.03
PAPER_LOWER = np.array([-10.0, -10.0])
PAPER_UPPER = np.array([10.0, 10.0])


def paper_system() -> ControlAffineSystem:
    """The paper's f, g (Sec. V) with exact rational coefficients."""
    x1, x2, u1, u2 = sp.symbols("x1 x2 u1 u2", real=True)
    R = sp.Rational
    f = [
        -R(1, 2) * sp.sin(R(1, 10) * x1 - R(1, 5) * x2) - R(9, 2),
        -R(1, 5) * sp.sin(R(3, 10) * x1 - R(1, 10) * x2) - R(9, 2),
    ]
    g = [[1 + R(1, 50) * x1, R(1, 50) * x2], [-R(1, 50) * x1, 1 - R(1, 50) * x2]]
    return ControlAffineSystem([x1, x2], [u1, u2], f, g, name="paper")


def check_paper_constants(*, samples: int = 20_000, seed: int = 0) -> CheckResult:
    """Are L_df = L_g = 0.03 valid for the paper's f, g on [-10, 10]^2?"""
    system = paper_system()
    s_df, s_g = sampled_lipschitz(system, PAPER_LOWER, PAPER_UPPER, samples=samples, seed=seed)
    r_df, r_g = rigorous_lipschitz(system, PAPER_LOWER, PAPER_UPPER)
    proven = PAPER_L_DF >= r_df and PAPER_L_G >= r_g
    refuted = PAPER_L_DF < s_df * (1 - CHECK_EVAL_RTOL) or PAPER_L_G < s_g * (1 - CHECK_EVAL_RTOL)
    verdict = "valid (proved)" if proven else ("NOT valid (refuted by sampling)" if refuted else "not proved")
    return CheckResult(
        name="paper_example_lipschitz",
        lemma="Sec. V, L_df = L_g = 0.03",
        kind=CheckKind.FINDING,
        status=Status.PASS if proven else Status.FAIL,
        detail=f"stated 0.03/0.03 {verdict}: L_df sampled >= {s_df:.6g}, rigorous <= {r_df:.6g}; "
        f"L_g sampled >= {s_g:.6g}, rigorous <= {r_g:.6g} (exact L_g = 0.02*sqrt(2) = {0.02 * np.sqrt(2):.6g})",
        samples=samples,
        worst_ratio=max(r_df / PAPER_L_DF, r_g / PAPER_L_G),
    )


def check_paper_grid_bounds(*, tol: float = CHECK_EVAL_RTOL) -> CheckResult:
    """Every neighbouring pair of the 20 x 20 grid: the true differences of the centre
    linearizations against eps_A, eps_B, eps_c and delta(v) (paper and tight) at the
    source's four vertices, with the stated constants."""
    system = paper_system()
    centres = -9.5 + np.arange(20.0)
    worst = 0.0
    fails = 0
    cases = 0
    sizes: dict[str, list[float]] = {"paper": [], "tight": [], "eps_B": [], "eps_c": []}
    corner = {"paper": [], "tight": []}
    for i in range(20):
        for j in range(20):
            x_r = np.array([centres[i], centres[j]])
            lin_r = system.linearize(x_r)
            for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                if not (0 <= i + di < 20 and 0 <= j + dj < 20):
                    continue
                x_s = np.array([centres[i + di], centres[j + dj]])
                lin_s = system.linearize(x_s)
                V = x_s + 0.5 * np.array([[-1, -1], [1, -1], [-1, 1], [1, 1]])
                term = np.linalg.norm((V @ lin_s.A.T + lin_s.c) - (V @ lin_r.A.T + lin_r.c), axis=1)
                mag = CHECK_CANCEL_TOL * (np.abs(V @ lin_s.A.T + lin_s.c).sum(1) + 100.0)
                for kind in ("paper", "tight"):
                    b = difference_bound(x_r, x_s, lin_r.A, PAPER_L_DF, PAPER_L_G, bounds=kind)
                    delta = b.delta(V)
                    fails += int(np.sum(term > delta * (1 + tol) + mag))
                    worst = max(worst, float(np.max(term / delta)))
                    sizes[kind].extend(delta.tolist())
                    if min(abs(x_s[0]), abs(x_s[1])) > 8:
                        corner[kind].extend(delta.tolist())
                fails += int(np.linalg.norm(lin_s.A - lin_r.A, 2) > b.eps_A * (1 + tol))
                fails += int(np.linalg.norm(lin_s.B - lin_r.B, 2) > b.eps_B * (1 + tol))
                fails += int(np.linalg.norm(lin_s.c - lin_r.c) > b.eps_c * (1 + tol))
                sizes["eps_B"].append(b.eps_B)
                sizes["eps_c"].append(b.eps_c)
                cases += 1
    med = {k: float(np.median(v)) for k, v in sizes.items()}
    return CheckResult(
        name="paper_example_grid_bounds",
        lemma="App. A on Sec. V's 20x20 grid",
        kind=CheckKind.NUMERIC,
        status=Status.PASS if fails == 0 else Status.FAIL,
        detail=f"{cases} neighbouring pairs (d = 1), 4 vertices each: {fails} violations; median delta(v) "
        f"paper {med['paper']:.4g} vs tight {med['tight']:.4g} (near the corners, |x1|, |x2| > 8: paper "
        f"{np.median(corner['paper']):.4g}, tight {np.median(corner['tight']):.4g}); eps_B = {med['eps_B']:.4g}, "
        f"median eps_c = {med['eps_c']:.4g}",
        samples=cases,
        worst_ratio=worst,
    )
