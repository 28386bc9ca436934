"""Worlds for a problem's missions: the ODE world (exact ``f, g``) and the MuJoCo world.

:func:`make_world` builds the world and states every assumption a mission relies on:

- ``ode``: the problem's own ``f(x) + g(x) u`` integrated by scipy; the Lipschitz
  constants are the problem's stated ones (checkable with ``prts-verify lipschitz``) and the
  ground truth of Fig. 1 (left) is the edge set under the true centre linearizations.
- ``mujoco``: a mobile robot on seeded bumpy terrain with friction patches, whose unknown
  dynamics are what terrain and friction make of the velocity commands. With ``drift=True``
  the world also applies the paper's drift field and input map as a velocity current, so
  that MuJoCo and ODE missions of one problem compare; it is not the default because that
  current (about 4.5 m/s against commands of at most 5) leaves the robot almost no
  authority, and identification in MuJoCo needs steps of 20 ms for the velocity servo to
  settle, in which the current carries the robot across a cell wherever it cannot be held
  (the west half of the box): the planner then ends with ``no_path`` (reported in the
  README). The world has no
  analytic ``f, g``: its Lipschitz constants are *estimated by probing*
  (:func:`prts_verify.envs.mujoco_world.estimate_lipschitz`) and multiplied by a documented
  safety factor (default 2); every MuJoCo guarantee is relative to that assumption. The
  ground truth of Fig. 1 (left) in this world is the edge set under models *identified* at
  each cell centre (:func:`identified_ground_truth`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from prts_verify.dynamics.sysid import identify
from prts_verify.errors import DimensionError
from prts_verify.graph import EdgeClass
from prts_verify.problems import Problem
from prts_verify.reach import ControlSet, classify_edges, ground_truth

__all__ = ["WorldSetup", "make_world", "identified_ground_truth", "true_ground_truth", "MUJOCO_SAFETY"]

#: Safety factor applied to probed Lipschitz estimates in MuJoCo missions (an engineering
#: margin for curvature between probe points and friction seams; a judgement, not a bound).
MUJOCO_SAFETY = 2.0

#: Tikhonov weight on ``A`` in MuJoCo identifications (contact chatter of ~0.03 m/s makes an
#: unregularized ``A`` fit noise; see :func:`prts_verify.dynamics.sysid.fit_affine`).
MUJOCO_RIDGE = 0.1


@dataclass(frozen=True, eq=False)
class WorldSetup:
    """A world with what a mission needs to know about it."""

    env: Any
    name: str
    true_system: Any | None
    L_df: float
    L_g: float
    sysid_dt: float
    notes: tuple[str, ...] = field(default=())
    sysid_ridge: float = 0.0


def _box(problem: Problem) -> tuple[np.ndarray, np.ndarray]:
    V = np.asarray(problem.partition.domain.vertices_float)
    return V.min(axis=0), V.max(axis=0)


def make_world(
    problem: Problem,
    env: str = "ode",
    *,
    seed: int = 0,
    drift: bool = False,
    safety: float = MUJOCO_SAFETY,
    probe_grid: int = 5,
) -> WorldSetup:
    """Build the world ``env`` ("ode" or "mujoco") for ``problem`` (see module docstring).

    Raises
    ------
    DimensionError
        An unknown world, or a MuJoCo world for a problem that is not planar with two inputs.
    """
    lo, hi = _box(problem)
    if env == "ode":
        from prts_verify.envs.ode_world import ODEWorld

        system = problem.system()
        return WorldSetup(ODEWorld(system, domain=(lo, hi)), "ode", system, problem.L_df, problem.L_g, 0.001)
    if env == "mujoco":
        if problem.n != 2 or problem.m != 2:
            raise DimensionError(
                f"the MuJoCo world is a planar robot with two commands; the problem has n={problem.n}, m={problem.m}"
            )
        from prts_verify.envs.mujoco_world import MuJoCoWorld, estimate_lipschitz

        # A stiff velocity servo (5 ms time constant) keeps the single-integrator abstraction
        # honest at the identification step of 20 ms; the world's default (20 ms) makes the
        # measured velocity lag the command by a third of a step.
        kw: dict[str, Any] = {"seed": seed, "servo_rate": 200.0}
        notes = [f"MuJoCo terrain seed {seed}"]
        if drift:
            kw.update(drift="paper", input_map="paper")
            notes.append("the paper's drift field and input map act as a velocity current")
        world = MuJoCoWorld(lo, hi, **kw)
        est = estimate_lipschitz(world, lo, hi, grid=(probe_grid, probe_grid), seed=seed)
        L_df, L_g = est.with_safety(safety)
        notes.append(
            f"Lipschitz constants estimated by probing: L_df ~ {est.L_df:.3g}, L_g ~ {est.L_g:.3g}; "
            f"assumed x{safety:g}: L_df = {L_df:.3g}, L_g = {L_g:.3g}"
        )
        return WorldSetup(world, "mujoco", None, L_df, L_g, 2 * world.control_dt, tuple(notes), sysid_ridge=MUJOCO_RIDGE)
    raise DimensionError(f"unknown world {env!r}: expected 'ode' or 'mujoco'")


def true_ground_truth(problem: Problem, system: Any = None, *, soundness: str = "pwa",
                      L_df: float | None = None, L_g: float | None = None) -> list[tuple[Any, Any]]:
    """The ground-truth edges of a problem *at a soundness level*.

    ``"pwa"``: the vertex conditions under the true centre linearizations
    (:func:`prts_verify.reach.ground_truth`, Fig. 1 left). ``"nonlinear"``: the same
    linearizations classified with the nonlinear margin ``rho`` (SPEC section 1) -- the edges a
    planner working at ``nonlinear`` can ever certify, even with a perfect model. A sweep at
    ``nonlinear`` draws its pairs from this set and counts sink entries against it; drawing them
    from the ``pwa`` set would count tasks that no certified plan can solve (on the paper's grid
    888 of the 1041 ``pwa`` edges survive).
    """
    system = problem.system() if system is None else system
    P_u = ControlSet.from_polytope(problem.P_u)
    gt = ground_truth(problem.partition, system, P_u, name=problem.name)
    if soundness == "pwa":
        return gt.existing
    verdicts = classify_edges(problem.partition, gt.models, P_u, soundness=soundness,
                              L_df=problem.L_df if L_df is None else L_df, L_g=problem.L_g if L_g is None else L_g)
    return [e for e, v in verdicts.items() if v.edge_class is EdgeClass.CERTAIN]


def identified_ground_truth(
    problem: Problem,
    world: Any,
    *,
    samples: int = 100,
    dt: float = 0.01,
    u_scale: float = 0.5,
    seed: int = 0,
    ridge: float = 0.0,
) -> list[tuple[Any, Any]]:
    """Edges whose vertex conditions hold under models identified at every cell centre.

    The ground truth of a world without analytic ``f, g`` (Fig. 1 left for MuJoCo): the world
    is reset at each cell centre and identified there (Algorithm 2), then every candidate
    edge is classified under its source's identified model.
    """
    part = problem.partition
    P_u = ControlSet.from_polytope(problem.P_u)
    V = np.asarray(problem.P_u.vertices_float)
    models = {}
    import sys

    from tqdm import tqdm

    for k, cid in enumerate(tqdm(part.cells, desc="ground truth", unit="cell", disable=not sys.stderr.isatty())):
        center = part.center_float(cid)
        P = part.cell(cid)
        world.reset(center, seed=seed + k)
        ident = identify(
            world,
            center=center,
            samples=samples,
            dt=dt,
            u_scale=u_scale,
            seed=seed + k,
            cell=(np.asarray(P.A_float), np.asarray(P.b_float)),
            u_bounds=(V.min(axis=0), V.max(axis=0)),
            ridge=ridge,
        )
        models[cid] = ident.model
    verdicts = classify_edges(part, models, P_u)
    return [e for e, v in verdicts.items() if v.edge_class is EdgeClass.CERTAIN]
