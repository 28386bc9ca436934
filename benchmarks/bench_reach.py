"""Benchmark of the reach layer on the paper's example (20x20 grid, P_u = [-5, 5]^2).

Prints, measured in the same run: the ground truth through the naive baseline (one Clarabel
call per vertex LP, every answer certified the same way) and through the batched enumeration
path, with the ratio; and predict for all (reference, adjacent source) pairs with both bounds.

    PYTHONPATH=. python benchmarks/bench_reach.py
"""

from __future__ import annotations

import time

import sympy as sp

from prts_verify.dynamics.system import ControlAffineSystem
from prts_verify.partition import GridPartition
from prts_verify.reach.conditions import ControlSet
from prts_verify.reach.decide import classify_edges, ground_truth
from prts_verify.reach.predict import predict_all


def paper_system() -> ControlAffineSystem:
    x1, x2, u1, u2 = sp.symbols("x1 x2 u1 u2")
    return ControlAffineSystem(
        [x1, x2], [u1, u2],
        [-0.5 * sp.sin(0.1 * x1 - 0.2 * x2) - 4.5, -0.2 * sp.sin(0.3 * x1 - 0.1 * x2) - 4.5],
        [[1 + 0.02 * x1, 0.02 * x2], [-0.02 * x1, 1 - 0.02 * x2]],
    )


def best_of(fn, k=5):
    best, out = float("inf"), None
    for _ in range(k):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def main() -> None:
    system = paper_system()
    G = GridPartition([-10, -10], [10, 10], [20, 20])
    U = ControlSet.box([-5, -5], [5, 5])
    models = {c: system.linearize(G.center_float(c)) for c in G.cells}
    t_fast, fast = best_of(lambda: classify_edges(G, models, U))
    t_naive, naive = best_of(lambda: classify_edges(G, models, U, backend="clarabel"), k=1)
    same = all(fast[k].edge_class is naive[k].edge_class for k in fast)
    print(f"ground truth (certification, models given): batched {t_fast * 1e3:.1f} ms, "
          f"naive clarabel-per-LP {t_naive * 1e3:.0f} ms, ratio {t_naive / t_fast:.0f}x, same classes: {same}")
    t_gt, gt = best_of(lambda: ground_truth(G, system, U), k=7)
    t_gtn, gtn = best_of(lambda: ground_truth(G, system, U, backend="clarabel"), k=1)
    same = sum(gt.verdicts[k].edge_class is gtn.verdicts[k].edge_class for k in gt.verdicts)
    print(f"ground truth incl. linearizing 400 cells: fast {t_gt * 1e3:.1f} ms, naive clarabel-per-LP "
          f"{t_gtn * 1e3:.0f} ms, ratio {t_gtn / t_gt:.0f}x; {gt.to_json()['existing_edges']} of "
          f"{len(gt.verdicts)} candidate edges exist; same class on {same}/{len(gt.verdicts)} "
          f"(the rest: naive solver inaccurate -> UNCERTAIN)")
    # h = 1/4 is a float: the rigorous float path applies (h = 1/5 would go to the exact checks, see docs)
    G100 = GridPartition([-12.5, -12.5], [12.5, 12.5], [100, 100])
    ground_truth(G100, system, U)  # builds the cell table once
    t100, g100 = best_of(lambda: ground_truth(G100, system, U), k=2)
    print(f"ground truth 100x100 grid on [-12.5, 12.5]^2 ({len(g100.verdicts)} edges): {t100 * 1e3:.0f} ms; {g100.counts()}")
    for bounds in ("paper", "tight"):
        for sound in ("pwa", "nonlinear"):
            t, rep = best_of(lambda b=bounds, s=sound: predict_all(G, system, U, 0.03, 0.03, bounds=b,
                                                                  soundness=s, truth=gt), k=3)
            j = rep.to_json()
            print(f"predict bounds={bounds:5s} soundness={sound:9s}: {t * 1e3:.0f} ms; {j['classifications']} "
                  f"classifications: certain {j['certain']} absent {j['absent']} uncertain {j['uncertain']} "
                  f"unsound {j['unsound']}; combined {j['combined']}")


if __name__ == "__main__":
    main()
