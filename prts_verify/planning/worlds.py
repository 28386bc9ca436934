"""Worlds for a problem's missions, registered by name with their planner overrides.

:func:`make_world` builds the world ``env`` of :data:`WORLDS` and states every assumption a
mission relies on:

- ``ode``: the problem's own ``f(x) + g(x) u`` integrated by scipy; the Lipschitz constants
  are the problem's stated ones (checkable with ``prts-verify lipschitz``) and the ground
  truth of Fig. 1 (left) is the edge set under the true centre linearizations.
- ``mujoco``: a MuJoCo model. With a ``[world.mujoco]`` table in the problem file, the
  user's own MJCF model (:class:`prts_verify.envs.mjcf_world.MJCFWorld`). Otherwise the
  generated terrain robot, and only for problems whose state is its planar position (two
  states, two commands); any other problem is a :class:`~prts_verify.errors.WorldError`,
  never a silent substitute. The terrain robot is the force-limited rover by default
  (``robot="servo"``: the earlier stiff velocity servo, for comparison). With
  ``drift=True`` the problem's drift field f and input map g act as a current and a command map
  (see ``docs/mujoco_world.md`` for what that leaves of the robot's authority). A MuJoCo
  world has no analytic ``f, g``: its Lipschitz constants are *estimated by probing*
  (:func:`prts_verify.envs.probe.estimate_lipschitz`) and multiplied by a documented
  safety factor (default 2); every MuJoCo guarantee is relative to that assumption. The
  probe runs on the very world the mission then uses (:func:`probe_world`, the same
  construction and seed), and ``prts-verify lipschitz --env mujoco`` reports it. The
  ground truth of Fig. 1 (left) in this world is the edge set under models *identified* at
  each cell centre (:meth:`WorldSetup.ground_truth`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from prts_verify.cells import cell_to_json
from prts_verify.dynamics.data_bounds import velocity_error_lower_bound
from prts_verify.dynamics.sysid import identify
from prts_verify.errors import DimensionError, WorldError
from prts_verify.graph import EdgeClass
from prts_verify.planning.observer import ground_truth_edges_at
from prts_verify.problems import Problem
from prts_verify.reach import ControlSet, classify_edges

__all__ = [
    "MUJOCO_SAFETY",
    "MUJOCO_RIDGE",
    "ProbeReport",
    "WorldEntry",
    "WorldOptions",
    "WorldSetup",
    "WORLDS",
    "identification_errors",
    "identified_ground_truth",
    "make_world",
    "probe_world",
    "register_world",
    "true_ground_truth",
]

#: Safety factor applied to probed Lipschitz estimates in MuJoCo missions (an engineering
#: margin for curvature between probe points and friction seams; a judgement, not a bound).
MUJOCO_SAFETY = 2.0

#: Tikhonov weight on ``A`` in MuJoCo identifications (contact chatter makes an
#: unregularized ``A`` fit noise; see :func:`prts_verify.dynamics.sysid.fit_affine`).
MUJOCO_RIDGE = 0.1


@dataclass(frozen=True)
class WorldOptions:
    """What the command line (or a caller) chooses about a world."""

    seed: int = 0
    drift: bool = False
    safety: float = MUJOCO_SAFETY
    probe_grid: int = 5
    robot: str = "rover"


@dataclass(frozen=True, eq=False)
class ProbeReport:
    """Lipschitz constants estimated by probing a world, and what the mission assumes."""

    world: str
    L_df_estimate: float
    L_g_estimate: float
    safety: float
    L_df: float
    L_g: float
    probe_points: int
    samples: int
    max_residual: float
    # the smallest velocity error the probe's settled samples are consistent with, under the
    # assumed L_df, L_g (a stated [world] velocity_error below it is refuted)
    velocity_error_lower: float = 0.0

    def refutes(self, velocity_error: float) -> bool:
        """Whether the probe's samples contradict a stated ``[world] velocity_error`` (it is below
        what they need under the assumed constants)."""
        return velocity_error < self.velocity_error_lower

    def lines(self) -> list[str]:
        """The report as lines for the command's notes."""
        return [
            f"Lipschitz constants estimated by probing {self.world}: {self.probe_points} probe points, "
            f"{self.samples} local samples, largest local-fit residual {self.max_residual:.3g}",
            f"  L_df ~ {self.L_df_estimate:.4g}, L_g ~ {self.L_g_estimate:.4g}; assumed x{self.safety:g} (safety factor): "
            f"L_df = {self.L_df:.4g}, L_g = {self.L_g:.4g}",
            f"  velocity measurements: the probe's samples need an error bound of at least "
            f"{self.velocity_error_lower:.3g} under these constants (a stated [world] velocity_error must not be smaller)",
        ]

    def to_json(self) -> dict:
        """The report as a JSON object."""
        return {
            "world": self.world,
            "estimate": {"L_df": self.L_df_estimate, "L_g": self.L_g_estimate},
            "safety_factor": self.safety,
            "assumed": {"L_df": self.L_df, "L_g": self.L_g},
            "probe_points": self.probe_points,
            "samples": self.samples,
            "velocity_error_lower": self.velocity_error_lower,
            "max_residual": self.max_residual,
        }


