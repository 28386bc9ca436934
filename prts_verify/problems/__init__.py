"""Problem files (docs/specification.md#section-3) and the problems shipped with the toolbox."""

from prts_verify.problems.loader import (
    BUILTIN_DIR,
    MissionSpec,
    Problem,
    builtin_problem,
    load_problem,
    parse_problem,
)

__all__ = ["BUILTIN_DIR", "MissionSpec", "Problem", "builtin_problem", "load_problem", "parse_problem"]
