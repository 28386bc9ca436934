"""The LP adapter types: a batch of small LPs, its answers and the backend protocol.

Every LP is a *proposal* (``maximize c^T x subject to G x <= h``); the statuses keep
"inaccurate" apart from "optimal", and only OPTIMAL answers are ever used.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from prts_verify.errors import DimensionError, NonFiniteError

__all__ = ["LPBackend", "LPBatch", "LPResult", "LPStatus"]


class LPStatus(enum.IntEnum):
    """Outcome of one LP solve; only OPTIMAL proposals are ever used."""

    OPTIMAL = 0
    INFEASIBLE = 1
    UNBOUNDED = 2
    INACCURATE = 3
    ERROR = 4


@dataclass(frozen=True, eq=False)
class LPBatch:
    """``L`` independent LPs of equal shape: maximize ``c[l] @ x`` s.t. ``G[l] @ x <= h[l]``.

    Shapes: ``c`` (L, p), ``G`` (L, R, p), ``h`` (L, R).
    """

    c: np.ndarray
    G: np.ndarray
    h: np.ndarray

    def __post_init__(self) -> None:
        c, G, h = (np.asarray(a, dtype=np.float64) for a in (self.c, self.G, self.h))
        if c.ndim != 2 or G.ndim != 3 or h.ndim != 2 or G.shape[0] != c.shape[0] or G.shape[2] != c.shape[1] \
                or h.shape != G.shape[:2]:
            raise DimensionError(f"LPBatch: need c (L,p), G (L,R,p), h (L,R); got {c.shape}, {G.shape}, {h.shape}")
        # min and max propagate NaN and reach any infinity: the same test as all(isfinite) in two
        # reductions without a boolean temporary per array (this runs on every batch)
        if not all(math.isfinite(a.min(initial=0.0)) and math.isfinite(a.max(initial=0.0)) for a in (c, G, h)):
            raise NonFiniteError("LPBatch: non-finite data")
        object.__setattr__(self, "c", c)
        object.__setattr__(self, "G", G)
        object.__setattr__(self, "h", h)

    @property
    def L(self) -> int:
        """Number of LPs in the batch."""
        return self.c.shape[0]

    @property
    def p(self) -> int:
        """Number of variables per LP."""
        return self.c.shape[1]

    @property
    def R(self) -> int:
        """Number of inequality rows per LP."""
        return self.G.shape[1]


@dataclass(frozen=True, eq=False)
class LPResult:
    """Answers of an :class:`LPBatch`: ``status`` (L,) int codes of :class:`LPStatus`,
    ``x`` (L, p) and ``value`` (L,) (NaN unless OPTIMAL). ``active`` (L, p) optionally names
    ``p`` rows that define the optimal vertex (-1 where not OPTIMAL); backends that do not know
    it leave it ``None``. It only seeds Farkas proposals (KKT multipliers), never a verdict."""

    status: np.ndarray
    x: np.ndarray
    value: np.ndarray
    active: np.ndarray | None = None

    def status_of(self, l: int) -> LPStatus:
        """The :class:`LPStatus` of LP ``l``."""
        return LPStatus(int(self.status[l]))


class LPBackend(Protocol):
    """A solver of LP batches (proposals only)."""

    name: str

    def solve(self, batch: LPBatch) -> LPResult:
        """Solve every LP of the batch: statuses, solutions and optimal values (proposals)."""
        ...
