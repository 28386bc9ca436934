"""``prts-verify mission`` and ``figures``: Algorithm 1 on a world, its log and its figures."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from prts_verify.cli.support import (
    PLANNER_NAMES,
    add_gate_flags,
    check_output_dir,
    claim_output_dir,
    gate_constants,
    non_negative_float,
    non_negative_int,
    refuse_mujoco_only,
)


def _cmd_mission(args: argparse.Namespace) -> int:
    import time

    from prts_verify.planning.prepare import prepare_mission
    from prts_verify.problems import load_problem
    from prts_verify.problems.check import check_budget

    refuse_mujoco_only(args, ("drift", "robot", "no_ground_truth"))
    out = check_output_dir(args.out)
    problem = load_problem(args.file)
    check_budget(problem, "mission", force=args.force)
    claim_output_dir(out)
    gate = gate_constants(problem, allow=args.allow_unproved) if args.env == "ode" else {}
    t0 = time.perf_counter()
    print(f"building the {args.env} world for {problem.name!r} ...", flush=True)
    # One composition for the command line and the sweep: the world's defaults, then the problem
    # file's [mission] keys, then the flags stated here (an unset flag keeps the file's).
    prepared = prepare_mission(
        problem, args.env, seed=args.seed, drift=args.drift, robot=args.robot or "rover",
        settings={"bounds": args.bounds, "soundness": args.soundness, "planner": args.planner,
                  "transit": None if args.transit is None else args.transit == "on",
                  "lookahead_radius": args.lookahead_radius, "model_bounds": args.model_bounds},
        ground_truth=not args.no_ground_truth,
        on_world=lambda world: print("".join(f"  {note}\n" for note in world.notes), end="", flush=True),
        on_ground_truth=lambda: print("identifying every cell centre for the ground truth of Fig. 1 (left) ...", flush=True),
    )
    setup, cfg = prepared.setup, prepared.config
    print(f"running Algorithm 1 (planner={cfg.planner}, bounds={cfg.bounds}, soundness={cfg.soundness}, seed={cfg.seed}) ...", flush=True)
    mission = prepared.mission(progress=(lambda line: print("  " + line, flush=True)) if not args.quiet else None)
    try:
        res = mission.run()
    except KeyboardInterrupt:
        # the log so far, with status "interrupted", then the usual one-line exit (130)
        log = _interrupted_log(mission)
        log.notes.extend(setup.notes)
        log.wall_time = time.perf_counter() - t0
        path = log.save(out)
        print(f"\ninterrupted: wrote the log so far ({len(log.cells)} cells visited) to {path}", flush=True)
        raise
    res.log.notes.extend(setup.notes)
    if gate.get("constants") not in (None, "proved"):
        res.log.notes.append(f"constants {gate['constants']}" + (" (run with --allow-unproved)" if gate["allow_unproved"] else ""))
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
    # The last line says how the mission ended and why (docs/specification.md#erratum-12).
    print(f"ended {s['status']}: {res.log.ending.get('reason', '')}{sinks}")
    if res.status != "reached":
        # the notes say why (e.g. a rank-deficient identification); they must not hide in the JSON
        for note in res.log.notes[-5:]:
            print(f"  note: {note}")
    return 0 if res.status == "reached" else 3


def _interrupted_log(mission):
    """Close ``mission``'s log after a Ctrl-C: what was simulated so far, status ``interrupted``."""
    import numpy as np

    st = mission.state
    # a Ctrl-C between two appends can leave the time, state and input lists one segment apart
    k = min(len(st.ts), len(st.xs), len(st.us))
    del st.ts[k:], st.xs[k:], st.us[k:]
    segs = [(t, x, u) for t, x, u in zip(st.ts, st.xs, st.us) if len(t) == len(x) == len(u)]
    st.ts[:], st.xs[:], st.us[:] = [a for a, _, _ in segs], [b for _, b, _ in segs], [c for _, _, c in segs]
    if not st.ts:
        st.ts.append(np.array([0.0]))
        st.xs.append(np.asarray(mission.x0, dtype=float)[None, :])
        st.us.append(np.zeros((1, mission.problem.m)))
    res = mission.finish()
    log = res.log
    log.status = "interrupted"
    log.ending = {"status": "interrupted", "reason": f"interrupted by the user (Ctrl-C) in iteration {st.iteration}"}
    return log