@dataclass(frozen=True, eq=False)
class WorldSetup:
    """A world with what a mission needs to know about it.

    ``planner_overrides`` are the :class:`~prts_verify.planning.PlannerConfig` fields this
    world needs (identification step and excitation, time budgets, Lipschitz constants);
    ``ground_truth_kwargs`` the identification settings of its Fig. 1 (left) ground truth.
    """

    env: Any
    name: str
    true_system: Any | None
    L_df: float
    L_g: float
    sysid_dt: float
    notes: tuple[str, ...] = field(default=())
    sysid_ridge: float = 0.0
    planner_overrides: Mapping[str, Any] = field(default_factory=dict)
    probe: ProbeReport | None = None
    ground_truth_kwargs: Mapping[str, Any] = field(default_factory=dict)

    def ground_truth(self, problem: Problem, seed: int = 0) -> list[tuple[Any, Any]] | None:
        """Identified ground truth for a world without analytic ``f, g`` (``None`` for the ODE world).

        Cached per process on the world's model, the partition, the seed and the settings: a
        sweep's missions on one world share one ground truth (400 identifications).

        Parameters
        ----------
        problem : Problem
            Its partition and ``P_u``: one identification per cell centre.
        seed : int
            Seed of the identifications (:func:`identified_ground_truth`).
        """
        if self.true_system is not None:
            return None
        kw = dict(self.ground_truth_kwargs)
        kw.setdefault("dt", self.sysid_dt)
        kw.setdefault("ridge", self.sysid_ridge)
        model = getattr(self.env, "mjcf", None) or str(getattr(self.env, "model_path", id(self.env)))
        key = (hashlib.sha256(model.encode()).hexdigest(), repr(problem.partition), repr(problem.raw.get("control_set")),
               int(seed), tuple(sorted(kw.items())))
        if key not in _GT_CACHE:
            _GT_CACHE[key] = identified_ground_truth(problem, self.env, seed=seed, **kw)
        return list(_GT_CACHE[key])


_GT_CACHE: dict[tuple, list] = {}


@dataclass(frozen=True)
class WorldEntry:
    """A named world: ``build(problem, options)`` returns its :class:`WorldSetup`."""

    name: str
    build: Callable[[Problem, WorldOptions], WorldSetup]
    description: str


WORLDS: dict[str, WorldEntry] = {}


def register_world(entry: WorldEntry) -> None:
    """Add (or replace) a world under ``entry.name``."""
    WORLDS[entry.name] = entry


