"""The predictive reachability graph of the paper (Sec. IV-B); knows no polytopes."""

from __future__ import annotations

import enum

__all__ = ["EdgeClass"]


class EdgeClass(enum.Enum):
    """Class of a candidate edge ``s -> t`` (SPEC "Edge classes")."""

    CERTAIN = "certain"
    UNCERTAIN = "uncertain"
    ABSENT = "absent"
