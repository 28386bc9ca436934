"""The ``prts-verify`` command line.

Each subcommand is one small function that parses its arguments, calls the public API
and prints or writes the result; no method logic lives here. Commands that compute
results take ``--json PATH`` (SPEC section 4).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from prts_verify.errors import PrtsError

__all__ = ["main", "build_parser"]

Command = Callable[[argparse.Namespace], int]


def _write_json(path: str | None, payload: dict) -> None:
    if path:
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(json.dumps(payload, indent=2, default=_json_default) + "\n", encoding="utf-8")
        print(f"wrote {p}")


def _json_default(obj: object) -> object:
    import numpy as np

    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.floating,)):
        return float(obj)
    if isinstance(obj, tuple):
        return list(obj)
    raise TypeError(f"not JSON serializable: {type(obj).__name__}")


# ----------------------------------------------------------------------------- problem
def _cmd_problem_show(args: argparse.Namespace) -> int:
    from prts_verify.problems import load_problem

    problem = load_problem(args.file)
    print(problem.summary())
    return 0


def _add_problem(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("problem", help="inspect problem files (SPEC section 3)")
    psub = p.add_subparsers(dest="problem_cmd", required=True)
    show = psub.add_parser("show", help="print a readable summary of a problem file")
    show.add_argument("file", help="path of a problem TOML file, or the name of a shipped problem (e.g. 'paper')")
    show.set_defaults(func=_cmd_problem_show)


# ----------------------------------------------------------------------------- lipschitz
def _domain_box(problem) -> tuple[list[float], list[float]]:
    V = problem.partition.domain.vertices_float
    return V.min(axis=0).tolist(), V.max(axis=0).tolist()


def _cmd_lipschitz(args: argparse.Namespace) -> int:
    from prts_verify.problems import load_problem

    problem = load_problem(args.file)
    lo, hi = _domain_box(problem)
    if args.env == "mujoco":
        from prts_verify.planning.worlds import make_world

        # The very construction (and seed) of `mission --env mujoco`: one probe per world.
        setup = make_world(problem, "mujoco", seed=args.seed, drift=args.drift, safety=args.safety,
                           probe_grid=args.grid, robot=args.robot)
        rep = setup.probe
        print(f"problem {problem.name!r} in {rep.world} (seed {args.seed}): no analytic f, g;")
        print("constants ESTIMATED by probing (local affine fits on a grid, differences of neighbours)")
        print(f"  L_df  estimate {rep.L_df_estimate:.4g}  x safety {rep.safety:g} = {rep.L_df:.4g}   (stated for the ODE problem: {problem.L_df:g})")
        print(f"  L_g   estimate {rep.L_g_estimate:.4g}  x safety {rep.safety:g} = {rep.L_g:.4g}   (stated: {problem.L_g:g})")
        print(f"  {rep.probe_points} probe points, {rep.samples} local samples, largest local-fit residual {rep.max_residual:.3g}")
        print("  These are assumptions, not bounds: every MuJoCo guarantee is relative to them.")
        _write_json(args.json, {"problem": problem.name, "env": "mujoco", **rep.to_json()})
        return 0
    from prts_verify.dynamics.lipschitz import check_lipschitz

    report = check_lipschitz(problem.system(), lo, hi, problem.L_df, problem.L_g, samples=args.samples, seed=args.seed)
    print(f"problem {problem.name!r}: f, g known symbolically (the ODE world's truth)")
    print(report.format())
    _write_json(
        args.json,
        {
            "problem": problem.name,
            "env": "ode",
            "stated": {"L_df": report.stated_L_df, "L_g": report.stated_L_g},
            "sampled": {"L_df": report.sampled_L_df, "L_g": report.sampled_L_g},
            "rigorous": {"L_df": report.rigorous_L_df, "L_g": report.rigorous_L_g},
            "ok": report.ok,
            "proven": report.proven,
            "warnings": list(report.warnings),
        },
    )
    return 0 if report.ok else 1


def _add_lipschitz(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "lipschitz",
        help="check the stated Lipschitz constants L_df, L_g (sampled lower and rigorous upper bounds)",
        description="Exit code 1 when a stated constant is below a sampled lower estimate: then every "
        "guarantee built on it is void.",
    )
    p.add_argument("file", help="problem file or shipped problem name")
    p.add_argument("--env", choices=["ode", "mujoco"], default="ode", help="ode: the problem's own f, g; mujoco: estimate by probing the MuJoCo world")
    p.add_argument("--samples", type=int, default=4000, help="sampled pairs for the lower estimate")
    p.add_argument("--grid", type=int, default=5, help="mujoco: probe points per axis")
    p.add_argument("--safety", type=float, default=2.0, help="mujoco: safety factor applied to the estimates")
    p.add_argument("--drift", action="store_true", help="mujoco: the world of `mission --drift`")
    p.add_argument("--robot", choices=["rover", "servo"], default="rover", help="mujoco terrain robot (as `mission --robot`)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", metavar="PATH", help="also write the report as JSON")
    p.set_defaults(func=_cmd_lipschitz)


# ----------------------------------------------------------------------------- ground truth, predict
def _cmd_ground_truth(args: argparse.Namespace) -> int:
    from prts_verify.problems import load_problem
    from prts_verify.reach import ControlSet, ground_truth

    problem = load_problem(args.file)
    gt = ground_truth(problem.partition, problem.system(), ControlSet.from_polytope(problem.P_u), name=problem.name)
    js = gt.to_json()
    print(
        f"{problem.name}: {js['cells']} cells, {js['candidate_edges']} candidate edges, "
        f"{js['existing_edges']} exist under the true centre linearizations, {js['absent_edges']} have no "
        f"vertex-control certificate, {js['undecided_edges']} undecided"
    )
    _write_json(args.json, js)
    return 0


def _cmd_predict(args: argparse.Namespace) -> int:
    from prts_verify.problems import load_problem
    from prts_verify.reach import ControlSet, ground_truth, predict_all

    problem = load_problem(args.file)
    system = problem.system()
    P_u = ControlSet.from_polytope(problem.P_u)
    truth = ground_truth(problem.partition, system, P_u, name=problem.name)
    rep = predict_all(
        problem.partition, system, P_u, problem.L_df, problem.L_g, bounds=args.bounds, soundness=args.soundness, truth=truth
    )
    js = rep.to_json()
    js["problem"] = problem.name
    comb = js["combined"]
    print(f"{problem.name}: Propositions 1-2 with bounds={args.bounds!r}, soundness={args.soundness!r}")
    print(
        f"  per (reference, source) pair: {js['classifications']} classifications -- certain {js['certain']}, "
        f"absent {js['absent']}, uncertain {js['uncertain']}; unsound vs ground truth: {js['unsound']}"
    )
    print(f"  combined over all adjacent references: {comb}")
    _write_json(args.json, js)
    return 0 if js["unsound"] == 0 else 1


def _add_reach(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("ground-truth", help="every candidate edge under the true centre linearizations (Fig. 1 left)")
    p.add_argument("file", help="problem file or shipped problem name")
    p.add_argument("--json", metavar="PATH", help="write the result (SPEC section 4)")
    p.set_defaults(func=_cmd_ground_truth)
    p = sub.add_parser(
        "predict",
        help="Propositions 1-2 for every (reference, adjacent source) pair, checked against the ground truth",
        description="Exit code 1 when any verdict contradicts the ground truth (a soundness bug).",
    )
    p.add_argument("file", help="problem file or shipped problem name")
    p.add_argument("--bounds", choices=["paper", "tight"], default="tight", help="Appendix A bounds (SPEC erratum 4)")
    p.add_argument("--soundness", choices=["pwa", "nonlinear"], default="pwa", help="guarantee level (SPEC section 1)")
    p.add_argument("--json", metavar="PATH", help="write the result (SPEC section 4)")
    p.set_defaults(func=_cmd_predict)


# ----------------------------------------------------------------------------- mission, figures
def _cmd_mission(args: argparse.Namespace) -> int:
    import time

    from prts_verify.planning import PlannerConfig, run_mission
    from prts_verify.planning.worlds import make_world
    from prts_verify.problems import load_problem

    problem = load_problem(args.file)
    out = Path(args.out)
    t0 = time.perf_counter()
    if args.seed is None:
        args.seed = problem.mission.seed if problem.mission is not None else 0
    print(f"building the {args.env} world for {problem.name!r} ...", flush=True)
    setup = make_world(problem, args.env, seed=args.seed, drift=args.drift, robot=args.robot)
    for note in setup.notes:
        print(f"  {note}")
    # The world's overrides, then what the command line states (an unset flag keeps the world's).
    given = {"seed": args.seed, "bounds": args.bounds, "soundness": args.soundness, "planner": args.planner}
    overrides = {**setup.planner_overrides, **{k: v for k, v in given.items() if v is not None}}
    cfg = PlannerConfig.from_problem(problem, **overrides)
    gt_edges = None
    if setup.true_system is None and not args.no_ground_truth:
        print("identifying every cell centre for the ground truth of Fig. 1 (left) ...", flush=True)
        gt_edges = setup.ground_truth(problem, seed=args.seed)
    print(f"running Algorithm 1 (planner={cfg.planner}, bounds={cfg.bounds}, soundness={cfg.soundness}, seed={cfg.seed}) ...", flush=True)
    res = run_mission(
        problem,
        setup.env,
        cfg,
        env_name=setup.name,
        true_system=setup.true_system,
        ground_truth_edges=gt_edges,
        progress=(lambda line: print("  " + line, flush=True)) if not args.quiet else None,
    )
    res.log.notes.extend(setup.notes)
    res.log.wall_time = time.perf_counter() - t0
    path = res.log.save(out)
    from prts_verify.viz.video import save_video_source

    save_video_source(setup.env, res.log.t, res.log.x, out)  # for `figures --log OUT --video`
    if setup.true_system is None and res.log.identifications:
        from prts_verify.planning.worlds import identification_errors

        ie = identification_errors(setup.env, problem, res.log.identifications)
        (out / "identification_errors.json").write_text(json.dumps(ie, indent=2) + "\n", encoding="utf-8")
        print(f"identified models vs finite differences of the world ({len(ie['cells'])} cells): velocity error "
              f"median {ie['velocity_error']['median']:.3g}, max {ie['velocity_error']['max']:.3g}; "
              f"|A - A_fd| max {ie['A_error']['max']:.3g}, |B - B_fd| max {ie['B_error']['max']:.3g}")
    figs = _draw_figures(res.log, out, world=setup.env if hasattr(setup.env, "terrain_info") else None)
    s = res.log.summary()
    print(
        f"status {s['status']}: {len(s['cells'])} cells visited, {s['identifications']} identifications, "
        f"{s['unintended_transitions']} unintended transitions, final distance to x* {s['final_distance']:.3g}, "
        f"simulated {s['sim_time']:.1f} s, wall {s['wall_time']:.1f} s"
    )
    print(f"wrote {path} and {len(figs)} figure files in {out}")
    sinks = "" if s["sink_entries"] is None else f", {s['sink_entries']} sink entries"
    # The last line says how the mission ended and why (SPEC erratum 12).
    print(f"ended {s['status']}: {res.log.ending.get('reason', '')}{sinks}")
    return 0 if res.status == "reached" else 3


def _draw_figures(log, out: Path, world=None) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")  # files only; the command line never opens a window
    from prts_verify.viz.figures import figure1, figure2, save_figure

    caption = None
    if log.env == "mujoco":
        caption = "ground truth (models identified at each cell centre)"
    problem = log.problem()  # parsed once for every figure
    paths = save_figure(figure1(log, ground_truth_caption=caption, problem=problem), out, "fig1")
    paths += save_figure(figure2(log, problem=problem), out, "fig2")
    if world is not None:
        from prts_verify.viz.terrain import render_frame, save_terrain_figure

        shape = tuple(problem.partition.shape) if hasattr(problem.partition, "shape") else None
        paths += list(
            save_terrain_figure(world, out / "fig2_terrain", log.x, start=log.start, target=log.target, grid_shape=shape)
        )
        frame = render_frame(world, out / "frame.png")
        if frame.path is None:
            print(f"  no rendered frame: {frame.reason}")
        else:
            paths.append(frame.path)
    return paths


def _cmd_figures(args: argparse.Namespace) -> int:
    from prts_verify.planning import load_log

    log = load_log(args.log)
    out = Path(args.out or args.log)
    paths = _draw_figures(log, out)
    for p in paths:
        print(f"wrote {p}")
    if args.video:
        from prts_verify.viz.video import write_video

        v = write_video(args.log, out / "mission")
        print(f"wrote {v.path} ({v.frames} frames)" if v.path is not None else f"no video: {v.reason}")
    return 0


def _add_mission(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("mission", help="run Algorithm 1 on a world and save the log and the figures")
    p.add_argument("file", help="problem file or shipped problem name")
    p.add_argument("--env", choices=["ode", "mujoco"], default="ode")
    p.add_argument("--seed", type=int, default=None, help="seed of every random choice (default: the problem's)")
    p.add_argument("--bounds", choices=["paper", "tight"], default=None, help="default: the problem's")
    p.add_argument("--soundness", choices=["pwa", "nonlinear"], default=None, help="default: the problem's")
    p.add_argument("--planner", choices=["recoverable", "paper"], default=None,
                   help="recoverable: explore only where a certified way back exists (default); paper: Algorithm 1 as written")
    p.add_argument("--out", required=True, help="output directory (mission.json, trajectory.npz, figures)")
    p.add_argument(
        "--drift",
        action="store_true",
        help="mujoco: also apply the paper's drift field and input map as a velocity current (default: terrain only)",
    )
    p.add_argument("--robot", choices=["rover", "servo"], default="rover",
                   help="mujoco terrain robot: force-limited rover (default) or the stiff velocity servo, for comparison")
    p.add_argument("--no-ground-truth", action="store_true", help="mujoco: skip identifying every cell for Fig. 1 (left)")
    p.add_argument("--quiet", action="store_true", help="no per-iteration progress lines")
    p.set_defaults(func=_cmd_mission)
    p = sub.add_parser("figures", help="redraw the figures from a saved mission log")
    p.add_argument("--log", required=True, help="a mission output directory")
    p.add_argument("--out", default=None, help="where to write (default: the log directory)")
    p.add_argument("--video", action="store_true", help="mujoco: also write mission.mp4 (or .gif) from offscreen frames")
    p.set_defaults(func=_cmd_figures)


# ----------------------------------------------------------------------------- campaigns, sweeps
def _csv(value: str, allowed: tuple[str, ...], name: str) -> tuple[str, ...]:
    items = tuple(v.strip() for v in value.split(",") if v.strip())
    bad = [v for v in items if v not in allowed]
    if bad or not items:
        raise argparse.ArgumentTypeError(f"--{name}: expected a comma-separated subset of {', '.join(allowed)}, got {value!r}")
    return items


def _cmd_soundness(args: argparse.Namespace) -> int:
    from prts_verify.campaigns import run_soundness_campaign

    res = run_soundness_campaign(
        args.systems,
        args.cases,
        seed=args.seed,
        dims=tuple(args.dim),
        bounds=args.bounds,
        soundness=args.soundness,
        workers=args.workers,
        scheduler=args.scheduler,
        out=args.json,
        resume=args.resume,
        max_chunks=args.max_chunks,
        pairs=args.pairs,
        starts=args.starts,
        max_trajectories=args.max_trajectories,
        chunk_size=args.chunk_size,
        family=args.family,
    )
    print(res.summary())
    if args.json:
        print(f"wrote {args.json}")
    return 0 if res.to_json()["violations"] == 0 else 1


def _cmd_sweep(args: argparse.Namespace) -> int:
    import matplotlib

    matplotlib.use("Agg")
    from prts_verify.campaigns.sweep import run_sweep
    from prts_verify.viz.sweep import plot_sweep

    res = run_sweep(
        args.file,
        pairs=args.pairs,
        seeds=args.seeds,
        seed=args.seed,
        bounds=args.bounds,
        soundness=args.soundness,
        planners=args.planner,
        pairs_kind=args.pairs_kind,
        env=args.env,
        resume=args.resume,
        workers=args.workers,
        scheduler=args.scheduler,
        out=args.out,
    )
    print(res.table())
    if args.out:
        plot_sweep(res, Path(args.out) / "sweep.png")
        print(f"wrote {Path(args.out) / 'sweep.json'} and {Path(args.out) / 'sweep.png'}")
    return 0


def _add_campaigns(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "soundness",
        help="soundness campaign: every verdict on random systems checked against the truth",
        description="Random control-affine systems with Lipschitz constants known by construction, random grids "
        "and P_u; each CERTAIN/ABSENT verdict is checked against the true centre linearization (pwa) or by "
        "closed-loop simulation of the true dynamics (nonlinear). Exit code 1 on any violation.",
    )
    p.add_argument("--systems", type=int, default=20, help="random systems")
    p.add_argument("--cases", type=int, default=4, help="cases (grids, references) per system")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--dim", type=int, nargs="+", choices=[2, 3, 4], default=[2, 3, 4], help="state dimensions")
    p.add_argument("--bounds", type=lambda v: _csv(v, ("paper", "tight"), "bounds"), default=("paper", "tight"))
    p.add_argument("--soundness", type=lambda v: _csv(v, ("pwa", "nonlinear"), "soundness"), default=("pwa", "nonlinear"))
    p.add_argument("--workers", type=int, default=None, help="run on a local Dask cluster of K workers")
    p.add_argument("--scheduler", default=None, help="run on the Dask scheduler at ADDRESS")
    p.add_argument("--resume", action="store_true", help="continue an interrupted campaign from its checkpoint")
    p.add_argument("--pairs", type=int, default=24, help="(reference, source) pairs per case")
    p.add_argument("--starts", type=int, default=2, help="nonlinear: closed-loop starts per CERTAIN edge")
    p.add_argument("--max-trajectories", type=int, default=8, help="nonlinear: closed loops per case at most")
    p.add_argument("--chunk-size", type=int, default=1, help="systems per task (checkpoint granularity)")
    p.add_argument("--max-chunks", type=int, default=None, help="stop after this many chunks (resume later)")
    p.add_argument("--family", choices=["random", "adversarial"], default="random",
                   help="random systems and shipped problems, or adversarial scales (coordinates up to 1e10, "
                        "widths down to 1e-6, exact ties) checked against an exact rational oracle")
    p.add_argument("--json", metavar="OUT", help="result JSON (SPEC section 4); checkpoint and reproducers beside it")
    p.set_defaults(func=_cmd_soundness)
    p = sub.add_parser("sweep", help="mission sweep: many reachable (start, target) pairs and seeds, a table and a plot")
    p.add_argument("file", help="problem file or shipped problem name")
    p.add_argument("--pairs", type=int, default=20)
    p.add_argument("--seeds", type=int, default=1)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--bounds", type=lambda v: _csv(v, ("paper", "tight"), "bounds"), default=("paper", "tight"))
    p.add_argument("--soundness", type=lambda v: _csv(v, ("pwa", "nonlinear"), "soundness"), default=("pwa",))
    p.add_argument("--planner", type=lambda v: _csv(v, ("recoverable", "paper"), "planner"), default=("recoverable",),
                   help="comma-separated planners to compare (recoverable, paper)")
    p.add_argument("--pairs-kind", choices=["random", "detour"], default="random",
                   help="random: any ground-truth-reachable pair; detour: only pairs whose path needs a detour")
    p.add_argument("--env", choices=["ode", "mujoco"], default="ode", help="world of every mission")
    p.add_argument("--resume", action="store_true", help="reuse the rows an interrupted sweep wrote to --out")
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--scheduler", default=None)
    p.add_argument("--out", default=None, help="directory for sweep.json, the mission logs and sweep.png")
    p.set_defaults(func=_cmd_sweep)


# One entry per subcommand; each adds its own parser.
_COMMANDS: list[Callable[[argparse._SubParsersAction], None]] = [
    _add_problem,
    _add_lipschitz,
    _add_reach,
    _add_mission,
    _add_campaigns,
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="prts-verify",
        description=(
            "Sound motion planning with unknown nonlinear dynamics through predicted reachability: "
            "exact facet-reachability certificates, Propositions 1-2, online planning (Algorithm 1)."
        ),
    )
    from prts_verify import __version__

    parser.add_argument("--version", action="version", version=f"prts-verify {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for add in _COMMANDS:
        add(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``prts-verify`` console script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except PrtsError as e:
        print(f"prts-verify: error: {type(e).__name__}: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
