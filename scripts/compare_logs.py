"""Compare the mission logs and sweep rows of two output folders, ignoring what may differ.

Usage: python scripts/compare_logs.py BEFORE_DIR AFTER_DIR

For a restructuring that must not change behaviour: every ``mission.json`` and every sweep row
(``rows/*.json``) under BEFORE_DIR is compared with the same file under AFTER_DIR, and every
``trajectory.npz`` array for equality. Ignored: wall times and per-step timings (``wall_time``,
``timings``, ``seconds``), the output path (``log``), the recorded ``software`` and the
identification records' ``transit`` mark (added after the baseline logs of this procedure were
written). Prints one line per differing file and a summary; exits 1 when anything differs.

Example (the paper's sweep before and after a change)::

    prts-verify sweep paper --pairs 20 --seed 0 --planner paper,cautious --soundness pwa,nonlinear --force --out A
    # ... change the code ...
    prts-verify sweep paper --pairs 20 --seed 0 --planner paper,cautious --soundness pwa,nonlinear --force --out B
    python scripts/compare_logs.py A B
"""

from __future__ import annotations

import json
import pathlib
import sys

import numpy as np

IGNORED = {"wall_time", "timings", "log", "software", "path_dir", "seconds", "transit"}


def _clean(obj):
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items() if k not in IGNORED}
    if isinstance(obj, list):
        return [_clean(v) for v in obj]
    return obj


def main(argv: list[str]) -> int:
    if len(argv) != 3:
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    a, b = map(pathlib.Path, argv[1:3])
    compared = differ = 0
    for fa in sorted(a.rglob("*.json")):
        if fa.name != "mission.json" and "rows" not in fa.parts:
            continue
        rel = fa.relative_to(a)
        fb = b / rel
        compared += 1
        if not fb.exists():
            print(f"missing in {b}: {rel}")
            differ += 1
            continue
        ja, jb = _clean(json.loads(fa.read_text())), _clean(json.loads(fb.read_text()))
        if ja != jb:
            differ += 1
            keys = [k for k in ja if ja.get(k) != jb.get(k)] if isinstance(ja, dict) else []
            print(f"differs: {rel} (keys {keys[:8]})")
    for ta in sorted(a.rglob("trajectory.npz")):
        tb = b / ta.relative_to(a)
        za, zb = np.load(ta), np.load(tb)
        if not all(np.array_equal(za[k], zb[k]) for k in ("t", "x", "u")):
            differ += 1
            print(f"trajectory differs: {ta.relative_to(a)}")
    print(f"{compared} files compared, {differ} differ")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
