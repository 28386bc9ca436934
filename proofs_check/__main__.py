"""``python -m proofs_check [--samples N] [--seed S]``: print the PASS/FAIL table; exit 1 on any FAIL."""

from __future__ import annotations

import argparse
import sys
import time

from proofs_check import format_table, run_all


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m proofs_check", description=__doc__)
    parser.add_argument("--samples", type=int, default=10_000, help="random systems (default 10^4)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.samples < 1:
        parser.error("--samples must be >= 1")
    start = time.perf_counter()
    results = run_all(samples=args.samples, seed=args.seed)
    print(format_table(results))
    print(f"({args.samples} random systems, seed {args.seed}, {time.perf_counter() - start:.1f} s)")
    return 0 if all(r.passed for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
