"""The translated automata agree with a direct LTLf evaluator (written here, as the oracle) on
random short traces: every accepted trace satisfies the formula and every rejected one does not."""

from __future__ import annotations

import shutil

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from prts_verify.specs import translate

pytestmark = pytest.mark.skipif(shutil.which("mona") is None, reason="the mona program is not installed")

ATOMS = ("a", "b", "c")


# Formulas as tuples: ("ap", name) | ("true",) | ("false",) | ("not", f) | ("and"|"or"|"imp"|"U", f, g)
# | ("X"|"F"|"G", f). Printed in the problem files' syntax, fully parenthesized.
def _text(f) -> str:
    op = f[0]
    if op == "ap":
        return f[1]
    if op in ("true", "false"):
        return op
    if op == "not":
        return f"!({_text(f[1])})"
    if op in ("X", "F", "G"):
        return f"{op}({_text(f[1])})"
    sym = {"and": "&", "or": "|", "imp": "->", "U": "U"}[op]
    return f"(({_text(f[1])}) {sym} ({_text(f[2])}))"


def holds(f, trace, i: int = 0) -> bool:
    """LTLf semantics on a finite, non-empty trace (X is the strong next: position i+1 must exist)."""
    n = len(trace)
    op = f[0]
    if op == "ap":
        return f[1] in trace[i]
    if op == "true":
        return True
    if op == "false":
        return False
    if op == "not":
        return not holds(f[1], trace, i)
    if op == "and":
        return holds(f[1], trace, i) and holds(f[2], trace, i)
    if op == "or":
        return holds(f[1], trace, i) or holds(f[2], trace, i)
    if op == "imp":
        return (not holds(f[1], trace, i)) or holds(f[2], trace, i)
    if op == "X":
        return i + 1 < n and holds(f[1], trace, i + 1)
    if op == "F":
        return any(holds(f[1], trace, j) for j in range(i, n))
    if op == "G":
        return all(holds(f[1], trace, j) for j in range(i, n))
    if op == "U":
        return any(holds(f[2], trace, j) and all(holds(f[1], trace, k) for k in range(i, j)) for j in range(i, n))
    raise ValueError(op)


_leaf = st.one_of(st.sampled_from(ATOMS).map(lambda a: ("ap", a)), st.sampled_from([("true",), ("false",)]))
formulas = st.recursive(
    _leaf,
    lambda sub: st.one_of(
        st.tuples(st.sampled_from(["not", "X", "F", "G"]), sub),
        st.tuples(st.sampled_from(["and", "or", "imp", "U"]), sub, sub),
    ),
    max_leaves=5,
)
letters = st.frozensets(st.sampled_from(ATOMS))
traces = st.lists(letters, min_size=1, max_size=6)


@settings(max_examples=60, deadline=None)
@given(formulas, st.lists(traces, min_size=1, max_size=15))
def test_automaton_accepts_exactly_the_traces_that_satisfy_the_formula(f, trace_list):
    A = translate(_text(f))
    for tr in trace_list:
        assert A.accepts(tr) == holds(f, tr), (_text(f), tr)


@pytest.mark.parametrize(
    "f",
    [
        ("and", ("G", ("not", ("ap", "a"))), ("F", ("and", ("ap", "b"), ("F", ("ap", "c"))))),
        ("U", ("ap", "a"), ("ap", "b")),
        ("F", ("and", ("ap", "a"), ("F", ("and", ("ap", "b"), ("F", ("ap", "c")))))),
        ("G", ("imp", ("ap", "a"), ("X", ("ap", "b")))),
    ],
)
def test_mission_shaped_formulas_on_every_short_trace(f):
    import itertools

    A = translate(_text(f))
    alphabet = [frozenset(s) for k in range(4) for s in itertools.combinations(ATOMS, k)]
    for n in range(1, 4):
        for tr in itertools.product(alphabet, repeat=n):
            assert A.accepts(list(tr)) == holds(f, list(tr)), (_text(f), tr)
