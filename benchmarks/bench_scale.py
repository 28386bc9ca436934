"""Scale benchmark: cells vs time for the ground truth and for predict, with peak memory.

Sizes: 2-D 10x10 .. 100x100, 3-D 10^3 and 20^3 (m = 2), 4-D 8^4 with m = 2 and m = 4, on random
control-affine systems of the right dimension (``random_system_batch``) with P_u = [-3, 3]^m, on
a box of about [-5, 5]^n whose cell width is a power of two. Every measurement runs in a fresh
process (``multiprocessing`` spawn), so the peak RSS (``ru_maxrss``) is that size's own.

The naive baseline (one Clarabel call per vertex LP, every answer certified the same way) is
measured in the same run: on the whole of the smallest size, and on every size with a target
(issue 16) on a random sample of its edges (ground truth) or (reference, source) pairs
(predict), scaled to all of them (``naive est.``; the sample is from the same problem). The
targets are printed with the measured time. ``predict`` = Prop. 1-2 for every (reference,
adjacent source) pair (``predict_all`` with the ground truth reused), skipped when the previous
size's rate says it would exceed ``--budget`` seconds.

    PYTHONPATH=. python benchmarks/bench_scale.py [--budget 120] [--sizes 2d,3d,4d,4d_m4] [--naive-sample 150] [--predict-m4]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import queue
import resource
import time

# (shape, m) per size group
SIZES = {
    "2d": [((10, 10), 2), ((20, 20), 2), ((50, 50), 2), ((100, 100), 2)],
    "3d": [((10,) * 3, 2), ((20,) * 3, 2)],
    "4d": [((8,) * 4, 2)],
    "4d_m4": [((8,) * 4, 4)],
}
#: issue 16 targets in seconds: (shape, m, kind) -> target
TARGETS = {((10,) * 3, 2, "predict"): 3.0, ((20,) * 3, 2, "ground_truth"): 3.0, ((8,) * 4, 4, "ground_truth"): 30.0}


def _setup(shape, m):
    import numpy as np

    from prts_verify.campaigns.sampling import _BatchMember
    from prts_verify.dynamics.random_systems import random_system_batch
    from prts_verify.partition import GridPartition
    from prts_verify.reach import ControlSet

    n = len(shape)
    # m = 2 keeps the seed of the earlier runs of this benchmark (same systems, same numbers)
    rng = np.random.default_rng(np.random.SeedSequence([2026, n] if m == 2 else [2026, n, m]))
    batch = random_system_batch(rng, 1, n, m)
    # Cell widths are powers of two so the vertices are floats exactly (the rigorous float path);
    # a width like 0.2 sends every row to the exact Fraction path (~140x slower at 50x50).
    h = 2.0 ** round(np.log2(10.0 / shape[0]))
    G = GridPartition([-shape[0] * h / 2] * n, [shape[0] * h / 2] * n, list(shape))
    return _BatchMember(batch), float(batch.L_df[0]), float(batch.L_g[0]), G, ControlSet.box([-3] * m, [3] * m)


def _naive_sample(kind, G, system, U, L_df, L_g, gt, sample):
    """Seconds of the naive baseline (Clarabel per vertex LP) on ``sample`` random edges or pairs,
    scaled to all of them."""
    import numpy as np

    from prts_verify.reach import classify_edges
    from prts_verify.reach.predict import predict_edges

    rng = np.random.default_rng(16)
    if kind == "ground_truth":
        keys = list(gt.verdicts)
        pick = [keys[i] for i in rng.choice(len(keys), size=min(sample, len(keys)), replace=False)]
        t = time.perf_counter()
        classify_edges(G, gt.models, U, edges=pick, backend="clarabel")
        return (time.perf_counter() - t) * len(keys) / len(pick)
    pairs = [(r, s) for r in G.cells for _i, s in sorted(G.neighbors(r).items())]
    pick = [pairs[i] for i in rng.choice(len(pairs), size=min(sample, len(pairs)), replace=False)]
    t = time.perf_counter()
    predict_edges(G, pick, gt.models, U, L_df=L_df, L_g=L_g, bounds="tight", backend="clarabel")
    return (time.perf_counter() - t) * len(pairs) / len(pick)


def _measure(kind, shape, m, naive_sample, q):
    from prts_verify.reach import classify_edges, ground_truth, predict_all

    system, L_df, L_g, G, U = _setup(shape, m)
    out = {"kind": kind, "shape": list(shape), "m": m, "cells": len(G.cells)}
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
    if naive_sample and kind != "naive":
        out["naive_est"] = _naive_sample(kind, G, system, U, L_df, L_g, gt, naive_sample)
    q.put(out)


def run(kind, shape, m, naive_sample=0):
    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    p = ctx.Process(target=_measure, args=(kind, shape, m, naive_sample, q))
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


def _target_text(res, kind):
    tgt = TARGETS.get((tuple(res["shape"]), res["m"], kind))
    if tgt is None:
        return ""
    met = "met" if res["seconds"] <= tgt else "NOT met"
    naive = f"naive est. {res['naive_est']:.0f} s ({res['naive_est'] / res['seconds']:.0f}x)" if "naive_est" in res else ""
    return f"  [{kind}: {res['seconds']:.2f} s, target <= {tgt:g} s {met}; {naive}]"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--budget", type=float, default=120.0, help="skip a predict size estimated above this (s)")
    ap.add_argument("--sizes", default="2d,3d,4d,4d_m4")
    ap.add_argument("--naive-sample", type=int, default=150,
                    help="edges / pairs of the naive baseline on the sizes with a target (0: none)")
    ap.add_argument("--predict-m4", action="store_true", help="also run predict for m = 4 (minutes)")
    args = ap.parse_args()
    print(f"load average at start: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    naive = run("naive", *SIZES["2d"][0])
    print(f"{'size':>12s} {'m':>2s} {'cells':>7s} {'edges':>7s} {'ground truth s':>15s} {'GT MB':>7s} "
          f"{'predict verdicts':>16s} {'predict s':>10s} {'pred MB':>8s} {'decided':>8s} {'unsound':>8s}")
    rate: dict[int, float] = {}
    first = True
    for dim in args.sizes.split(","):
        for shape, m in SIZES[dim]:
            def ns(kind, shape=shape, m=m):
                return args.naive_sample if (tuple(shape), m, kind) in TARGETS else 0

            gt = run("ground_truth", shape, m, ns("ground_truth"))
            r = rate.get(m)
            est = None if r is None else r * gt["cells"] * len(shape) ** 2  # pairs x facets
            if m != 2 and r is None and not args.predict_m4:
                pr, est = None, float("nan")  # no rate for this m: predict of 4^4, m = 4 alone takes ~80 s
            elif est is not None and est > args.budget and ns("predict") == 0:
                pr = None
            else:
                pr = run("predict", shape, m, ns("predict"))
                rate[m] = pr["seconds"] / (pr["cells"] * len(shape) ** 2)
            size = "x".join(map(str, shape))
            why = f"(m = {m}: --predict-m4)" if est != est else f"(est. {est:.0f} s)"  # NaN: no rate
            ptxt = (f"{pr['edges']:16d} {pr['seconds']:10.2f} {pr['peak_rss_mb']:8.0f} "
                    f"{pr['decided'] / max(1, pr['edges']):8.1%} {pr['unsound']:8d}" if pr else
                    f"{'skipped':>16s} {why:>10s}")
            print(f"{size:>12s} {m:2d} {gt['cells']:7d} {gt['edges']:7d} {gt['seconds']:15.3f} {gt['peak_rss_mb']:7.0f} "
                  + ptxt + _target_text(gt, "ground_truth") + (_target_text(pr, "predict") if pr else ""), flush=True)
            if first and list(shape) == naive["shape"]:
                print(f"{'':>12s} naive baseline (clarabel per vertex LP) on {size}: {naive['seconds']:.2f} s, "
                      f"ratio {naive['seconds'] / gt['seconds']:.0f}x", flush=True)
            first = False


if __name__ == "__main__":
    main()
