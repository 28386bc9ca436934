"""The graph over the paper's real 20 x 20 grid partition (Sec. V), through the public APIs."""

from __future__ import annotations

import itertools
import json

import numpy as np

from prts_verify.graph import EdgeClass, PredictiveGraph
from prts_verify.partition import GridPartition


def paper_graph(**kw):
    part = GridPartition([-10, -10], [10, 10], [20, 20])
    centers = {c: part.center_float(c) for c in part.cells}
    return part, PredictiveGraph(part.candidate_edges(), centers, cell_width=1.0, **kw)


def test_paper_grid_sizes_and_a_hop_count_path():
    part, g = paper_graph()
    assert len(g.nodes) == 400 and len(g.candidate_edges) == 4 * 20 * 19  # 1520
    start, target = part.locate([8.5, -8.5]), part.locate([-8.5, 8.5])
    path = g.shortest_path(start, target)
    # all edges uncertain with no explored cell: uniform weights, so a Manhattan path
    assert path is not None and len(path) == 1 + 17 + 17
    assert all(sum(abs(a - b) for a, b in zip(p, q)) == 1 for p, q in itertools.pairwise(path))


def test_paper_grid_updates_snapshot_round_trip():
    part, g = paper_graph()
    start = part.locate([8.5, -8.5])
    out = part.neighbors(start)
    g.update_own(start, {t: EdgeClass.CERTAIN for t in out.values()})
    beyond = {t: part.neighbor(t, i) for i, t in out.items()}  # one more cell the same way
    beyond = {t: b for t, b in beyond.items() if b is not None}  # (18, 1) is near two walls
    for t, b in beyond.items():
        g.update_predicted(t, start, {b: EdgeClass.ABSENT})
    counts = g.counts()
    assert counts["CERTAIN"] == len(out) == 4
    assert counts["ABSENT"] == len(beyond) == 2 and sum(counts.values()) == 1520
    snap = json.loads(json.dumps(g.snapshot()))
    assert len(snap) == 1520
    certain = sorted(json.loads(k) for k, v in snap.items() if v == "CERTAIN")
    assert certain == sorted([list(start), list(t)] for t in out.values())
    for s, t in certain:
        assert g.weight(tuple(s), tuple(t)) == 1.0
    assert np.isinf([g.weight(t, b) for t, b in beyond.items()]).all()
