"""The value returned for every classified edge."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from prts_verify.graph import CellId, EdgeClass
from prts_verify.reach.certificates import Certificate

__all__ = ["EdgeVerdict"]


def _jsonable_cell(c: object) -> object:
    return list(c) if isinstance(c, tuple) else c


@dataclass(frozen=True, eq=False)
class EdgeVerdict:
    """Outcome of classifying the exit of cell ``source`` through its facet toward ``target``.

    Attributes
    ----------
    source, target : CellId
        ``None`` for the per-edge API on a bare polytope.
    facet : int
        Exit facet index in ``source``.
    edge_class : EdgeClass
    certificate : Certificate or None
        ``None`` exactly when ``edge_class`` is UNCERTAIN; re-verify with ``certificate.verify()``.
    margin : float
        Slack of the deciding LP (see :class:`prts_verify.reach.engine.Decision`).
    reason : str
        "own model", "Prop. 1 from (3, 4)", "solver inaccurate", ...
    reference : CellId or None
        The explored cell whose model was used (Prop. 1-2); ``None`` for own-model decisions.
    slack_lower : float
        Rigorous lower bound of the (narrowed) exit-facet velocity at every vertex (CERTAIN only;
        the ``c1`` of the time bound, SPEC erratum 9); NaN otherwise.
    """

    source: CellId
    target: CellId
    facet: int
    edge_class: EdgeClass
    certificate: Certificate | None
    margin: float
    reason: str
    reference: CellId | None = None
    slack_lower: float = math.nan

    def to_json(self) -> dict[str, Any]:
        return {
            "source": _jsonable_cell(self.source),
            "target": _jsonable_cell(self.target),
            "facet": self.facet,
            "class": self.edge_class.value,
            "margin": None if math.isnan(self.margin) or math.isinf(self.margin) else self.margin,
            "reason": self.reason,
            "reference": _jsonable_cell(self.reference),
        }

    def __repr__(self) -> str:
        ref = f", ref={self.reference}" if self.reference is not None else ""
        return (f"EdgeVerdict({self.source}->{self.target} via {self.facet}: {self.edge_class.name}, "
                f"margin={self.margin:.4g}{ref})")
