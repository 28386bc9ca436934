"""The SIMD features numpy dispatches to on this CPU, for ``NPY_DISABLE_CPU_FEATURES``.

``python scripts/simd_features.py`` prints them (space separated; empty when numpy runs only its
baseline here). numpy picks, per kernel, the best of its compiled-in targets that the CPU has;
disabling every one of them at start-up leaves the baseline paths (numpy's runtime CPU dispatch
documentation). The baseline itself (``__cpu_baseline__``) cannot be switched off.

``python scripts/simd_features.py --check "FEATURES"`` exits non-zero unless numpy, started with
``NPY_DISABLE_CPU_FEATURES`` set, really runs with every named feature off.
"""

from __future__ import annotations

import sys

import numpy as np

try:  # numpy >= 2
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
except ImportError:  # numpy 1.x
    from numpy.core._multiarray_umath import __cpu_dispatch__, __cpu_features__


def dispatched() -> list[str]:
    """The compiled-in dispatch targets this CPU supports (and so numpy would use)."""
    return [f for f in __cpu_dispatch__ if __cpu_features__.get(f)]


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--check":
        still = [f for f in sys.argv[2].split() if __cpu_features__.get(f)]
        if still:
            sys.exit(f"simd_features: numpy {np.__version__} still uses {still} under NPY_DISABLE_CPU_FEATURES")
        print(f"simd_features: numpy {np.__version__}, dispatch targets in use: {dispatched() or 'none (baseline only)'}")
    else:
        print(" ".join(dispatched()))
