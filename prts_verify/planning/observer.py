"""The mission's observer: what an evaluation measures and the planner must never read.

A sink entry is a move of the state into a cell from which the goal is unreachable in the
ground-truth graph, out of a cell from which it was reachable (docs/specification.md#sink-entries).
Only the observer knows the ground truth; the mission loop reports every entry to it and writes
what it returns into the log, and the planner sees neither (its :class:`SearchView` has no
ground truth).

The mission never holds the true system: it receives an :class:`Evaluation`, which answers the
two questions an evaluation asks of the truth (the ground-truth edges at the mission's
soundness level, and how far an identified model is from the true linearization) and nothing
else.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np

from prts_verify.cells import cell_to_json, hop_distances
from prts_verify.errors import DimensionError
from prts_verify.graph import EdgeClass
from prts_verify.reach import ControlSet, classify_edges, ground_truth

__all__ = ["Evaluation", "SinkObserver", "cells_reaching", "ground_truth_edges_at"]


def ground_truth_edges_at(part: Any, true_system: Any, P_u: ControlSet, *, soundness: str, L_df: float, L_g: float,
                          name: str = "") -> list[tuple[Any, Any]]:
    """The ground-truth edges at the mission's own soundness level.

    Under ``"nonlinear"`` an edge of the pwa ground truth that no nonlinear certificate can
    cover is not a way out of a sink, so the edges are those CERTAIN at that level under the
    true centre linearizations.

    Parameters
    ----------
    part, true_system, P_u :
        The partition, the known ``f, g`` and the control set.
    soundness : str
        ``"pwa"`` or ``"nonlinear"``.
    L_df, L_g : float
        The Lipschitz constants of the nonlinear margin.
    name : str
        Names the ground truth (its cache and messages).
    """
    gt = ground_truth(part, true_system, P_u, name=name)
    if soundness == "pwa":
        return list(gt.existing)
    nl = classify_edges(part, gt.models, P_u, soundness=soundness, L_df=L_df, L_g=L_g)
    return [e for e, v in nl.items() if v.edge_class is EdgeClass.CERTAIN]


def cells_reaching(edges: Iterable[tuple[Any, Any]], goals: Iterable[Any]) -> set[Any]:
    """Cells from which some goal cell is reachable along ``edges`` (goals included)."""
    return set(hop_distances(edges, goals, reverse=True))


class SinkObserver:
    """Counts the sink entries of a mission against its ground-truth edges.

    Under a specification the question is asked in the product of the ground truth with the
    automaton: a move ``(a, q_a) -> (c, q_c)`` (each cell with the automaton state after it) is a
    sink entry when an accepting run exists from ``(a, q_a)`` and none from ``(c, q_c)``. Asking
    it of the cells alone against the first subgoal would count every move away from a waypoint
    already visited.

    Parameters
    ----------
    edges : iterable of (s, t)
        The ground-truth edges.
    goals : iterable
        The goal cells (a plain reach mission).
    spec : Specification, optional
        The mission's specification: sink entries are judged in the product
        (:func:`prts_verify.specs.product.accepting_distances`) and :meth:`entry` needs the
        automaton states.
    cells : iterable, optional
        The partition's cells (an accepting cell without edges still counts).
    """

    def __init__(self, edges: Iterable[tuple[Any, Any]], goals: Iterable[Any], *, spec: Any = None,
                 cells: Iterable[Any] = ()) -> None:
        self.edges = [(s, t) for s, t in edges]
        self.spec = spec
        if spec is None:
            self.good = cells_reaching(self.edges, goals)
            self.good_states: set[tuple[Any, int]] | None = None
        else:
            from prts_verify.specs.product import accepting_distances

            self.good_states = set(accepting_distances(spec, self.edges, cells))
            self.good = {c for c, _q in self.good_states}

    def entry(self, a: Any, cell: Any, *, planned: bool, iteration: int, move_kind: str | None,
              states: tuple[int, int] | None = None) -> dict[str, Any] | None:
        """The record of a sink entry when the move ``a -> cell`` is one, else ``None``.

        Parameters
        ----------
        a, cell :
            The cell left and the cell entered.
        planned : bool
            Whether the planner chose the move (``False``: a drift or an unplanned exit).
        iteration : int
            The loop's iteration of the move.
        move_kind : str or None
            The planner's move kind, for a planned move.
        states : (int, int), optional
            Under a specification: the automaton state after ``a`` and after ``cell``.
        """
        if self.good_states is not None:
            if states is None:
                raise DimensionError("SinkObserver: a specification's sink entries need the automaton states")
            qa, qc = states
            if (a, qa) in self.good_states and (cell, qc) not in self.good_states:
                return {"from": cell_to_json(a), "to": cell_to_json(cell), "planned": planned, "iteration": iteration,
                        "move_kind": move_kind, "automaton": [int(qa), int(qc)]}
            return None
        if a in self.good and cell not in self.good:
            return {"from": cell_to_json(a), "to": cell_to_json(cell), "planned": planned, "iteration": iteration,
                    "move_kind": move_kind}
        return None


class Evaluation:
    """What an evaluation knows of the truth, for the log only (the mission never plans with it).

    Parameters
    ----------
    system : ControlAffineSystem, optional
        The true ``f, g`` (the ODE world): the ground truth is computed from it and every
        identification's error against the true linearization is recorded.
    edges : iterable of (s, t), optional
        A ground-truth edge set given as it is (a world without analytic ``f, g``, e.g.
        :func:`prts_verify.planning.worlds.identified_ground_truth`); used when there is no
        ``system`` or the settings turn its ground truth off.
    """

    def __init__(self, *, system: Any = None, edges: Iterable[tuple[Any, Any]] | None = None) -> None:
        self._system = system
        self._edges = None if edges is None else [(s, t) for s, t in edges]

    def ground_truth_edges(self, part: Any, P_u: ControlSet, *, compute: bool, soundness: str, L_df: float,
                           L_g: float, name: str = "") -> list[tuple[Any, Any]] | None:
        """The ground-truth edges at the mission's soundness level (:func:`ground_truth_edges_at`),
        or the given ones, or None when neither is known.

        Parameters
        ----------
        part, P_u :
            The partition and the control set.
        compute : bool
            Whether to compute them from the true system (``PlannerConfig.ground_truth``).
        soundness, L_df, L_g, name :
            As for :func:`ground_truth_edges_at`.
        """
        if self._system is not None and compute:
            return ground_truth_edges_at(part, self._system, P_u, soundness=soundness, L_df=L_df, L_g=L_g, name=name)
        return None if self._edges is None else list(self._edges)

    def model_error(self, center: np.ndarray, model: Any) -> dict[str, float] | None:
        """How far an identified ``model`` is from the true linearization at ``center`` (spectral
        norms of the ``A`` and ``B`` differences, and the velocity difference at the centre with
        ``u = 0``); None without a true system.

        Parameters
        ----------
        center : (n,) float array
            The cell centre the model was identified around.
        model : AffineModel
            The identified model.
        """
        if self._system is None:
            return None
        lin = self._system.linearize(center)
        zero = np.zeros(model.B.shape[1])
        return {
            "A": float(np.linalg.norm(model.A - lin.A, 2)),
            "B": float(np.linalg.norm(model.B - lin.B, 2)),
            "c_local": float(np.linalg.norm(model.velocity(center, zero) - lin.velocity(center, zero))),
        }
