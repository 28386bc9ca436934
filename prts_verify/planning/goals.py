"""What a mission must reach, as its planner sees it: the :class:`Goal` interface.

:class:`TargetCellGoal` is the paper's goal (reach the cell containing ``x*``, then the final
approach to ``x*``); a specification's goal (:class:`prts_verify.specs.SpecGoal`) plugs in through
the same interface without touching the loop.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Protocol

from prts_verify.cells import CellId

__all__ = ["Goal", "TargetCellGoal"]


class Goal(Protocol):
    """What the mission must reach, as the search sees it.

    ``is_goal(cell)`` ends the navigation (the final approach follows); ``forbidden(cell)``
    cells are never planned into. A specification (docs/specification.md#section-5) plugs in here
    without touching the loop: ``on_enter(cell)`` is called for every cell the state enters (the start
    cell first) and returns a reason when the goal can no longer be met (status ``violated``);
    ``approach_target(cell)`` says whether the final approach to ``x*`` follows. A goal may
    also have ``observe(edges, current)`` (optional, :class:`prts_verify.specs.SpecGoal` does):
    the loop calls it before each planning step with the optimistic graph's edges.
    """

    def is_goal(self, cell: CellId) -> bool:
        """Whether being in ``cell`` ends the navigation."""
        ...

    def forbidden(self, cell: CellId) -> bool:
        """Whether entering ``cell`` (a cell id) must never be planned."""
        ...

    def goal_cells(self, cells: Iterable[CellId]) -> list[CellId]:
        """The cells among ``cells`` that the search currently steers to."""
        ...

    def describe(self) -> str:
        """A one-line description for logs."""
        ...

    def on_enter(self, cell: CellId) -> str | None:
        """Advance the goal's state on entering ``cell``; a reason string when the goal became unreachable."""
        ...

    def approach_target(self, cell: CellId) -> bool:
        """Whether the final approach to ``x*`` runs once the goal is reached in ``cell``."""
        ...


@dataclass(frozen=True)
class TargetCellGoal:
    """``F target``: reach the cell containing ``x*`` (then the final approach to ``x*``)."""

    target_cell: CellId

    def is_goal(self, cell: CellId) -> bool:
        """Whether ``cell`` is the target cell."""
        return cell == self.target_cell

    def forbidden(self, cell: CellId) -> bool:
        """Nothing is forbidden for a plain reach mission: ``False`` for every ``cell``."""
        return False

    def goal_cells(self, cells: Iterable[CellId]) -> list[CellId]:
        """The target cell (if it is among ``cells``)."""
        return [self.target_cell]

    def describe(self) -> str:
        """A one-line description for logs."""
        return f"target cell {self.target_cell}"

    def on_enter(self, cell: CellId) -> str | None:
        """Nothing to advance for a plain reach mission (entering ``cell`` never rules the target out)."""
        return None  # reaching a cell never rules the target out

    def approach_target(self, cell: CellId) -> bool:
        """Always: the final approach to ``x*`` follows reaching the target cell."""
        return True
