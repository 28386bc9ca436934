#!/usr/bin/env bash
# The whole test suite in one virtual environment (`make test`: .venv, the lock;
# `make test-latest`: .venv-latest, the ranges alone).
#   1. ruff, the import-layering contracts, proofs_check, pytest (notebooks included);
#   2. beside it, on the second core, the float-sensitive modules -- the reach kernels, the
#      lookahead and the planners, system identification -- with numpy's SIMD paths switched
#      off: a test that holds only with this CPU's vector instructions fails here, not on a
#      user's machine (docs/dependencies.md). OpenBLAS's own variables (OPENBLAS_CORETYPE, ...)
#      are left as the machine sets them.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN="${1:?usage: scripts/suite.sh VENV}/bin"

"$BIN/ruff" check prts_verify proofs_check tests benchmarks
"$BIN/lint-imports"
"$BIN/python" -m proofs_check

off=$("$BIN/python" scripts/simd_features.py)
NPY_DISABLE_CPU_FEATURES="$off" "$BIN/python" scripts/simd_features.py --check "$off"
simd_log=$(mktemp)
trap 'rm -f "$simd_log"' EXIT
NPY_DISABLE_CPU_FEATURES="$off" "$BIN/python" -m pytest -q -p no:cacheprovider \
  tests/reach tests/dynamics/test_sysid.py tests/planning/test_planners.py > "$simd_log" 2>&1 &
simd_pid=$!

status=0
"$BIN/python" -m pytest || status=$?

simd_status=0
wait "$simd_pid" || simd_status=$?
echo "suite: the float-sensitive modules with NPY_DISABLE_CPU_FEATURES='$off' (run beside pytest):"
if [ "$simd_status" -eq 0 ]; then tail -n 3 "$simd_log"; else cat "$simd_log"; echo "suite: the SIMD-off run FAILED" >&2; fi
[ "$status" -eq 0 ] || echo "suite: pytest FAILED" >&2
[ "$status" -eq 0 ] && [ "$simd_status" -eq 0 ]