def _draw_figures(log, out: Path, world=None) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")  # files only; the command line never opens a window
    from prts_verify.viz.figures import clean_figures, figure1, figure2, save_figure

    clean_figures(out)  # a reused folder must not keep the frames of an earlier mission
    if len(log.start) != 2:
        # the figures draw the plane of the paper; other dimensions keep their log and status
        print(f"  no figures: they are drawn for 2-D state spaces, this problem has n = {len(log.start)}")
        return []
    caption = None
    if log.env == "mujoco":
        caption = "ground truth (models identified at each cell centre)"
    problem = log.problem()  # parsed once for every figure
    paths = []
    if log.software:  # the figures say what made them (a gallery records its versions)
        (out / "versions.json").write_text(json.dumps(log.software, indent=1, sort_keys=True) + "\n", encoding="utf-8")
        paths.append(out / "versions.json")
    paths += save_figure(figure1(log, ground_truth_caption=caption, problem=problem), out, "fig1")
    paths += save_figure(figure2(log, problem=problem), out, "fig2")
    spec = getattr(problem, "specification", None)
    if spec is not None and spec.explicit:
        # a labelled problem: its cells, the run coloured by automaton state, and that state over time
        from prts_verify.viz.spec import figure_spec

        paths += save_figure(figure_spec(log, problem), out, "fig_spec")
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

    log = load_log(args.log)  # a bad --log is named as such, before the folder written to
    out = check_output_dir(args.out or args.log)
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
    p.add_argument("--seed", type=non_negative_int, default=None, help="seed of every random choice (default: the problem's)")
    p.add_argument("--bounds", choices=["paper", "tight"], default=None, help="default: the problem's")
    p.add_argument("--soundness", choices=["pwa", "nonlinear"], default=None, help="default: the problem's")
    p.add_argument("--planner", choices=list(PLANNER_NAMES), default=None,
                   help="cautious: nominal lookahead, no move into a predicted sink; informed: the cautious ranking, "
                   "but before a move with no known or expected way back it explores the safe cells expected to "
                   "decide what that move rests on; recoverable: explore only where a certified way back exists; "
                   "paper: Algorithm 1 as written (default: the problem's, else cautious)")
    p.add_argument("--transit", choices=["on", "off"], default=None,
                   help="identify a cell the controls cannot hold on the way out of it (default: the problem's, "
                        "else what the planner needs: on for cautious)")
    p.add_argument("--lookahead-radius", type=non_negative_float, default=None, metavar="CELLS",
                   help="how far the nominal lookahead guesses models around each identified cell, in cell widths; "
                        "0 switches it off (default: the problem's, else what the planner needs)")
    p.add_argument("--model-bounds", choices=["auto", "on", "off"], default=None,
                   help="bound each identified model's error from its data, so certificates hold for the true "
                        "linearization: on, off (verdicts hold for the fitted numbers), auto = on where the world "
                        "bounds its velocity measurements (default: the problem's, else off)")
    p.add_argument("--out", required=True, help="output directory (mission.json, trajectory.npz, figures)")
    p.add_argument(
        "--drift",
        action="store_true",
        help="mujoco: also apply the problem's drift field f and input map g as a velocity current (default: terrain only)",
    )
    p.add_argument("--robot", choices=["rover", "servo"], default=None,
                   help="mujoco terrain robot: force-limited rover (default) or the stiff velocity servo, for comparison")
    p.add_argument("--no-ground-truth", action="store_true", help="mujoco: skip identifying every cell for Fig. 1 (left)")
    p.add_argument("--quiet", action="store_true", help="no per-iteration progress lines")
    add_gate_flags(p)
    p.set_defaults(func=_cmd_mission)
    p = sub.add_parser("figures", help="redraw the figures from a saved mission log")
    p.add_argument("--log", required=True, help="a mission output directory")
    p.add_argument("--out", default=None, help="where to write (default: the log directory)")
    p.add_argument("--video", action="store_true", help="mujoco: also write mission.mp4 (or .gif) from offscreen frames")
    p.set_defaults(func=_cmd_figures)


