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
        from prts_verify.envs.mujoco_world import MuJoCoWorld, estimate_lipschitz

        world = MuJoCoWorld(lo, hi, seed=args.seed, drift="paper", input_map="paper")
        est = estimate_lipschitz(world, lo, hi, grid=(args.grid, args.grid), seed=args.seed)
        safe_df, safe_g = est.with_safety(args.safety)
        print(f"problem {problem.name!r} in the MuJoCo world (terrain seed {args.seed}): no analytic f, g;")
        print("constants ESTIMATED by probing (local affine fits on a grid, differences of neighbours)")
        print(f"  L_df  estimate {est.L_df:.4g}  x safety {args.safety:g} = {safe_df:.4g}   (stated for the ODE problem: {problem.L_df:g})")
        print(f"  L_g   estimate {est.L_g:.4g}  x safety {args.safety:g} = {safe_g:.4g}   (stated: {problem.L_g:g})")
        print(f"  largest local-fit residual {est.max_residual:.3g} m/s over {len(est.fits)} probe points")
        print("  These are assumptions, not bounds: every MuJoCo guarantee is relative to them.")
        _write_json(
            args.json,
            {
                "problem": problem.name,
                "env": "mujoco",
                "estimate": {"L_df": est.L_df, "L_g": est.L_g},
                "safety_factor": args.safety,
                "assumed": {"L_df": safe_df, "L_g": safe_g},
                "max_residual": est.max_residual,
                "probe_points": len(est.fits),
            },
        )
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
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", metavar="PATH", help="also write the report as JSON")
    p.set_defaults(func=_cmd_lipschitz)


# One entry per subcommand; each adds its own parser.
_COMMANDS: list[Callable[[argparse._SubParsersAction], None]] = [
    _add_problem,
    _add_lipschitz,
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
