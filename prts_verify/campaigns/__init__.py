"""Soundness campaigns, mission sweeps and their executors (in-process or Dask).

Layering: above ``planning``, below ``cli`` and ``viz``; no matplotlib here (the sweep plot is
:mod:`prts_verify.viz.sweep`), dask only inside :mod:`prts_verify.campaigns.distributed`.
"""

from prts_verify.campaigns.campaign import (
    CampaignResult,
    CampaignSettings,
    replay_reproducer,
    run_case,
    run_soundness_campaign,
)
from prts_verify.campaigns.distributed import make_executor

__all__ = [
    "CampaignResult",
    "CampaignSettings",
    "make_executor",
    "replay_reproducer",
    "run_case",
    "run_soundness_campaign",
]