def make_world(
    problem: Problem,
    env: str = "ode",
    *,
    seed: int = 0,
    drift: bool = False,
    safety: float = MUJOCO_SAFETY,
    probe_grid: int = 5,
    robot: str = "rover",
) -> WorldSetup:
    """Build the registered world ``env`` for ``problem`` (see the module docstring).

    Parameters
    ----------
    problem : Problem
        The problem whose box, dynamics (``ode``) or ``[world.mujoco]`` table the world uses.
    env : str
        Name of a world in :data:`WORLDS` (``"ode"``, ``"mujoco"``).
    seed : int
        Mission seed: the MuJoCo terrain is drawn with ``TERRAIN_SEED + seed``, the probe and
        the MJCF world are seeded with it (no effect on the ``ode`` world).
    drift : bool
        MuJoCo terrain robot only: the problem's drift field f and input map g act as a current and a
        command map.
    safety : float
        Factor applied to the probed Lipschitz estimates of a MuJoCo world (default
        :data:`MUJOCO_SAFETY`); the assumed ``L_df, L_g`` of Assumption 2 there.
    probe_grid : int
        Probe points per state axis when estimating those constants (:func:`probe_world`).
    robot : {"rover", "servo"}
        The MuJoCo terrain robot: the force-limited rover or the stiff velocity servo.

    Raises
    ------
    WorldError
        An unknown world, or a world that does not fit the problem (e.g. the MuJoCo terrain
        robot for a problem that is not planar with two commands and has no
        ``[world.mujoco]`` table).
    """
    entry = WORLDS.get(env)
    if entry is None:
        raise WorldError(f"unknown world {env!r}: expected one of {', '.join(sorted(WORLDS))}")
    setup = entry.build(problem, WorldOptions(seed=int(seed), drift=bool(drift), safety=float(safety),
                                              probe_grid=int(probe_grid), robot=str(robot)))
    return _with_velocity_error(setup, problem.velocity_error)


def _with_velocity_error(setup: WorldSetup, eps: float | None) -> WorldSetup:
    """Apply a stated ``[world] velocity_error`` to the world, unless the world's probe refutes it.

    A probed world (MuJoCo) measured the smallest error bound its samples are consistent with
    under the assumed constants (:attr:`ProbeReport.velocity_error_lower`); a stated bound below
    it is an assumption the data already contradict, so the world offers no bound at all and its
    identified models get none (every mission identification checks its own samples as well).
    """
    if eps is None or not hasattr(setup.env, "state_velocity_error"):
        return setup
    lower = setup.probe.velocity_error_lower if setup.probe is not None else None
    if setup.probe is not None and setup.probe.refutes(eps):
        note = (f"[world] velocity_error = {eps:g} REFUTED: the probe's samples need at least {lower:.3g} under the "
                f"assumed L_df, L_g; identified models get no data bound in this world")
    else:
        setup.env.state_velocity_error(eps)
        note = (f"[world] velocity_error = {eps:g}: every measured velocity is taken to be within {eps:g} of f + g u"
                + ("" if lower is None else f" (consistent with the probe, which needs at least {lower:.3g})"))
    return dataclasses.replace(setup, notes=(*setup.notes, note))


# ---------------------------------------------------------------------------- ode
def _build_ode(problem: Problem, opt: WorldOptions) -> WorldSetup:
    from prts_verify.envs.ode_world import ODEWorld

    lo, hi = problem.partition.domain.box_float
    system = problem.system()
    return WorldSetup(ODEWorld(system, domain=(lo, hi)), "ode", system, problem.L_df, problem.L_g, 0.001,
                      planner_overrides=MappingProxyType({"sysid_dt": 0.001}))


register_world(WorldEntry("ode", _build_ode, "the problem's own f, g integrated by scipy"))


