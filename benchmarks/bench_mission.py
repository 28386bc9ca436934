"""Wall time of the paper's whole mission on the ODE world (Algorithm 1 end to end).

Prints the batched mission's time (best of ``--repeat``) and the same mission with the naive
LP backend (one Clarabel call per vertex LP) measured in the same run, with the ratio, plus
the simulated time and where the wall time goes (identification, graph update, segments).

    PYTHONPATH=. python benchmarks/bench_mission.py [--repeat 3] [--no-naive] [--planner paper|cautious|recoverable]
"""

from __future__ import annotations

import argparse
import time

from prts_verify.envs.ode_world import ODEWorld
from prts_verify.planning import PlannerConfig, run_mission
from prts_verify.problems import builtin_problem


def one(problem, system, **kw):
    env = ODEWorld(system, domain=([-10, -10], [10, 10]))
    t0 = time.perf_counter()
    res = run_mission(problem, env, PlannerConfig.from_problem(problem, ground_truth=False, **kw))
    return time.perf_counter() - t0, res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-naive", action="store_true", help="skip the (slow) naive-backend baseline")
    ap.add_argument("--planner", default=None, help="planner of the mission (default: the configured default)")
    ap.add_argument("--soundness", default=None, help="pwa or nonlinear (default: the problem's)")
    args = ap.parse_args()
    problem = builtin_problem("paper")
    system = problem.system()
    kw = {k: v for k, v in (("planner", args.planner), ("soundness", args.soundness)) if v is not None}
    runs = [one(problem, system, **kw) for _ in range(args.repeat)]
    best, res = min(runs, key=lambda r: r[0])
    log = res.log
    upd = sum(it.timings["identify_and_update"] for it in log.iterations)
    ident = sum(r.diagnostics["seconds"] for r in log.identifications)
    print(f"paper mission, ODE world, planner={log.planner}, bounds={log.config['bounds']}, "
          f"soundness={log.config['soundness']}: status {res.status}, {len(log.cells)} cells, "
          f"{len(log.identifications)} identifications, simulated {log.sim_time:.1f} s")
    print(f"  batched   : best {best:.2f} s of {args.repeat} (identification {ident:.2f} s, identify+update {upd:.2f} s)")
    print(f"  real-time factor: {log.sim_time / best:.1f}x")
    if not args.no_naive:
        t_naive, res_n = one(problem, system, lp_backend="clarabel", **kw)
        print(f"  naive LP  : {t_naive:.2f} s (status {res_n.status})")
        print(f"  ratio naive / batched: {t_naive / best:.1f}x")


if __name__ == "__main__":
    main()
