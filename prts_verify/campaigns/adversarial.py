"""The adversarial-scale case family of the soundness campaign, with an exact oracle.

Why
---
Float linearizations lose accuracy with the size of the coordinates (:math:`c = f(x_e) - A x_e`
cancels), and exact ties (a vertex row that is exactly zero) sit on the boundary between
CERTAIN and ABSENT. The random family of :mod:`prts_verify.campaigns.campaign` never goes there.
This family does, on purpose:

* coordinates up to :math:`10^{10}` (offsets of either sign), cell widths down to :math:`10^{-6}`
  (also non-dyadic widths such as 1/3 and 2/7, so vertices and centres are not floats);
* polynomial systems with rational coefficients, written so that their float evaluation
  cancels: :math:`f(x) = F (x - o) + k + q (x_1 - o_1)^2 e_1` expanded around the origin,
  :math:`g(x) = G_0 + s (x_1 - o_1) e_i e_j^\\top`, with exact constants
  :math:`L_{df} = 2|q|` and :math:`L_g = |s|` (both often 0, or tiny);
* exact ties: the drift constant is chosen so that a drift row vanishes at a grid vertex.

Every verdict -- the ground truth, the own-model classification at both soundness levels, and
Prop. 1-2 from every adjacent reference at every (bounds, soundness) setting -- is compared
with the :func:`exact_edge_exists` oracle: the exact linearization at the exact cell centre
(computed here from the rational coefficients, no sympy, no float), and the vertex conditions
decided in rational arithmetic by clipping the control box with each half-plane (Sutherland--
Hodgman on exact polygons; an interval for ``m = 1``). The oracle imports nothing from the
reach layer. A CERTAIN verdict whose edge the oracle refutes, or an ABSENT verdict whose edge
it confirms, is a violation. At the nonlinear level a CERTAIN verdict implies the edge of the
exact linearization (with the margin 0), which is what is checked.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

__all__ = ["AdversarialSystem", "draw_adversarial", "exact_edge_exists", "run_adversarial_case"]

Q = Fraction
_OFFSETS = (0, 1, -1, 10**3, 10**6, -(10**6), 10**8, -(10**8), 10**10, -(10**10))
_WIDTHS = (Q(1), Q(1, 3), Q(2, 7), Q(1, 1000), Q(1, 10**6))


@dataclass(frozen=True)
class AdversarialSystem:
    """``f(x) = F (x - o) + k + q (x_1 - o_1)^2 e_1``, ``g(x) = G0 + s (x_1 - o_1) E_ij`` (rational)."""

    o: tuple[Q, Q]
    F: tuple[tuple[Q, Q], tuple[Q, Q]]
    k: tuple[Q, Q]
    q: Q
    G0: tuple[tuple[Q, ...], ...]
    s: Q
    sij: tuple[int, int]

    @property
    def m(self) -> int:
        """Number of controls."""
        return len(self.G0[0])

    @property
    def L_df(self) -> Q:
        """The exact Lipschitz constant of grad f: 2|q|."""
        return 2 * abs(self.q)

    @property
    def L_g(self) -> Q:
        """The exact Lipschitz constant of g: |s|."""
        return abs(self.s)

    def exact_linearization(self, x: tuple[Q, Q]) -> tuple[list[list[Q]], list[list[Q]], list[Q]]:
        """Exact ``(A, B, c)`` at ``x``: :math:`A = F + 2 q (x_1 - o_1) e_1 e_1^T`, ``B = g(x)``,
        ``c = f(x) - A x``."""
        d = [x[0] - self.o[0], x[1] - self.o[1]]
        A = [list(self.F[0]), list(self.F[1])]
        A[0][0] += 2 * self.q * d[0]
        B = [list(r) for r in self.G0]
        B[self.sij[0]][self.sij[1]] += self.s * d[0]
        fx = [self.F[i][0] * d[0] + self.F[i][1] * d[1] + self.k[i] for i in range(2)]
        fx[0] += self.q * d[0] ** 2
        c = [fx[i] - A[i][0] * x[0] - A[i][1] * x[1] for i in range(2)]
        return A, B, c

    def sympy_system(self) -> Any:
        """The same system as a :class:`~prts_verify.dynamics.system.ControlAffineSystem`,
        expanded around the origin (so its float evaluation cancels at large offsets)."""
        import sympy as sp

        from prts_verify.dynamics.system import ControlAffineSystem

        def R(v: Q) -> sp.Rational:
            return sp.Rational(v.numerator, v.denominator)

        x1, x2 = sp.symbols("x1 x2")
        us = sp.symbols(f"u1:{self.m + 1}")
        X = [x1 - R(self.o[0]), x2 - R(self.o[1])]
        f = [sp.expand(R(self.F[i][0]) * X[0] + R(self.F[i][1]) * X[1] + R(self.k[i])) for i in range(2)]
        f[0] = sp.expand(f[0] + R(self.q) * X[0] ** 2)
        g = [[R(v) for v in row] for row in self.G0]
        g[self.sij[0]][self.sij[1]] = sp.expand(g[self.sij[0]][self.sij[1]] + R(self.s) * X[0])
        return ControlAffineSystem([x1, x2], list(us), f, g, name="adversarial")


def _small(rng: np.random.Generator, den: int = 9) -> Q:
    return Q(int(rng.integers(-den, den + 1)), int(rng.integers(1, den + 1)))


def draw_adversarial(rng: np.random.Generator) -> tuple[AdversarialSystem, tuple[Q, Q], Q, tuple[int, int], Any]:
    """One adversarial case: ``(system, grid lower corner, width, shape, P_u box)``.

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of every random choice of the case.
    """
    o = (Q(int(rng.choice(_OFFSETS))), Q(int(rng.choice(_OFFSETS))))
    h = _WIDTHS[int(rng.integers(len(_WIDTHS)))]
    shape = (int(rng.integers(3, 5)), int(rng.integers(3, 5)))
    m = int(rng.choice([1, 2], p=[0.5, 0.5]))
    F = ((_small(rng), _small(rng)), (_small(rng), _small(rng)))
    q = [Q(0), Q(0), Q(1, 10**12), Q(-1, 10**6), Q(1, 3)][int(rng.integers(5))]
    s = [Q(0), Q(0), Q(1, 10**9), Q(-1, 100)][int(rng.integers(4))]
    G0 = tuple(tuple(_small(rng, 4) for _ in range(m)) for _ in range(2))
    if m == 1:
        G0 = ((G0[0][0] / 4,), (Q(1) + abs(G0[1][0]),))
    else:
        G0 = ((Q(1) + abs(G0[0][0]), G0[0][1] / 4), (G0[1][0] / 4, Q(1) + abs(G0[1][1])))
    sij = (int(rng.integers(2)), int(rng.integers(m)))
    lo = o
    k = [_small(rng) * h, _small(rng) * h]
    if rng.random() < 0.6:
        # an exact tie: the drift row `row` vanishes at a grid vertex
        row = int(rng.integers(2))
        vi, vj = int(rng.integers(shape[0] + 1)), int(rng.integers(shape[1] + 1))
        d = (vi * h, vj * h)
        val = F[row][0] * d[0] + F[row][1] * d[1] + (q * d[0] ** 2 if row == 0 else 0)
        k[row] = -val
    sysm = AdversarialSystem(o, F, (k[0], k[1]), q, G0, s, sij)
    ub = tuple(Q(1) if rng.random() < 0.8 else Q(int(rng.integers(1, 4)), 2) for _ in range(m))
    lb = tuple(-x if rng.random() < 0.8 else Q(-1, 4) for x in ub)
    return sysm, lo, h, shape, (lb, ub)


# ----------------------------------------------------------------------------- exact oracle
def _clip(poly: list[tuple[Q, Q]], a: tuple[Q, Q], b: Q) -> list[tuple[Q, Q]]:
    """Exact Sutherland--Hodgman clip of a convex polygon by ``a . u <= b``."""
    out: list[tuple[Q, Q]] = []
    N = len(poly)
    for i in range(N):
        P, R = poly[i], poly[(i + 1) % N]
        fp = a[0] * P[0] + a[1] * P[1] - b
        fr = a[0] * R[0] + a[1] * R[1] - b
        if fp <= 0:
            out.append(P)
        if (fp < 0 < fr) or (fr < 0 < fp):
            t = fp / (fp - fr)
            out.append((P[0] + t * (R[0] - P[0]), P[1] + t * (R[1] - P[1])))
    return out


def _max_over(a: list[Q], r: Q, rows: list[tuple[list[Q], Q]], lb: tuple[Q, ...], ub: tuple[Q, ...]) -> Q | None:
    """Exact ``max a.u + r`` over ``{lb <= u <= ub, g.u <= h for (g, h) in rows}`` (None if empty)."""
    if len(lb) == 1:
        lo, hi = lb[0], ub[0]
        for g, h in rows:
            if g[0] > 0:
                hi = min(hi, h / g[0])
            elif g[0] < 0:
                lo = max(lo, h / g[0])
            elif h < 0:
                return None
        if lo > hi:
            return None
        return max(a[0] * lo, a[0] * hi) + r
    poly = [(lb[0], lb[1]), (ub[0], lb[1]), (ub[0], ub[1]), (lb[0], ub[1])]
    for g, h in rows:
        if g[0] == 0 and g[1] == 0:
            if h < 0:
                return None
            continue
        poly = _clip(poly, (g[0], g[1]), h)
        if not poly:
            return None
    return max(a[0] * p[0] + a[1] * p[1] for p in poly) + r


def exact_edge_exists(A: list[list[Q]], B: list[list[Q]], c: list[Q], lo: tuple[Q, Q], hi: tuple[Q, Q],
                      axis: int, sign: int, lb: tuple[Q, ...], ub: tuple[Q, ...]) -> bool:
    """Whether the box ``[lo, hi]`` has a vertex-control certificate for its exit through the facet
    ``x_axis = (hi if sign > 0 else lo)`` under ``xdot = A x + B u + c`` with ``lb <= u <= ub``.

    Parameters
    ----------
    axis : int
        Coordinate ``k`` of the exit facet ``x_k = const``; ``sign`` picks its side.
    """
    m = len(lb)
    for v0 in (lo[0], hi[0]):
        for v1 in (lo[1], hi[1]):
            v = (v0, v1)
            drift = [A[i][0] * v[0] + A[i][1] * v[1] + c[i] for i in range(2)]
            a = [sign * B[axis][l] for l in range(m)]
            r = sign * drift[axis]
            rows = []
            for ax in range(2):
                for sg, bound in ((-1, lo[ax]), (1, hi[ax])):
                    if v[ax] == bound and (ax, sg) != (axis, sign):
                        rows.append(([sg * B[ax][l] for l in range(m)], -sg * drift[ax]))
            best = _max_over(a, r, rows, lb, ub)
            if best is None or not best > 0:
                return False
    return True


# ----------------------------------------------------------------------------- one case
def run_adversarial_case(settings: Any, j: int, k: int) -> dict[str, Any]:
    """Case ``k`` of adversarial system ``j``: every verdict against :func:`exact_edge_exists`
    (same output shape as :func:`prts_verify.campaigns.campaign.run_case`).

    Parameters
    ----------
    settings : CampaignSettings
        The campaign's settings (seed, tolerances, checks).
    j, k : int
        System and case indices (the case depends only on ``(seed, j, k)``).
    """
    from prts_verify.graph import EdgeClass
    from prts_verify.partition import GridPartition
    from prts_verify.reach import ControlSet, classify_edges, ground_truth, predict_edges

    rng = np.random.default_rng(np.random.SeedSequence([settings.seed, j, k, 0xAD]))
    sysm, lo, h, shape, (lb, ub) = draw_adversarial(rng)
    part = GridPartition(list(lo), [lo[0] + shape[0] * h, lo[1] + shape[1] * h], list(shape))
    U = ControlSet.box(list(lb), list(ub))
    system = sysm.sympy_system()
    L_df, L_g = float(sysm.L_df), float(sysm.L_g)
    # float constants must not be below the exact ones (they are rounded up by one ulp)
    L_df = L_df if Q(L_df) >= sysm.L_df else float(np.nextafter(L_df, np.inf))
    L_g = L_g if Q(L_g) >= sysm.L_g else float(np.nextafter(L_g, np.inf))
    truth: dict[tuple, bool] = {}

    def exists(s: tuple[int, int], t: tuple[int, int]) -> bool:
        if (s, t) not in truth:
            clo = (lo[0] + s[0] * h, lo[1] + s[1] * h)
            chi = (clo[0] + h, clo[1] + h)
            xe = ((clo[0] + chi[0]) / 2, (clo[1] + chi[1]) / 2)
            A, B, c = sysm.exact_linearization(xe)
            axis = 0 if s[0] != t[0] else 1
            sign = 1 if t[axis] > s[axis] else -1
            truth[(s, t)] = exact_edge_exists(A, B, c, clo, chi, axis, sign, lb, ub)
        return truth[(s, t)]

    counts: dict[str, dict[str, int]] = {}
    checks = {"adversarial_checked": 0, "adversarial_uncertain": 0}
    violations: list[dict[str, Any]] = []
    desc = {"system": repr(sysm), "lower": [str(x) for x in lo], "width": str(h), "shape": list(shape),
            "P_u": {"lower": [str(x) for x in lb], "upper": [str(x) for x in ub]}}

    def check(setting: str, verdicts: dict, edge_of: Any) -> None:
        cnt = counts.setdefault(setting, {c.value: 0 for c in EdgeClass})
        for key, v in verdicts.items():
            cnt[v.edge_class.value] += 1
            if v.edge_class is EdgeClass.UNCERTAIN:
                checks["adversarial_uncertain"] += 1
                continue
            checks["adversarial_checked"] += 1
            s, t = edge_of(key)
            if (v.edge_class is EdgeClass.CERTAIN) != exists(s, t):
                violations.append({
                    "kind": f"adversarial_{v.edge_class.value}_vs_exact", "seed": settings.seed, "system": j,
                    "case": k, "bounds": setting.split("/")[0], "soundness": setting.split("/")[-1],
                    "source": {"id": list(s)}, "target": list(t), "facet": v.facet, "verdict": v.edge_class.value,
                    "reason": v.reason, "detail": desc, "key": [list(x) for x in key],
                })

    gt = ground_truth(part, system, U)
    check("truth/own/pwa", gt.verdicts, lambda kk: kk)
    if "nonlinear" in settings.soundness:
        own_nl = classify_edges(part, gt.models, U, soundness="nonlinear", L_df=L_df, L_g=L_g)
        check("truth/own/nonlinear", own_nl, lambda kk: kk)
    pairs = [(r, s) for r in part.cells for _i, s in sorted(part.neighbors(r).items())]
    for bounds in settings.bounds:
        for sound in settings.soundness:
            V = predict_edges(part, pairs, gt.models, U, L_df=L_df, L_g=L_g, bounds=bounds, soundness=sound)
            check(f"adversarial/{bounds}/{sound}", V, lambda kk: (kk[1], kk[2]))
    return {"system": j, "case": k, "counts": counts, "checks": checks, "violations": violations}