# ---------------------------------------------------------------------------- mujoco
#: Settings of each terrain robot: how it is identified and how long its missions may take.
#: The rover settles in 0.1 s and moves at up to 0.5 m/s, so identification steps are 0.3 s
#: (three time constants: the measured velocity is the one the command produces) with
#: excitation of 2 (twice what static friction on firm ground swallows), and budgets are longer.
_TERRAIN_ROBOTS: dict[str, dict[str, Any]] = {
    "rover": dict(
        sysid_dt=0.3, sysid_u_scale=2.0, probe_u_spread=2.0, gt_samples=40,
        # The default (cautious) planner: on the default terrain it reaches the paper's target
        # (49 cells, 3 unintended transitions); the recoverable one now ends no_path after
        # repeated bounces and Algorithm 1 as written ("paper") stuck in the first dead end the
        # terrain makes (a move the identified model certifies but the slope refuses).
        planner=dict(sim_time_budget=6000.0, segment_cap=60.0, segment_floor=2.0, settle_time=1.0,
                     final_time=10.0, final_gain=2.0),
    ),
    "servo": dict(sysid_dt=0.02, sysid_u_scale=0.5, probe_u_spread=1.0, gt_samples=100, planner={}),
    # --drift: a stiff rover (10 ms) whose flat-ground speed is the command, identified in 30 ms
    # steps: in a 4.5 m/s current the ten unsteered first samples of Algorithm 2 already carry
    # it 1.35 m; with the default rover's 0.3 s steps they would carry it 13.5 m, out of the box.
    "rover-drift": dict(sysid_dt=0.03, sysid_u_scale=0.5, probe_u_spread=1.0, gt_samples=100, planner={}),
}


#: The terrain of mission seed ``s`` is drawn with seed ``TERRAIN_SEED + s``. On most terrain
#: seeds the paper's start or target lies on a flank steeper than the rover can hold itself on
#: (of seeds 0-29 only 17, 19, 22 and 23 keep both 2 m neighbourhoods below a slope of 0.4;
#: on seed 0 the start cell drops toward the box corner at up to 1.3 and the mission ends in
#: its first identification). Of those, the paper's mission reaches on 22; on 17 it ends
#: stuck in a mud valley, on 19 stuck against a slope (see docs/mujoco_world.md). Chosen so
#: that the paper's mission is possible at all; sweeps (other seeds, other pairs) see other
#: terrains.
TERRAIN_SEED = 22


def _mismatch(problem: Problem) -> WorldError:
    return WorldError(
        f"--env mujoco: problem {problem.name!r} has {problem.n} states and {problem.m} controls; the MuJoCo "
        "terrain robot is a planar robot (state = its position x1, x2; two commands), and the problem file has "
        "no [world.mujoco] table naming a model of its own. Add a [world.mujoco] table (docs/mujoco_world.md) "
        "or run --env ode; a world never silently replaces the problem's dynamics."
    )


def _terrain_world(problem: Problem, opt: WorldOptions) -> tuple[Any, dict[str, Any], list[str]]:
    """The terrain world of ``problem`` (the construction shared by mission and probe)."""
    from prts_verify.envs.mujoco_world import MuJoCoWorld
    from prts_verify.envs.settings import RobotKind, RobotSettings

    if problem.n != 2 or problem.m != 2:
        raise _mismatch(problem)
    if opt.robot not in _TERRAIN_ROBOTS:
        raise WorldError(f"unknown terrain robot {opt.robot!r}: expected one of {', '.join(_TERRAIN_ROBOTS)}")
    lo, hi = problem.partition.domain.box_float
    spec = _TERRAIN_ROBOTS[opt.robot]
    terrain_seed = TERRAIN_SEED + opt.seed
    notes = [f"MuJoCo terrain seed {terrain_seed} (= {TERRAIN_SEED} + mission seed {opt.seed}), robot {opt.robot}"]
    if opt.robot == "servo":
        # A stiff velocity servo (5 ms time constant) keeps the single-integrator abstraction
        # honest at the identification step of 20 ms.
        robot = RobotSettings(kind=RobotKind.SERVO, servo_rate=200.0)
    elif opt.drift:
        # The paper's f, g are velocities of up to 5 m/s: the command map needs a motor whose
        # flat-ground speed is the command (gain = damping), or no controller could hold
        # against the 4.5 m/s current at all; and a short time constant (see "rover-drift").
        robot = RobotSettings(gain=100.0, damping=100.0)
        spec = _TERRAIN_ROBOTS["rover-drift"]
    else:
        robot = RobotSettings()
    kw: dict[str, Any] = {"seed": terrain_seed, "robot": robot}
    if opt.drift:
        # the problem's own f and g (the paper's for the paper's problem), never a copy of them
        system = problem.system()
        kw.update(drift=lambda x: system.f(x), input_map=lambda x: system.g(x))
        notes.append("the problem's drift field f and input map g act as a current and a command map")
    world = MuJoCoWorld(lo, hi, **kw)
    notes.append(
        f"robot: {robot.kind.value}, time constant {robot.time_constant:.3g} s, top speed {robot.top_speed:.3g} m/s "
        f"on flat ground"
    )
    return world, spec, notes


