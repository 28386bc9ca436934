"""Control laws of the mission loop that are not certificates: the settling law.

The certified laws (the vertex-control feedback of a CERTAIN edge, the approach to ``x*``) come
from :mod:`prts_verify.reach.feedback`; the law here only holds the state near a cell's centre
for the few tenths of a second before the cell is identified.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from prts_verify.reach.feedback import ApproachLaw

__all__ = ["HoldLaw"]


@dataclass(frozen=True, eq=False)
class HoldLaw(ApproachLaw):
    """Settling law: cancel the model's drift, then head for the centre as fast as ``P_u`` allows.

    ``u = u_0 + s u_1`` with ``u_0 = B^+(-(A x + c))`` (the model's drift cancelled, clipped to
    the box when even that is out of reach) and ``u_1 = B^+ k (x^* - x)``; ``s in [0, 1]`` is the
    largest step keeping ``u`` in the box. Clipping ``u_0 + u_1`` coordinatewise instead (the
    plain approach law) turns the closed-loop velocity: near a drift the controls can barely
    resist, a saturated coordinate gives up exactly the authority that holds the state off the
    side facet (on the paper's example with ``g``'s cross terms, the state entering a cell of
    column 6 slid into the sink west of it while "settling", measured). Not certified: a
    best-effort law for the few tenths of a second before the cell is identified.
    """

    @classmethod
    def of(cls, law: Any) -> HoldLaw:
        """The hold law with the data (model, target, gain, box) of an :class:`ApproachLaw`."""
        return cls(law.A, law.B_pinv, law.c, law.x_star, law.gain, law.lo, law.hi)

    def __call__(self, x: object) -> np.ndarray:
        xa = np.asarray(x, dtype=np.float64)
        u0 = np.clip(-(xa @ self.A.T + self.c) @ self.B_pinv.T, self.lo, self.hi)
        u1 = (self.gain * (self.x_star - xa)) @ self.B_pinv.T
        s = 1.0
        for k in range(u0.shape[0]):
            if u1[k] > 0:
                s = min(s, (self.hi[k] - u0[k]) / u1[k])
            elif u1[k] < 0:
                s = min(s, (self.lo[k] - u0[k]) / u1[k])
        return u0 + max(s, 0.0) * u1
