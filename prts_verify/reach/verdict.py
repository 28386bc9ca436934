"""The reach layer's import path of the one verdict type, :mod:`prts_verify.verdict`.

The type and its bulk constructors live below the graph so that the graph stores the reach
module's verdicts as they are; this module only re-exports them for the engine modules that
import them from here (``reach.decide``).
"""

from prts_verify.verdict import EdgeVerdict, _Deferred, deferred, new_verdict

__all__ = ["EdgeVerdict", "_Deferred", "deferred", "new_verdict"]