def true_ground_truth(problem: Problem, system: Any = None, *, soundness: str = "pwa",
                      L_df: float | None = None, L_g: float | None = None) -> list[tuple[Any, Any]]:
    """The ground-truth edges of a problem *at a soundness level*.

    ``"pwa"``: the vertex conditions under the true centre linearizations
    (:func:`prts_verify.reach.ground_truth`, Fig. 1 left). ``"nonlinear"``: the same
    linearizations classified with the nonlinear margin ``rho``
    (docs/specification.md#soundness-levels) -- the edges a planner working at ``nonlinear``
    can ever certify, even with a perfect model. A sweep at ``nonlinear`` draws its pairs from
    this set and counts sink entries against it; drawing them from the ``pwa`` set would count
    tasks that no certified plan can solve (on the paper's grid 888 of the 1041 ``pwa`` edges
    survive).

    Parameters
    ----------
    problem : Problem
        Partition, ``P_u`` and the stated Lipschitz constants.
    system : ControlAffineSystem, optional
        The true dynamics ``f, g`` (default: ``problem.system()``).
    soundness : {"pwa", "nonlinear"}
        The soundness level (docs/specification.md#soundness-levels).
    L_df, L_g : float, optional
        Lipschitz constants of ``grad f`` and ``g`` (Assumption 2) for ``rho`` at
        ``nonlinear``; default the problem's (unused at ``pwa``).
    """
    system = problem.system() if system is None else system
    return ground_truth_edges_at(problem.partition, system, ControlSet.from_polytope(problem.P_u), soundness=soundness,
                                 L_df=problem.L_df if L_df is None else L_df, L_g=problem.L_g if L_g is None else L_g,
                                 name=problem.name)


def mission_outlook(problem: Problem, *, soundness: str = "pwa") -> dict[str, Any]:
    """Whether the problem's own mission can succeed at all, from the ground truth of its ``f, g``.

    ``problem check`` says this before anything runs (a mission toward an unreachable target
    would only end ``no_path`` after its whole budget). Keys: ``start_cell``, ``target_cell``,
    ``start_exits`` (ground-truth edges out of the start cell), ``reachable`` (the target cell
    from the start), ``hops`` (the shortest ground-truth path, or None), ``reachable_cells`` (how
    many cells the start reaches), ``soundness``.

    Parameters
    ----------
    problem : Problem
        With a ``[mission]``.
    soundness : {"pwa", "nonlinear"}
        The level of the ground truth (docs/specification.md#soundness-levels).
    """
    from prts_verify.cells import hop_distances

    if problem.mission is None:
        raise DimensionError("mission_outlook: the problem has no [mission]")
    part = problem.partition
    s0 = part.locate(problem.mission.start_float)
    t0 = part.locate(problem.mission.target_float)
    edges = true_ground_truth(problem, soundness=soundness)
    dist = hop_distances(edges, [s0])
    exits = sum(1 for s, _t in edges if s == s0)
    return {"start_cell": s0, "target_cell": t0, "start_exits": exits, "reachable": t0 in dist,
            "hops": dist.get(t0), "reachable_cells": len(dist), "cells": len(part.cells), "soundness": soundness}


