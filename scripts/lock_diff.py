"""Print how an environment's packages differ from the lock (for `make test-latest`'s report).

Usage: python scripts/lock_diff.py requirements/lock.txt FREEZE.txt

Reads the lock's ``name==version ; marker`` lines (markers evaluated for this interpreter) and a
``pip freeze`` listing, and prints one line per package whose version differs, or that only one
side has; a refresh's commit message quotes these lines.
"""

from __future__ import annotations

import re
import sys

from packaging.markers import Marker
from packaging.utils import canonicalize_name

_PIN = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==([^\s;\\]+)\s*(?:;\s*([^\\]+?))?\s*\\?\s*$")


def pins(lines: list[str], markers: bool) -> dict[str, str]:
    out = {}
    for line in lines:
        m = _PIN.match(line.strip())
        if not m:
            continue
        name, version, marker = m.groups()
        if markers and marker and not Marker(marker).evaluate():
            continue
        out[canonicalize_name(name)] = version
    return out


def main(argv: list[str]) -> int:
    if len(argv) != 3:
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    with open(argv[1], encoding="utf-8") as fh:
        lock = pins(fh.readlines(), markers=True)
    with open(argv[2], encoding="utf-8") as fh:
        env = pins(fh.readlines(), markers=False)
    rows = []
    for name in sorted(set(lock) | set(env)):
        a, b = lock.get(name, "-"), env.get(name, "-")
        if a != b and name != "prts-verify":
            rows.append(f"  {name}: lock {a} -> latest {b}")
    print("\n".join(rows) if rows else "  (the same versions as the lock)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
