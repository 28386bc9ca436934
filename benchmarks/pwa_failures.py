"""How often CERTAIN edges at soundness="pwa" fail on the TRUE nonlinear paper system (erratum 11, docs/specification.md#erratum-11).

For CERTAIN edges of the paper's ground truth (centre linearizations, ``soundness="pwa"``) the
piecewise-affine law of the certificate is run on the true ``f(x) + g(x) u`` from random starts
in the cell (scipy ``solve_ivp`` with facet events, tight tolerances). An edge *fails* from a
start when the state leaves through another facet, or does not reach the exit facet within
``T0`` (the model's time bound). Reported, never asserted -- a finding about the paper's
guarantee, binned by the edge's margin ``c1`` (the rigorous slack lower bound), for the
classification controls and for the balanced controls of :mod:`prts_verify.reach.robust`.

    PYTHONPATH=. python benchmarks/pwa_failures.py [--edges 150] [--starts 4] [--seed 0]
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.integrate import solve_ivp

from benchmarks.bench_reach import paper_system
from prts_verify.graph import EdgeClass
from prts_verify.numeric import SIM_ATOL, SIM_RTOL
from prts_verify.partition import GridPartition
from prts_verify.reach import ControlSet, ground_truth, synthesize_feedback, time_bound
from prts_verify.reach.robust import balanced_verdict


def run_edge(system, P, v, x0s) -> list[str]:
    """Outcome per start: "ok", "side facet", "late" (beyond T0) or "stuck"."""
    Af, bf = P.A_float, P.b_float
    law = synthesize_feedback(v.certificate)
    T0 = time_bound(v)
    events = []
    for i in range(len(bf)):
        def ev(_t, x, i=i):
            return Af[i] @ x - bf[i]
        ev.terminal = True
        ev.direction = 1
        events.append(ev)
    out = []
    for x0 in x0s:
        sol = solve_ivp(lambda _t, x: system.velocity(x, law(x)), (0.0, 2.0 * T0 + 1e-6), x0, events=events,
                        rtol=SIM_RTOL, atol=SIM_ATOL)
        hit = [(float(te[0]), i) for i, te in enumerate(sol.t_events) if len(te)]
        if not hit:
            out.append("stuck")
            continue
        t_hit, i_hit = min(hit)
        out.append("side facet" if i_hit != v.facet else ("late" if t_hit > T0 else "ok"))
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--edges", type=int, default=150)
    ap.add_argument("--starts", type=int, default=4)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    system = paper_system()
    G = GridPartition([-10, -10], [10, 10], [20, 20])
    U = ControlSet.box([-5, -5], [5, 5])
    gt = ground_truth(G, system, U, name="paper")
    certain = [v for v in gt.verdicts.values() if v.edge_class is EdgeClass.CERTAIN]
    rng = np.random.default_rng(args.seed)
    pick = [certain[k] for k in rng.choice(len(certain), min(args.edges, len(certain)), replace=False)]
    margins = np.array([v.slack_lower for v in pick])
    edges_q = np.quantile(margins, [0.0, 0.25, 0.5, 0.75, 1.0])
    print(f"{len(certain)} CERTAIN edges at soundness=pwa; sampled {len(pick)}, {args.starts} random starts each")
    for label, pre in (("classification controls", lambda v: v), ("balanced controls", balanced_verdict)):
        rows = []
        for v in pick:
            w = pre(v)
            P = G.cell(v.source)
            lo, hi = P.vertices_float.min(axis=0), P.vertices_float.max(axis=0)
            res = run_edge(system, P, w, rng.uniform(lo, hi, (args.starts, 2)))
            rows.append((v.slack_lower, res))
        print(f"\n{label}:")
        print(f"  {'margin c1 bin':>22s} {'edges':>6s} {'edges failing':>14s} {'starts failing':>15s} "
              f"{'side facet':>11s} {'late':>5s} {'stuck':>6s}")
        for b in range(4):
            lo_b, hi_b = edges_q[b], edges_q[b + 1]
            sel = [r for c1, r in rows if lo_b <= c1 <= hi_b and (b == 3 or c1 < hi_b)]
            if not sel:
                continue
            flat = [o for r in sel for o in r]
            fail_e = sum(any(o != "ok" for o in r) for r in sel)
            print(f"  [{lo_b:8.4f}, {hi_b:8.4f}] {len(sel):6d} {fail_e:8d} ({fail_e / len(sel):4.0%}) "
                  f"{sum(o != 'ok' for o in flat):8d} ({sum(o != 'ok' for o in flat) / len(flat):4.0%}) "
                  f"{flat.count('side facet'):11d} {flat.count('late'):5d} {flat.count('stuck'):6d}")
        allf = [o for _c, r in rows for o in r]
        print(f"  total: {sum(any(o != 'ok' for o in r) for _c, r in rows)} of {len(rows)} edges fail from some start; "
              f"{sum(o != 'ok' for o in allf)} of {len(allf)} runs")


if __name__ == "__main__":
    main()
