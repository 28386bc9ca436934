"""The one verdict type and the one combination rule (``prts_verify/verdict.py``,
docs/specification.md#edge-classes): the rule's cases, its tie-breaks, and that the graph and
``reach.predict`` -- its two users -- reach the same classes and conflicts on the same verdicts."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from prts_verify.errors import OptionError
from prts_verify.graph import PredictiveGraph
from prts_verify.reach.predict import combine_verdicts
from prts_verify.verdict import Combine, EdgeClass, EdgeVerdict, combine, deferred

C, U, A = EdgeClass.CERTAIN, EdgeClass.UNCERTAIN, EdgeClass.ABSENT


def _v(cls, reason="r", t0=None):
    return EdgeVerdict.bare(cls, reason=reason, t0=t0)


def test_contradicts_is_certain_against_absent_only():
    pairs = {(a, b) for a in EdgeClass for b in EdgeClass if a.contradicts(b)}
    assert pairs == {(C, A), (A, C)}


@pytest.mark.parametrize("classes", [p for n in range(4) for p in itertools.product([C, U, A], repeat=n)])
def test_combine_all_follows_the_spec_cases(classes):
    res = combine([_v(c, reason=f"r{k}") for k, c in enumerate(classes)])
    proved = set(classes) - {U}
    assert res.conflict == (proved == {C, A})
    expected = U if res.conflict else C if C in proved else A if A in proved else U
    assert res.verdict.edge_class is expected
    assert [v.edge_class for v in res.certain] == [c for c in classes if c is C]
    assert [v.edge_class for v in res.absent] == [c for c in classes if c is A]
    if res.conflict:  # the reasons of every proof are kept for the report
        assert all(f"r{k}" in res.verdict.reason for k, c in enumerate(classes) if c is not U)


@pytest.mark.parametrize("classes", [p for n in range(1, 4) for p in itertools.product([C, U, A], repeat=n)])
def test_combine_latest_takes_the_last_unless_they_conflict(classes):
    vs = [_v(c) for c in classes]
    res = combine(vs, Combine.LATEST)
    if {C, A} <= set(classes):
        assert res.conflict and res.verdict.edge_class is U
    else:
        assert res.verdict is vs[-1]


def test_combine_all_keeps_the_smallest_t0_ties_to_the_earliest():
    a, b, c, d = _v(C, t0=3.0), _v(C, t0=None), _v(C, t0=2.0), _v(C, t0=2.0)
    assert combine([a, b, c, d]).verdict is c
    assert combine([b, _v(U)]).verdict is b
    first, second = _v(A, "first"), _v(A, "second")
    assert combine([_v(U), first, second]).verdict is first


def test_no_verdict_is_undecided():
    res = combine([])
    assert res.verdict.edge_class is U and res.verdict.reason == "none" and not res.conflict


def test_replace_moves_a_deferred_certificate_without_building_it():
    built = []
    v = EdgeVerdict((0,), (1,), 1, C, deferred(lambda: built.append(1) or "cert"), 0.5, "own model: x")
    w = v.replace(t0=1.5, iteration=3)
    assert built == [] and (w.t0, w.iteration, w.margin, w.reason) == (1.5, 3, 0.5, "own model: x")
    assert v.t0 is None and v.iteration is None  # the original is unchanged
    assert w.certificate == "cert" and built == [1]
    assert v.replace(certificate=None).certificate is None
    with pytest.raises(OptionError, match="provenance"):
        v.replace(provenance="x")


def test_graph_and_predict_combine_alike():
    # Random predictions from several references on the edges of a row of cells: the graph
    # (incremental, one verdict per reference, re-identified references replace theirs) and
    # combine_verdicts (one batch) give the same classes and the same conflicted edges.
    rng = np.random.default_rng(16)
    n = 6
    centers = {k: np.array([float(k)]) for k in range(n)}
    edges = [(k, k + 1) for k in range(n - 1)] + [(k + 1, k) for k in range(n - 1)]
    seen = {C: 0, U: 0, A: 0, "conflict": 0}
    for _trial in range(40):
        g = PredictiveGraph(edges, centers, cell_width=1.0)
        refs = [int(r) for r in rng.choice(n, size=3, replace=False)]
        for r in refs:
            g.mark_explored(r)
        latest: dict[tuple, EdgeVerdict] = {}
        for _ in range(12):
            r = refs[int(rng.integers(3))]
            s, t = edges[int(rng.integers(len(edges)))]
            if s in refs:
                continue
            cls = [C, U, A][int(rng.integers(3))]
            v = EdgeVerdict(s, t, 0, cls, None, math.nan, f"Prop. 1-2 from {r}")
            g.update_predicted(s, r, {t: v})
            latest.pop((r, s, t), None)
            latest[(r, s, t)] = v
        classes, conflicts = combine_verdicts(latest)
        for (s, t), cls in classes.items():
            assert g.edge_class(s, t) is cls, (s, t)
            seen[cls] += 1
        seen["conflict"] += len(conflicts)
        # g.conflicts is the history (a replaced verdict can end a conflict); each current one is in it
        assert set(conflicts) <= {c.edge for c in g.conflicts}
        assert set(conflicts) == {e for e in classes if g.edge_info(*e).reason.startswith("conflict")}
    assert min(seen.values()) > 0, seen  # every case occurred
