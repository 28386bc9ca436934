"""Specifications: labels of the cells, LTLf formulas, their automata, and the mission goal they make.

- :mod:`~prts_verify.specs.automaton` -- LTLf to DFA through ``ltlf2dfa`` and MONA, cached;
- :mod:`~prts_verify.specs.labels` -- ``[labels]`` and ``[specification]`` of a problem file;
- :mod:`~prts_verify.specs.goal` -- :class:`SpecGoal`, the mission loop's goal for a formula;
- :mod:`~prts_verify.specs.product` -- reachability on the product of a cell graph and the automaton;
- :mod:`~prts_verify.specs.report` -- the text of ``prts-verify spec``.
"""

from prts_verify.specs.automaton import Automaton, MissingToolError, parse_ltlf, translate
from prts_verify.specs.goal import SpecGoal
from prts_verify.specs.labels import DEFAULT_FORMULA, TARGET, Labelling, Specification, parse_specification
from prts_verify.specs.product import ProductRun, accepting_distances, accepting_run

__all__ = [
    "DEFAULT_FORMULA",
    "TARGET",
    "Automaton",
    "Labelling",
    "MissingToolError",
    "ProductRun",
    "SpecGoal",
    "Specification",
    "accepting_distances",
    "accepting_run",
    "parse_ltlf",
    "parse_specification",
    "translate",
]
