"""Campaign throughput: verdicts/s and trajectories/s per dimension and soundness level,
in-process and on a Dask LocalCluster (the same seed gives the same result; checked here).

    PYTHONPATH=. python benchmarks/bench_campaign.py [--systems 8] [--workers 2]
"""

from __future__ import annotations

import argparse
import os

from prts_verify.campaigns import run_soundness_campaign


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--systems", type=int, default=8)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    print(f"load average at start: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print(f"{'dims':>5s} {'soundness':>10s} {'verdicts':>9s} {'decided':>8s} {'traj':>6s} {'s':>7s} "
          f"{'verdicts/s':>11s} {'traj/s':>7s} {'violations':>10s}")
    for dims in ((2,), (3,), (4,)):
        for sound in ("pwa", "nonlinear"):
            r = run_soundness_campaign(args.systems, 2, seed=99, dims=dims, soundness=(sound,), progress=False,
                                       problems=())
            j = r.to_json()
            print(f"{dims[0]:>5d} {sound:>10s} {j['total_verdicts']:9d} {j['decided_fraction']:8.1%} "
                  f"{j['checks']['trajectories']:6d} {r.wall_time:7.1f} {j['throughput']['verdicts_per_s']:11.0f} "
                  f"{j['throughput']['trajectories_per_s']:7.1f} {j['violations']:10d}", flush=True)
    # the pwa 2-D soundness campaign at the settings of docs/campaigns.md (target: 10^6 in 10 min)
    r = run_soundness_campaign(args.systems * 4, 4, seed=2026, dims=(2,), bounds=("paper", "tight"), soundness=("pwa",),
                               pairs=48, chunk_size=5, workers=args.workers, progress=False)
    print(f"pwa 2-D campaign, {args.workers} workers: {r.total_verdicts} verdicts, {r.wall_time:.1f} s, "
          f"{r.total_verdicts / r.wall_time:.0f} verdicts/s total, {r.total_verdicts / r.compute_time:.0f} per busy "
          f"core, 10^6 in {1e6 / (r.total_verdicts / r.wall_time) / 60:.1f} min", flush=True)
    ref = run_soundness_campaign(args.systems, 2, seed=7, dims=(2,), progress=False, problems=())
    par = run_soundness_campaign(args.systems, 2, seed=7, dims=(2,), progress=False, problems=(), workers=args.workers)
    same = ref.deterministic_json() == par.deterministic_json()
    print(f"2-D mixed: in-process {ref.wall_time:.1f} s, LocalCluster({args.workers}) {par.wall_time:.1f} s, "
          f"speed-up {ref.wall_time / par.wall_time:.2f}x, identical results: {same}")


if __name__ == "__main__":
    main()
