"""Algorithm 2 in one cell as the mission runs it: the fit, its data bound, and the cell's own edges.

:class:`Identifier` identifies a cell from the world (:func:`prts_verify.dynamics.sysid.identify`),
attaches the data-driven error bound of the fit when the settings and the world allow it
(``PlannerConfig.model_bounds``; docs/reach.md#identified-models), decides the cell's own edges
under that model, and samples on while the bound is what leaves an own edge undecided
("identification that earns its bound"). Data that bound nothing decide nothing: the own edges
of such a model stay UNCERTAIN. The mission (:mod:`prts_verify.planning.algorithm1`) keeps the
state, the log and the graph update.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from prts_verify.dynamics.affine import AffineModel
from prts_verify.dynamics.data_bounds import identification_enclosure, velocity_error_lower_bound
from prts_verify.dynamics.sysid import Identification, identify, merge_identifications
from prts_verify.envs.base import Environment
from prts_verify.errors import IdentificationError
from prts_verify.graph import EdgeClass
from prts_verify.numeric import VELOCITY_REFUTE_RTOL
from prts_verify.planning.config import PlannerConfig
from prts_verify.problems import Problem
from prts_verify.reach import ControlSet, classify_edges

__all__ = ["CellIdentification", "Identifier"]


@dataclass(frozen=True, eq=False)
class CellIdentification:
    """One cell identified: the raw fit ``ident``, the ``model`` the vertex rows use (the fit, or
    its minimax estimate with the data bound as enclosure), the cell's ``own`` edge verdicts,
    the log's ``bound_note``, whether the verdicts may be ``decisive``, and the sampling
    ``rounds``."""

    ident: Identification
    model: AffineModel
    own: dict
    bound_note: dict
    decisive: bool
    rounds: int


@dataclass(frozen=True, eq=False)
class Identifier:
    """How a mission identifies its cells (Algorithm 2 with the data bound of docs/reach.md).

    Parameters
    ----------
    problem, env, cfg
        The problem, the world and the mission settings.
    P_u : ControlSet
        The control set of the vertex rows.
    L_df, L_g
        The Lipschitz constants the mission uses (the settings' or the problem's).
    """

    problem: Problem
    env: Environment
    cfg: PlannerConfig
    P_u: ControlSet
    L_df: float
    L_g: float

    @property
    def part(self) -> Any:
        """The problem's partition."""
        return self.problem.partition

    @property
    def L_dg(self) -> Any:
        """The problem's Lipschitz constant of ``dg`` (None when not stated)."""
        return self.problem.L_dg

    def run(self, cell: Any, *, seed: int, next_seed: int, prior: AffineModel | None, base: Any,
            anchor_ridge: float) -> CellIdentification:
        """Identify ``cell``: one fit (``seed``), then more rounds (``next_seed + 104729 k``) while
        the bound is what keeps an own edge undecided and ``sysid_rounds`` allows.

        ``base``: the transit law the excitation is added to (then no further rounds: the state is
        leaving); ``prior``/``anchor_ridge``: the previous cell's model and the ridge toward its
        ``A`` (a transit's fit leans on it). Raises :class:`~prts_verify.errors.IdentificationError`
        when the first fit fails.
        """
        cfg, part, problem = self.cfg, self.part, self.problem
        P = part.cell(cell)
        center = part.center_float(cell)
        bounded = self.bounds_active()
        # a bound shrinks with the inputs' spread: with bounds on, excite over P_u (never less than asked)
        lo_u, hi_u = problem.P_u.box_float
        pu_half_width = float(np.min(hi_u - lo_u)) / 2.0
        u_scale = max(cfg.sysid_u_scale, pu_half_width) if bounded else cfg.sysid_u_scale
        run = dict(center=center, samples=cfg.sysid_samples, dt=cfg.sysid_dt, u_scale=u_scale,
                   cell=(np.asarray(P.A_float), np.asarray(P.b_float)), u_bounds=problem.P_u.box_float,
                   ridge=cfg.sysid_ridge, hold=cfg.sysid_hold)
        ident = identify(self.env, seed=seed, prior=prior, base=base, anchor_ridge=anchor_ridge, **run)
        model, bound_note, decisive = self._bounded_model(ident)
        own_edges = [(cell, t) for t in part.neighbors(cell).values()]
        own = self._own_verdicts(model, own_edges, decisive, bound_note)
        rounds = 1
        # Identification that earns its bound: while the enclosure is what keeps an edge of this
        # cell undecided, sample on from where the state is (a transit is leaving: it cannot)
        while (bounded and base is None and rounds < cfg.sysid_rounds and bound_note.get("E_A") is not None
               and self._enclosure_blocks(ident.model, own, own_edges)):
            try:
                more = identify(self.env, seed=next_seed + 104729 * rounds, prior=model, **run)
                ident = merge_identifications(ident, more, ridge=cfg.sysid_ridge)
            except IdentificationError:
                break
            rounds += 1
            model, bound_note, decisive = self._bounded_model(ident)
            own = self._own_verdicts(model, own_edges, decisive, bound_note)
        if bounded:
            bound_note["rounds"] = rounds
        return CellIdentification(ident, model, own, bound_note, decisive, rounds)

    def bounds_active(self) -> bool:
        """Whether identified models get their data bound here (``model_bounds`` and the world)."""
        return self.cfg.model_bounds != "off" and callable(getattr(self.env, "velocity_errors", None))

    def _enclosure_blocks(self, fitted: AffineModel, own: dict, edges: list) -> bool:
        """Whether the bound is what leaves an edge undecided: the fitted numbers alone decide an
        edge that is UNCERTAIN with the bound (more data can then narrow it)."""
        open_edges = [e for e in edges if own[e].edge_class is EdgeClass.UNCERTAIN]
        if not open_edges:
            return False
        bare = classify_edges(self.part, {edges[0][0]: fitted}, self.P_u, soundness=self.cfg.soundness,
                              L_df=self.L_df, L_g=self.L_g, edges=open_edges, backend=self.cfg.lp_backend)
        return any(v.edge_class is not EdgeClass.UNCERTAIN for v in bare.values())

    def _own_verdicts(self, model: AffineModel, edges: list, decisive: bool, bound_note: dict) -> dict:
        """The cell's own edges under its model; all UNCERTAIN when its data bound nothing."""
        own = classify_edges(self.part, {edges[0][0]: model}, self.P_u, soundness=self.cfg.soundness, L_df=self.L_df,
                             L_g=self.L_g, edges=edges, backend=self.cfg.lp_backend)
        if decisive:
            return own
        # data that bound nothing decide nothing: the verdicts would hold for the fitted numbers only
        why = f"identification bound: {bound_note.get('reason', 'none')}"
        return {e: (v.replace(edge_class=EdgeClass.UNCERTAIN, certificate=None, reason=why)
                    if v.edge_class is not EdgeClass.UNCERTAIN else v) for e, v in own.items()}

    def _bounded_model(self, ident: Any) -> tuple[AffineModel, dict, bool]:
        """The identified model with its data-driven enclosure (``PlannerConfig.model_bounds``).

        Returns the model the rows use, the log's note on the bound, and whether its verdicts
        may be decisive (False: the bound was required and the data bound nothing)."""
        mode = self.cfg.model_bounds
        if mode == "off":
            return ident.model, {"mode": "off"}, True
        probe = getattr(self.env, "velocity_errors", None)
        eps = probe(ident.X, ident.U, ident.Xdot) if callable(probe) else None
        if eps is None:
            note = {"mode": mode, "reason": "the world gives no bound on its velocity measurements"}
            # "auto": the verdicts hold for the fitted numbers (the log says so); "on": nothing decided
            return ident.model, note, mode == "auto"
        # the world's bound is an assumption (stated, or the ODE world's own): the samples can refute
        # it -- then no affine model within the stated constants explains them, and nothing is decided
        lower = velocity_error_lower_bound(ident.X, ident.U, ident.Xdot, ident.center, L_df=self.L_df, L_g=self.L_g)
        eps_max = float(np.max(eps)) if np.size(eps) else 0.0
        if lower > eps_max + VELOCITY_REFUTE_RTOL * (1.0 + float(np.max(np.abs(ident.Xdot)))):
            note = {"mode": mode, "velocity_error_max": eps_max, "velocity_error_lower": lower,
                    "reason": f"the samples refute the world's velocity error bound: they need at least {lower:.3g}, "
                              f"the world gives {eps_max:.3g}"}
            return ident.model, note, False
        # the minimax estimate: the linear fit whose own bound is smallest (it leans on the samples
        # near the centre, where the Lipschitz residual is small); its numbers are the model
        db = identification_enclosure(ident.X, ident.U, ident.Xdot, ident.center, L_df=self.L_df, L_g=self.L_g,
                                      velocity_error=eps, bilinear=ident.bilinear, L_dg=self.L_dg,
                                      estimator="minimax")
        note = {"mode": mode, **db.summary(), "velocity_error_max": eps_max}
        if db.enclosure is None:
            return ident.model, note, False
        A, B, c = db.fit
        diag = {**ident.model.diagnostics, "estimator": "minimax"}
        return AffineModel(A=A, B=B, c=c, x_e=ident.center, source="identified", diagnostics=diag,
                           enclosure=db.enclosure), note, True
