"""A Dask LocalCluster gives exactly the in-process result for the same seed."""

from __future__ import annotations

import pytest

from prts_verify.campaigns import make_executor, run_soundness_campaign
from prts_verify.campaigns.distributed import InProcessExecutor

TINY = dict(seed=3, dims=(2,), problems=(), pairs=4, starts=1, max_trajectories=1, oracle_checks=2)


def test_default_executor_is_in_process():
    assert isinstance(make_executor(), InProcessExecutor)
    assert isinstance(make_executor(workers=1), InProcessExecutor)


def test_local_cluster_matches_in_process():
    pytest.importorskip("dask.distributed")
    ref = run_soundness_campaign(4, 1, progress=False, **TINY)
    with make_executor(workers=2, processes=False) as ex:
        assert ex.name == "dask"
        res = run_soundness_campaign(4, 1, progress=False, executor=ex, **TINY)
    assert res.deterministic_json() == ref.deterministic_json()
    assert res.executor == "dask" and res.to_json()["throughput"]["workers"] == 2
