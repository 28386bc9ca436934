"""A specification as the mission loop's goal: the automaton state advanced cell by cell.

:class:`SpecGoal` implements the loop's ``Goal`` protocol
(:mod:`prts_verify.planning.planners`) for an LTLf specification. It holds the automaton state
``q`` reached by the trace so far and advances it on every cell the state enters
(:meth:`SpecGoal.on_enter`, the loop's hook; unintended transitions included). To the planners,
which search over cells, it exposes the product of the predictive graph with the automaton one
automaton state at a time:

- ``forbidden(c)``: entering ``c`` from ``q`` leads to a state from which no accepting state can
  be reached (over the letters some cell carries) -- the planner never plans into ``c``;
- ``goal_cells``: the cells whose letter moves ``q`` strictly closer to acceptance (fewest
  letters still needed), so the planners navigate subgoal by subgoal ("charger, then dock,
  then target") and re-plan from each subgoal with the new ``q``; when :meth:`SpecGoal.observe`
  found an accepting run of the product with the optimistic graph, only its next subgoal;
- ``is_goal(c)``: the trace ending in ``c`` is accepted.

Soundness of the avoidance is the loop's: at soundness ``nonlinear`` a move on a CERTAIN edge
leaves the current cell only through the intended facet for the true dynamics, so a
forbidden cell is never entered on a certain move; at ``pwa`` the same holds relative to the
identified linearization. Any other entry into a forbidden cell is an unintended transition;
:meth:`on_enter` then reports the violation and the loop ends the mission ``violated``.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

from prts_verify.cells import CellId
from prts_verify.specs.labels import TARGET, Specification

__all__ = ["SpecGoal"]



class SpecGoal:
    """The ``Goal`` of a mission under an LTLf specification (mutable: it tracks the trace).

    Not a frozen value on purpose: it is the planner-side state of one mission (the automaton
    state of the trace so far), as the world holds the physical state.

    Parameters
    ----------
    spec : Specification
        Formula, automaton and labelling.
    cells : iterable of cell ids
        The partition's cells: their letters are the alphabet the trace can use.
    product_search : bool
        Let :meth:`observe` prefer the first cell of the cheapest accepting run of the product
        (default); ``False``: :meth:`goal_cells` offers every closer cell.
    """

    def __init__(self, spec: Specification, cells: Iterable[CellId], *, product_search: bool = True) -> None:
        self.spec = spec
        self.product_search = product_search
        # The next subgoal on an accepting run of the optimistic graph (observe); None: none known.
        self.preferred: CellId | None = None
        A = spec.automaton
        self.cells = tuple(cells)
        self._letter = {c: spec.letter_index(c) for c in self.cells}
        # Distances over the letters that occur: a letter no cell carries cannot be read.
        self.distance = A.distances(set(self._letter.values()))
        self.q = A.initial
        self.states: list[int] = []  # automaton state after each entered cell (aligned with the trace)
        self.last: CellId | None = None

    # ------------------------------------------------------------------ the trace
    def successor(self, cell: CellId, q: int | None = None) -> int:
        """The automaton state after entering ``cell`` from ``q`` (default: the current state)."""
        return self.spec.automaton.delta[self.q if q is None else q][self._letter[cell]]

    def on_enter(self, cell: CellId) -> str | None:
        """Read the letter of the cell just entered; a reason when the trace can no longer be accepted."""
        was = self.q
        self.q = self.successor(cell)
        self.states.append(self.q)
        self.last = cell
        if self.q not in self.distance:
            labels = ", ".join(sorted(self.spec.labelling.letter(cell))) or "no label"
            return (f"entering {cell} ({labels}) moved the automaton from {self.state_text(was)} to "
                    f"{self.state_text(self.q)}: {self.spec.formula!r} can no longer be satisfied")
        return None

    def state_text(self, q: int | None = None) -> str:
        """Automaton state ``q`` (default: the current one) with what it means for the mission:
        ``"q2 (accepting)"``, ``"q1 (at least 2 more cells to enter)"`` or ``"q3 (no accepting
        continuation)"`` -- the legend an ending needs, since the numbers themselves are the
        translator's."""
        q = self.q if q is None else q
        d = self.distance.get(q)
        if q in self.spec.automaton.accepting:
            return f"q{q} (accepting)"
        if d is None:
            return f"q{q} (no accepting continuation)"
        return f"q{q} (at least {d} more cell{'s' if d != 1 else ''} to enter)"

    @property
    def accepted(self) -> bool:
        """Whether the trace so far satisfies the formula."""
        return self.q in self.spec.automaton.accepting

    @property
    def violated(self) -> bool:
        """Whether the trace can no longer satisfy the formula."""
        return self.q not in self.distance

    # ------------------------------------------------------------------ the Goal protocol
    def is_goal(self, cell: CellId) -> bool:
        """For the cell the trace ends in: whether the trace is accepted; for another cell: whether entering it would make it so."""
        q = self.q if cell == self.last else self.successor(cell)
        return q in self.spec.automaton.accepting

    def forbidden(self, cell: CellId) -> bool:
        """Whether entering ``cell`` now would leave no way to satisfy the formula."""
        return self.successor(cell) not in self.distance

    def goal_cells(self, cells: Iterable[CellId]) -> list[CellId]:
        """The cells whose entry brings the automaton strictly closer to acceptance (the next subgoals)."""
        d = self.distance.get(self.q)
        if d is None:
            return []
        if d == 0:
            return [self.last] if self.last is not None else []
        closer = [c for c in cells if self.distance.get(self.successor(c), d) < d]
        if self.preferred is not None and self.preferred in closer:
            return [self.preferred]
        return closer

    def observe(self, edges: Mapping[tuple[CellId, CellId], float], current: CellId) -> None:
        """Choose the next subgoal on an accepting run of the product over ``edges``, if one exists.

        Called by the loop before each planning step with the optimistic graph (ABSENT edges
        left out). The subgoal is the first cell of the cheapest accepting run
        (:func:`~prts_verify.specs.product.accepting_run`) whose entry brings the automaton
        strictly closer to acceptance: a subgoal from which the later stages are still
        reachable, rather than the nearest one. Without a run (or with ``product_search``
        off) :meth:`goal_cells` offers every closer cell, as before.

        Parameters
        ----------
        edges : mapping (source, target) -> weight
            The optimistic graph.
        current : CellId
            The cell the robot is in.
        """
        self.preferred = None
        d = self.distance.get(self.q)
        if not self.product_search or not d:
            return
        from prts_verify.specs.product import accepting_run

        run = accepting_run(self.spec, current, edges, q=self.q)
        if run is None:
            return
        for c, q in zip(run.cells[1:], run.states[1:]):
            if self.distance.get(q, d) < d:
                self.preferred = c
                return

    def approach_target(self, cell: CellId) -> bool:
        """Whether the final approach to ``x*`` runs once the trace is accepted in ``cell``."""
        return self.spec.ends_in_target and cell in self.spec.labelling.cells.get(TARGET, ())

    def describe(self) -> str:
        """A one-line description for logs."""
        return f"specification {self.spec.formula!r} (automaton state {self.state_text()})"
