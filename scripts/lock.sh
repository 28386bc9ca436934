#!/usr/bin/env bash
# Refresh the lock (`make lock`): resolve pyproject.toml's ranges -- the package, its test,
# notebook and distributed extras, and the build tools of requirements/build.in -- to exact
# versions with the hashes PyPI serves, for every supported Python at once (a universal
# resolution, one version per package wherever one version fits them all), into
#   requirements/lock.txt   everything scripts/setup.sh installs
#   requirements/build.txt  the build tools alone, installed first (same versions as the lock)
# LOCK_DATE=2026-12-15T16:00:00Z resolves as PyPI stood then (uv's --exclude-newer); empty: now.
# A refresh is checked by `make test` (the new lock) and `make test-latest` (the ranges alone);
# docs/dependencies.md has the procedure.
set -euo pipefail
cd "$(dirname "$0")/.."

UV_VERSION=0.13.15
TOOLS=.venv-tools
if ! [ -x "$TOOLS/bin/uv" ] || [ "$("$TOOLS/bin/uv" --version | cut -d' ' -f2)" != "$UV_VERSION" ]; then
  echo "lock: installing uv $UV_VERSION into $TOOLS"
  "${PYTHON:-python3}" -m venv "$TOOLS"
  "$TOOLS/bin/python" -m pip install -q "uv==$UV_VERSION"
fi

args=(--universal --fork-strategy fewest --python-version 3.11 --generate-hashes --upgrade
      --custom-compile-command "make lock")
if [ -n "${LOCK_DATE:-}" ]; then
  args+=(--exclude-newer "$LOCK_DATE")
fi
"$TOOLS/bin/uv" pip compile -q pyproject.toml requirements/build.in \
  --extra test --extra notebooks --extra distributed "${args[@]}" -o requirements/lock.txt
"$TOOLS/bin/uv" pip compile -q requirements/build.in -c requirements/lock.txt "${args[@]}" -o requirements/build.txt
{
  echo "# Resolved $(date -u +%Y-%m-%dT%H:%M:%SZ) with uv $UV_VERSION; PyPI as of ${LOCK_DATE:-that moment}."
} > requirements/LOCKED_AT
echo "lock: requirements/lock.txt ($(grep -c '^[a-z0-9].*==' requirements/lock.txt) packages) and requirements/build.txt"
echo "lock: now check it: make test (the lock) and make test-latest (the ranges alone)"
