#!/usr/bin/env bash
# The whole test suite in one virtual environment (`make test`: .venv, the lock;
# `make test-latest`: .venv-latest, the ranges alone).
#   1. ruff, the import-layering contracts, proofs_check, pytest (notebooks included);
#   2. the float-sensitive modules -- the reach kernels, the lookahead and the planners, system
#      identification -- again with numpy's SIMD paths switched off: a test that holds only with
#      this CPU's vector instructions fails here, not on a user's machine (docs/dependencies.md).
#      OpenBLAS's own variables (OPENBLAS_CORETYPE, ...) are left as the machine sets them.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN="${1:?usage: scripts/suite.sh VENV}/bin"

"$BIN/ruff" check prts_verify proofs_check tests benchmarks
"$BIN/lint-imports"
"$BIN/python" -m proofs_check
"$BIN/python" -m pytest

off=$("$BIN/python" scripts/simd_features.py)
echo "suite: the float-sensitive modules again with NPY_DISABLE_CPU_FEATURES='$off'"
NPY_DISABLE_CPU_FEATURES="$off" "$BIN/python" scripts/simd_features.py --check "$off"
NPY_DISABLE_CPU_FEATURES="$off" "$BIN/python" -m pytest -q -p no:cacheprovider \
  tests/unit/reach tests/unit/test_sysid.py tests/planning/test_planners.py