def probe_world(world: Any, problem: Problem, opt: WorldOptions, *, u_spread: float, name: str) -> ProbeReport:
    """Estimate the Lipschitz constants of ``world`` over the problem's box (``opt.probe_grid``
    points per axis, seeded by ``opt.seed``) and apply ``opt.safety``.

    Parameters
    ----------
    world : Environment
        The world the mission then uses (the same construction and seed).
    problem : Problem
        Its state box is probed.
    opt : WorldOptions
        ``probe_grid``, ``seed``, ``safety``.
    u_spread : float
        Half-width of the random commands around the nominal one at each probe point, in
        control units (:func:`prts_verify.envs.probe.estimate_lipschitz`).
    name : str
        How the report names the world (its ``lines()`` and JSON).

    Returns
    -------
    ProbeReport
        The estimates of ``L_df, L_g`` (Assumption 2) and the assumed, safety-scaled values.
    """
    from prts_verify.envs.probe import estimate_lipschitz

    lo, hi = problem.partition.domain.box_float
    n = problem.n
    grid = tuple([opt.probe_grid] * n)
    est = estimate_lipschitz(world, lo, hi, grid=grid, seed=opt.seed, u_spread=u_spread)
    L_df, L_g = est.with_safety(opt.safety)
    eps_lower = max((velocity_error_lower_bound(fit.X, fit.U, fit.Xdot, fit.x0, L_df=L_df, L_g=L_g)
                     for fit in est.fits if fit.X is not None), default=0.0)
    return ProbeReport(name, est.L_df, est.L_g, opt.safety, L_df, L_g, len(est.fits), est.samples, est.max_residual,
                       velocity_error_lower=eps_lower)


def _build_mujoco(problem: Problem, opt: WorldOptions) -> WorldSetup:
    if problem.world is not None:
        return _build_mjcf(problem, opt)
    world, spec, notes = _terrain_world(problem, opt)
    rep = probe_world(world, problem, opt, u_spread=spec["probe_u_spread"], name=f"the MuJoCo terrain world ({opt.robot})")
    notes.extend(rep.lines())
    overrides = dict(spec["planner"])
    overrides.update(L_df=rep.L_df, L_g=rep.L_g, sysid_dt=spec["sysid_dt"], sysid_u_scale=spec["sysid_u_scale"],
                     sysid_ridge=MUJOCO_RIDGE, sysid_hold=True)
    return WorldSetup(world, "mujoco", None, rep.L_df, rep.L_g, spec["sysid_dt"], tuple(notes), sysid_ridge=MUJOCO_RIDGE,
                      planner_overrides=MappingProxyType(overrides), probe=rep,
                      ground_truth_kwargs=MappingProxyType({"u_scale": spec["sysid_u_scale"], "samples": spec["gt_samples"]}))


def _build_mjcf(problem: Problem, opt: WorldOptions) -> WorldSetup:
    from prts_verify.envs.mjcf_world import MJCFWorld

    spec = problem.world
    # Options of the terrain world cannot apply to a user's own model: refuse them rather than
    # run something other than what was asked for.
    if opt.drift:
        raise WorldError(f"--drift applies to the terrain world only; problem {problem.name!r} brings its own MuJoCo "
                         f"model ({spec.model.name}): put a current into the model itself")
    if opt.robot != "rover":
        raise WorldError(f"--robot {opt.robot} applies to the terrain world only; problem {problem.name!r} brings its "
                         f"own MuJoCo model ({spec.model.name})")
    lo, hi = problem.partition.domain.box_float
    world = MJCFWorld(spec, lo, hi, seed=opt.seed)
    notes = [f"MuJoCo model {spec.model.name}: state {', '.join(map(str, spec.state))}; control {', '.join(spec.control)}; "
             f"control period {spec.control_period:g} s"]
    u_lo, u_hi = problem.P_u.box_float
    spread = float(0.5 * np.max(u_hi - u_lo))
    rep = probe_world(world, problem, opt, u_spread=spread, name=f"the MuJoCo model {spec.model.name}")
    notes.extend(rep.lines())
    dt = spec.control_period
    overrides = {"L_df": rep.L_df, "L_g": rep.L_g, "sysid_dt": dt}
    return WorldSetup(world, "mujoco", None, rep.L_df, rep.L_g, dt, tuple(notes), sysid_ridge=0.0,
                      planner_overrides=MappingProxyType(overrides), probe=rep)


register_world(WorldEntry("mujoco", _build_mujoco,
                          "a MuJoCo model: the problem's [world.mujoco] model, or the terrain robot for planar problems"))


