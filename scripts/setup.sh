#!/usr/bin/env bash
# Install everything prts_verify needs on a fresh Debian machine, idempotently: the system
# libraries pycddlib builds against, a virtual environment, and the package with its test,
# notebook and distributed extras.
#
#   scripts/setup.sh           .venv from the lock (requirements/lock.txt, exact versions and
#                              hashes): what `make mission`, `make test` and CI run
#   scripts/setup.sh --latest  .venv-latest, made anew from pyproject.toml's ranges alone (the
#                              newest allowed versions): what `make test-latest` runs
#
# Re-running is cheap: a stamp records what was installed (this script, pyproject.toml and the
# lock), and nothing is redone unless one of them changed; when one did, .venv is made anew, so it
# never holds a package the lock no longer names.
set -euo pipefail
cd "$(dirname "$0")/.."

PY=${PYTHON:-python3}
VENV=.venv
STAMP="$VENV/.prts_stamp"

need_apt=()
[ -f /usr/include/cddlib/cdd.h ] || [ -f /usr/include/cdd/cdd.h ] || need_apt+=(libcdd-dev)
[ -f /usr/include/gmp.h ] || [ -f /usr/include/x86_64-linux-gnu/gmp.h ] || [ -n "$(ls /usr/include/*/gmp.h 2>/dev/null)" ] || need_apt+=(libgmp-dev)
# Offscreen rendering of MuJoCo frames (optional figures); installed when apt is at hand.
[ -n "$(ls /usr/lib/*/libOSMesa.so* 2>/dev/null)" ] || need_apt+=(libosmesa6)
# MONA builds the automata of LTLf specifications (ltlf2dfa calls the `mona` program).
command -v mona >/dev/null 2>&1 || need_apt+=(mona)

if [ ${#need_apt[@]} -gt 0 ]; then
  if [ "$(id -u)" -ne 0 ]; then
    echo "setup: missing system packages: ${need_apt[*]}" >&2
    echo "setup: run as root, or install them first: sudo apt-get install -y ${need_apt[*]}" >&2
    exit 1
  fi
  echo "setup: installing system packages: ${need_apt[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq "${need_apt[@]}" >/dev/null
fi

# pip warns once per package about unused local index paths on some machines; keep real errors.
quiet() { "$@" 2> >(grep -v -E "ignored: it is neither a file nor a directory|BuildBackendWarning" >&2); }

if [ "${1:-}" = "--latest" ]; then
  VENV=.venv-latest
  echo "setup: creating $VENV anew from pyproject.toml's ranges (no lock: the newest allowed versions)"
  rm -rf "$VENV"
  "$PY" -m venv "$VENV"
  quiet "$VENV/bin/python" -m pip install -q --upgrade pip
  quiet "$VENV/bin/python" -m pip install -q --upgrade --upgrade-strategy eager -e '.[test,notebooks,distributed]'
  "$VENV/bin/python" -m ipykernel install --sys-prefix --name python3 >/dev/null
  "$VENV/bin/python" -m pip freeze --all --exclude-editable > "$VENV/freeze.txt"
  echo "setup: $VENV holds $(wc -l < "$VENV/freeze.txt") packages (list: $VENV/freeze.txt); against the lock:"
  "$VENV/bin/python" scripts/lock_diff.py requirements/lock.txt "$VENV/freeze.txt"
  exit 0
fi

LOCK=requirements/lock.txt
BUILD=requirements/build.txt
want=$(cat pyproject.toml scripts/setup.sh "$LOCK" "$BUILD" | sha256sum | cut -d' ' -f1)
if [ -x "$VENV/bin/python" ] && [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$want" ]; then
  exit 0
fi

echo "setup: creating the virtual environment in $VENV from the lock ($LOCK)"
rm -rf "$VENV"
"$PY" -m venv "$VENV"
# The build tools first (pip, setuptools, wheel, Cython: hashed, the lock's versions), then the
# lock without build isolation, so the packages that come as source (pycddlib) are built with
# these very tools and pip never downloads an unlocked one. --require-hashes also makes pip
# refuse a lock that misses a dependency.
quiet "$VENV/bin/python" -m pip install -q --require-hashes -r "$BUILD"
quiet "$VENV/bin/python" -m pip install -q --require-hashes --no-build-isolation -r "$LOCK"
quiet "$VENV/bin/python" -m pip install -q --no-deps --no-build-isolation -e .
"$VENV/bin/python" -m pip check >/dev/null || { "$VENV/bin/python" -m pip check >&2; exit 1; }
"$VENV/bin/python" -m ipykernel install --sys-prefix --name python3 >/dev/null
echo "$want" > "$STAMP"
echo "setup: done"
