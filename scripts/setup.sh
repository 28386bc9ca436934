#!/usr/bin/env bash
# Install everything prts_verify needs on a fresh Debian machine, idempotently:
# the system libraries pycddlib builds against, a virtual environment in .venv, and the
# package with its test and notebook extras. Re-running is cheap: a stamp records what
# was installed, and nothing is redone unless pyproject.toml or this script changed.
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

want=$(cat pyproject.toml scripts/setup.sh | sha256sum | cut -d' ' -f1)
if [ -x "$VENV/bin/python" ] && [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$want" ]; then
  exit 0
fi

echo "setup: creating the virtual environment in $VENV and installing prts_verify[test,notebooks]"
[ -x "$VENV/bin/python" ] || "$PY" -m venv "$VENV"
# pip warns once per package about unused local index paths on some machines; keep real errors.
quiet() { "$@" 2> >(grep -v -E "ignored: it is neither a file nor a directory|BuildBackendWarning" >&2); }
quiet "$VENV/bin/python" -m pip install -q --upgrade pip
quiet "$VENV/bin/python" -m pip install -q -e '.[test,notebooks,distributed]'
"$VENV/bin/python" -m ipykernel install --sys-prefix --name python3 >/dev/null
echo "$want" > "$STAMP"
echo "setup: done"
