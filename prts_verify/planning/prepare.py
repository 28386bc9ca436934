"""Composing a mission: the world, its settings under one precedence rule, and its ground truth.

The command line (``prts-verify mission``) and the sweep (``prts-verify sweep``) both build their
missions here, so a key of the problem file has the same effect in both. The settings of a
mission (:class:`~prts_verify.planning.PlannerConfig`) come from four places; a later one wins:

1. the defaults of :class:`~prts_verify.planning.PlannerConfig`;
2. what the world needs (:attr:`WorldSetup.planner_overrides`: its identification step and
   excitation, time budgets, probed Lipschitz constants) -- defaults for *this* world;
3. the problem file's ``[mission]`` table (``sysid_dt``, ``sysid_u_scale``, ``gamma``, ...): the
   user's statement about *this* problem, so it overrides the world's defaults;
4. the settings stated for this run (command-line flags, the sweep's axes); ``None`` means
   "not stated" and keeps the earlier value.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from prts_verify.planning.algorithm1 import Mission
from prts_verify.planning.config import PlannerConfig
from prts_verify.planning.observer import Evaluation
from prts_verify.planning.worlds import WorldSetup, make_world
from prts_verify.problems import Problem

__all__ = ["PreparedMission", "prepare_mission"]


@dataclass(frozen=True, eq=False)
class PreparedMission:
    """A world, the mission's settings and the world's ground truth, ready to run.

    ``ground_truth_edges`` is the identified ground truth of a world without analytic ``f, g``
    (``None`` for the ODE world, whose ground truth comes from ``setup.true_system``, or when
    not asked for).
    """

    problem: Problem
    setup: WorldSetup
    config: PlannerConfig
    ground_truth_edges: list[tuple[Any, Any]] | None

    def mission(self, *, progress: Callable[[str], None] | None = None, start: Any = None, target: Any = None,
                goal: Any = None) -> Mission:
        """The mission's state machine (:class:`~prts_verify.planning.algorithm1.Mission`).

        Parameters
        ----------
        progress : callable, optional
            Receives one line per iteration.
        start, target : array_like, optional
            Override the problem file's ``x_0`` and ``x*`` (a sweep's pair).
        goal : Goal, optional
            A goal other than the target cell (a specification's).
        """
        evaluation = Evaluation(system=self.setup.true_system, edges=self.ground_truth_edges)
        return Mission(self.problem, self.setup.env, self.config, env_name=self.setup.name, evaluation=evaluation,
                       progress=progress, start=start, target=target, goal=goal)


def prepare_mission(
    problem: Problem,
    env: str = "ode",
    *,
    seed: int | None = None,
    settings: Mapping[str, Any] | None = None,
    drift: bool = False,
    robot: str = "rover",
    world_options: Mapping[str, Any] | None = None,
    ground_truth: bool = True,
    on_world: Callable[[WorldSetup], None] | None = None,
    on_ground_truth: Callable[[], None] | None = None,
) -> PreparedMission:
    """Build the world ``env`` for ``problem`` and the mission's settings (precedence: module doc).

    Parameters
    ----------
    problem : Problem
        The problem; its ``[mission]`` table overrides the world's defaults.
    env : str
        A registered world (``"ode"``, ``"mujoco"``).
    seed : int, optional
        The mission's seed (the world's terrain and the planner's); default the problem file's.
    settings : mapping, optional
        :class:`~prts_verify.planning.PlannerConfig` fields stated for this run; they win over
        everything else, ``None`` values are ignored.
    drift, robot : optional
        The MuJoCo terrain world's options (:func:`~prts_verify.planning.worlds.make_world`).
    world_options : mapping, optional
        Further keywords of :func:`~prts_verify.planning.worlds.make_world` (``probe_grid``,
        ``safety``).
    ground_truth : bool
        Identify the ground truth of a world without analytic ``f, g`` (one identification per
        cell centre, cached per process).
    on_world : callable, optional
        Called with the world as soon as it is built (to print its notes).
    on_ground_truth : callable, optional
        Called before the ground truth's identifications start (a progress line).
    """
    if seed is None:
        seed = problem.mission.seed if problem.mission is not None else 0
    setup = make_world(problem, env, seed=seed, drift=drift, robot=robot, **dict(world_options or {}))
    if on_world is not None:
        on_world(setup)
    stated = {k: v for k, v in (settings or {}).items() if v is not None}
    config = PlannerConfig.from_problem(problem, defaults=setup.planner_overrides, **{"seed": seed, **stated})
    gt_edges = None
    if setup.true_system is None and ground_truth:
        if on_ground_truth is not None:
            on_ground_truth()
        gt_edges = setup.ground_truth(problem, seed=seed)
    return PreparedMission(problem, setup, config, gt_edges)
