"""The value returned for every classified edge."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from prts_verify.graph import CellId, EdgeClass
from prts_verify.reach.certificates import Certificate

__all__ = ["EdgeVerdict", "deferred", "new_verdict"]


class _Deferred:
    """A certificate not built yet: ``fn(*args)`` builds it (from the batch arrays)."""

    __slots__ = ("args", "fn")

    def __init__(self, fn: Any, args: tuple) -> None:
        self.fn = fn
        self.args = args


def deferred(fn: Any, *args: Any) -> Any:
    """Pass as ``EdgeVerdict(certificate=...)`` to build the certificate on first access."""
    return _Deferred(fn, args)


class _LazyCertificate:
    """Data descriptor of ``EdgeVerdict.certificate``: a batch of thousands of verdicts stores
    a :class:`_Deferred` and the :class:`Certificate` (and its ``EdgeProblem``) is built on
    first access, once; afterwards the attribute is an ordinary immutable value."""

    def __set_name__(self, owner: type, name: str) -> None:
        self.key = "_" + name

    def __get__(self, obj: Any, owner: type | None = None) -> Any:
        if obj is None:
            raise AttributeError("certificate")  # no class-level default (dataclasses docs)
        val = obj.__dict__[self.key]
        if type(val) is _Deferred:
            val = val.fn(*val.args)
            obj.__dict__[self.key] = val
        return val

    def __set__(self, obj: Any, value: Any) -> None:
        obj.__dict__[self.key] = value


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
    certificate: Certificate | None = _LazyCertificate()  # type: ignore[assignment]
    margin: float
    reason: str
    reference: CellId | None = None
    slack_lower: float = math.nan

    def to_json(self) -> dict[str, Any]:
        """The verdict as a JSON object (cells as lists)."""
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


_new = object.__new__


def new_verdict(source: CellId, target: CellId, facet: int, edge_class: EdgeClass, certificate: Any,
                margin: float, reason: str, reference: CellId | None, slack_lower: float) -> EdgeVerdict:
    """``EdgeVerdict(source, ..., slack_lower)`` for bulk construction: the same instance dict
    (same entries, same order; the certificate under the descriptor's key) without the nine
    ``object.__setattr__`` calls of the frozen ``__init__``. The arguments are taken as they are
    (the batch callers pass plain ints, floats, strings and ``deferred`` values)."""
    v = _new(EdgeVerdict)
    v.__dict__.update(source=source, target=target, facet=facet, edge_class=edge_class, _certificate=certificate,
                      margin=margin, reason=reason, reference=reference, slack_lower=slack_lower)
    return v
