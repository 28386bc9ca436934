"""Scale benchmark: cells vs time for the ground truth and for predict, with peak memory.

Sizes: 2-D 10x10 .. 100x100, 3-D 10^3 and 20^3, 4-D 8^4, on random control-affine systems of
the right dimension (``random_system_batch``, m = 2) with P_u = [-3, 3]^m, on a box of about
[-5, 5]^n whose cell width is a power of two. Every measurement
runs in a fresh process (``multiprocessing`` spawn), so the peak RSS (``ru_maxrss``) is that
size's own. The naive baseline (one Clarabel call per vertex LP, every answer certified the
same way) runs on the smallest size for the ratio. ``predict`` = Prop. 1-2 for every
(reference, adjacent source) pair (``predict_all`` with the ground truth reused), skipped when
the previous size's rate says it would exceed ``--budget`` seconds.

    PYTHONPATH=. python benchmarks/bench_scale.py [--budget 120] [--sizes 2d,3d,4d]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import queue
import resource
import time

SIZES = {"2d": [(10, 10), (20, 20), (50, 50), (100, 100)], "3d": [(10,) * 3, (20,) * 3], "4d": [(8,) * 4]}


def _setup(shape):
    import numpy as np

    from prts_verify.campaigns.sampling import _BatchMember
    from prts_verify.dynamics.random_systems import random_system_batch
    from prts_verify.partition import GridPartition
    from prts_verify.reach import ControlSet

    n = len(shape)
    rng = np.random.default_rng(np.random.SeedSequence([2026, n]))
    batch = random_system_batch(rng, 1, n, 2)
    # Cell widths are powers of two so the vertices are floats exactly (the rigorous float path);
    # a width like 0.2 sends every row to the exact Fraction path (~140x slower at 50x50).
    h = 2.0 ** round(np.log2(10.0 / shape[0]))
    G = GridPartition([-shape[0] * h / 2] * n, [shape[0] * h / 2] * n, list(shape))
    return _BatchMember(batch), float(batch.L_df[0]), float(batch.L_g[0]), G, ControlSet.box([-3, -3], [3, 3])


def _measure(kind, shape, q):
    from prts_verify.reach import classify_edges, ground_truth, predict_all

    system, L_df, L_g, G, U = _setup(shape)
    out = {"kind": kind, "shape": list(shape), "cells": len(G.cells)}
    t = time.perf_counter()
    if kind == "ground_truth":
        gt = ground_truth(G, system, U)
        out["edges"] = len(gt.verdicts)
        out["existing"] = len(gt.existing)
    elif kind == "naive":
        models = {c: system.linearize(G.center_float(c)) for c in G.cells}
        t = time.perf_counter()
        v = classify_edges(G, models, U, backend="clarabel")
        out["edges"] = len(v)
    else:
        gt = ground_truth(G, system, U)
        t = time.perf_counter()
        rep = predict_all(G, system, U, L_df, L_g, bounds="tight", truth=gt)
        j = rep.to_json()
        out["edges"] = j["classifications"]
        out["decided"] = j["certain"] + j["absent"]
        out["unsound"] = j["unsound"]
    out["seconds"] = time.perf_counter() - t
    out["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    q.put(out)


def run(kind, shape):
    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    p = ctx.Process(target=_measure, args=(kind, shape, q))
    p.start()
    while True:  # a child that dies (an exception) must not leave the parent waiting forever
        try:
            res = q.get(timeout=2.0)
            break
        except queue.Empty:
            if not p.is_alive():
                raise RuntimeError(f"{kind} {shape}: the measuring process died (exit code {p.exitcode})") from None
    p.join()
    return res


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--budget", type=float, default=120.0, help="skip a predict size estimated above this (s)")
    ap.add_argument("--sizes", default="2d,3d,4d")
    args = ap.parse_args()
    print(f"load average at start: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    naive = run("naive", SIZES["2d"][0])
    print(f"{'size':>12s} {'cells':>7s} {'edges':>7s} {'ground truth s':>15s} {'GT MB':>7s} "
          f"{'predict verdicts':>16s} {'predict s':>10s} {'pred MB':>8s} {'decided':>8s} {'unsound':>8s}")
    rate = None
    first = True
    for dim in args.sizes.split(","):
        for shape in SIZES[dim]:
            gt = run("ground_truth", shape)
            est = None if rate is None else rate * gt["cells"] * len(shape) ** 2  # pairs x facets
            if est is not None and est > args.budget:
                pr = None
            else:
                pr = run("predict", shape)
                rate = pr["seconds"] / (pr["cells"] * len(shape) ** 2)
            size = "x".join(map(str, shape))
            ptxt = (f"{pr['edges']:16d} {pr['seconds']:10.2f} {pr['peak_rss_mb']:8.0f} "
                    f"{pr['decided'] / max(1, pr['edges']):8.1%} {pr['unsound']:8d}" if pr else
                    f"{'skipped':>16s} {f'(est. {est:.0f} s)':>10s}")
            print(f"{size:>12s} {gt['cells']:7d} {gt['edges']:7d} {gt['seconds']:15.3f} {gt['peak_rss_mb']:7.0f} "
                  + ptxt, flush=True)
            if first and list(shape) == naive["shape"]:
                print(f"{'':>12s} naive baseline (clarabel per vertex LP) on {size}: {naive['seconds']:.2f} s, "
                      f"ratio {naive['seconds'] / gt['seconds']:.0f}x", flush=True)
            first = False


if __name__ == "__main__":
    main()