# ---------------------------------------------------------------------------- ground truth
def identified_ground_truth(
    problem: Problem,
    world: Any,
    *,
    samples: int = 100,
    dt: float = 0.01,
    u_scale: float = 0.5,
    seed: int = 0,
    ridge: float = 0.0,
    models_out: dict | None = None,
) -> list[tuple[Any, Any]]:
    """Edges whose vertex conditions hold under models identified at every cell centre.

    The ground truth of a world without analytic ``f, g`` (Fig. 1 left for MuJoCo): the world
    is reset at each cell centre and identified there (Algorithm 2), then every candidate
    edge is classified under its source's identified model. ``models_out``, when given,
    receives the identified model of every cell.

    Parameters
    ----------
    problem : Problem
        Partition and ``P_u`` (inputs are clipped to its bounding box).
    world : Environment
        The world, reset at every cell centre.
    samples : int
        ``N``, identification steps per cell (Algorithm 2; positive, else ``DimensionError``).
    dt : float
        Step length ``T`` of each identification step, in seconds.
    u_scale : float
        Excitation amplitude of the identification inputs, in control units.
    seed : int
        Cell ``k`` (partition order) is reset and identified with seed ``seed + k``.
    ridge : float
        Tikhonov weight on ``A`` (:func:`prts_verify.dynamics.sysid.fit_affine`; 0 is plain
        least squares).
    models_out : dict, optional
        See above.
    """
    if int(samples) < 1:
        raise DimensionError(f"identified_ground_truth: samples must be positive, got {samples!r}")
    part = problem.partition
    P_u = ControlSet.from_polytope(problem.P_u)
    models = {}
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
            u_bounds=problem.P_u.box_float,
            ridge=ridge,
        )
        models[cid] = ident.model
    if models_out is not None:
        models_out.update(models)
    verdicts = classify_edges(part, models, P_u)
    return [e for e, v in verdicts.items() if v.edge_class is EdgeClass.CERTAIN]


# ---------------------------------------------------------------------------- identification error
def identification_errors(world: Any, problem: Problem, identifications: list[Any]) -> dict[str, Any]:
    """Error of every identified model against a finite-difference model of the same world.

    For each identification record (cell, centre, ``A, B, c``) the reference is
    :func:`prts_verify.envs.probe.finite_difference_model` at the cell centre and at the
    model's holding command ``u_h`` (``B u_h = -(A x_c + c)`` clipped to ``P_u``: the
    operating point identification excites around). Returned per cell: ``‖A - A_fd‖``,
    ``‖B - B_fd‖`` (spectral norms) and the velocity error at ``(x_c, u_h)`` in state units
    per second, with the median and maximum over cells. The guarantees of a MuJoCo mission
    hold for the identified models; this error is what separates them from the world.

    Parameters
    ----------
    world : Environment
        The world the models were identified in (probed again by finite differences).
    problem : Problem
        Its ``P_u`` bounds the holding command.
    identifications : list of IdentificationRecord
        The records of the mission log (cell, centre, ``A, B, c``).
    """
    from prts_verify.envs.probe import finite_difference_model

    lo_u, hi_u = problem.P_u.box_float
    rows = []
    for rec in identifications:
        A, B, c = (np.asarray(v, dtype=float) for v in (rec.A, rec.B, rec.c))
        xc = np.asarray(rec.center, dtype=float)
        u_h = np.clip(np.linalg.lstsq(B, -(A @ xc + c), rcond=None)[0], lo_u, hi_u)
        fd = finite_difference_model(world, xc, u_h)
        dv = (A @ xc + B @ u_h + c) - fd.velocity(xc, u_h)
        rows.append({"cell": cell_to_json(rec.cell), "u_hold": u_h.tolist(),
                     "A_error": float(np.linalg.norm(A - fd.A, 2)), "B_error": float(np.linalg.norm(B - fd.B, 2)),
                     "velocity_error": float(np.linalg.norm(dv)), "runs": fd.runs})

    def stats(key: str) -> dict[str, float]:
        vals = [r[key] for r in rows]
        return {"median": float(np.median(vals)), "max": float(np.max(vals))} if vals else {}

    return {"cells": rows, "A_error": stats("A_error"), "B_error": stats("B_error"),
            "velocity_error": stats("velocity_error")}
