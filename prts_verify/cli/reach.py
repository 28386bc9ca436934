"""``prts-verify lipschitz``, ``ground-truth``, ``predict``, ``check-certificates``: the constants, the verdicts and their certificates."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from prts_verify.cli.support import (
    add_gate_flags,
    check_output_dir,
    check_output_file,
    domain_box,
    gate_constants,
    heartbeat,
    non_negative_int,
    positive_int,
    refuse_mujoco_only,
    write_json,
)
from prts_verify.errors import BudgetExceededError

#: Bytes the Lipschitz sampler may hold (its pairs, their Jacobians and differences).
_MAX_SAMPLE_BYTES = 2 * 1024**3


def _cmd_lipschitz(args: argparse.Namespace) -> int:
    from prts_verify.problems import load_problem

    refuse_mujoco_only(args, ("grid", "safety", "drift", "robot"))
    check_output_file(args.json)
    problem = load_problem(args.file)
    lo, hi = domain_box(problem)
    need = args.samples * 8 * (4 * problem.n + 2 * problem.n * (problem.n + problem.m))
    if need > _MAX_SAMPLE_BYTES:
        raise BudgetExceededError(f"--samples {args.samples:,}: the sampled pairs would need ~{need / 1024**3:,.0f} GiB "
                                  f"(at most {_MAX_SAMPLE_BYTES // 1024**3} GiB); the rigorous upper bound does not "
                                  "depend on it, a few thousand pairs give the lower estimate")
    if args.env == "mujoco":
        from prts_verify.planning.worlds import make_world

        # The very construction (and seed) of `mission --env mujoco`: one probe per world.
        setup = make_world(problem, "mujoco", seed=args.seed, drift=args.drift,
                           safety=2.0 if args.safety is None else args.safety,
                           probe_grid=5 if args.grid is None else args.grid, robot=args.robot or "rover")
        rep = setup.probe
        print(f"problem {problem.name!r} in {rep.world} (seed {args.seed}): no analytic f, g;")
        print("constants ESTIMATED by probing (local affine fits on a grid, differences of neighbours)")
        print(f"  L_df  estimate {rep.L_df_estimate:.4g}  x safety {rep.safety:g} = {rep.L_df:.4g}   (stated for the ODE problem: {problem.L_df:g})")
        print(f"  L_g   estimate {rep.L_g_estimate:.4g}  x safety {rep.safety:g} = {rep.L_g:.4g}   (stated: {problem.L_g:g})")
        print(f"  {rep.probe_points} probe points, {rep.samples} local samples, largest local-fit residual {rep.max_residual:.3g}")
        stated = "" if problem.velocity_error is None else (
            f"; stated [world] velocity_error = {problem.velocity_error:g}: "
            + ("REFUTED" if rep.refutes(problem.velocity_error) else "consistent"))
        print(f"  velocity measurements: the samples need an error bound >= {rep.velocity_error_lower:.3g} "
              f"under these constants{stated}")
        print("  These are assumptions, not bounds: every MuJoCo guarantee is relative to them.")
        write_json(args.json, {"problem": problem.name, "env": "mujoco", **rep.to_json()})
        return 0
    from prts_verify.dynamics.lipschitz import check_lipschitz

    report = check_lipschitz(problem.system(), lo, hi, problem.L_df, problem.L_g, samples=args.samples, seed=args.seed)
    print(f"problem {problem.name!r}: f, g known symbolically (the ODE world's truth)")
    print(report.format())
    write_json(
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
    p.add_argument("--samples", type=positive_int, default=4000, help="sampled pairs for the lower estimate")
    p.add_argument("--grid", type=positive_int, default=None, help="mujoco: probe points per axis (default 5)")
    p.add_argument("--safety", type=float, default=None, help="mujoco: safety factor applied to the estimates (default 2)")
    p.add_argument("--drift", action="store_true", help="mujoco: the world of `mission --drift`")
    p.add_argument("--robot", choices=["rover", "servo"], default=None,
                   help="mujoco terrain robot (as `mission --robot`; default rover)")
    p.add_argument("--seed", type=non_negative_int, default=0)
    p.add_argument("--json", metavar="PATH", help="also write the report as JSON")
    p.set_defaults(func=_cmd_lipschitz)



def _export_certificates(out: Path | None, problem_name: str, verdicts) -> None:
    if out is None:
        return
    from prts_verify.reach.export import CERTIFICATE_SCHEMA, certificate_record

    recs = [r for r in (certificate_record(v, problem_name=problem_name) for v in verdicts.values()) if r is not None]
    write_json(str(out / "certificates.json"),
                {"problem": problem_name, "certificate_schema": CERTIFICATE_SCHEMA, "count": len(recs), "certificates": recs})


def _cmd_ground_truth(args: argparse.Namespace) -> int:
    from prts_verify.problems import load_problem
    from prts_verify.problems.check import check_budget
    from prts_verify.reach import ControlSet, ground_truth
    from prts_verify.reach.export import edge_records

    check_output_file(args.json)
    certs = check_output_dir(args.certificates, flag="--certificates")
    problem = load_problem(args.file)
    est = check_budget(problem, "ground-truth", force=args.force)
    with heartbeat("ground truth", est.seconds["ground-truth"]):
        gt = ground_truth(problem.partition, problem.system(), ControlSet.from_polytope(problem.P_u), name=problem.name)
    js = gt.to_json()
    js["edge_verdicts"] = edge_records(gt.verdicts)
    print(
        f"{problem.name}: {js['cells']} cells, {js['candidate_edges']} candidate edges, "
        f"{js['existing_edges']} exist under the true centre linearizations, {js['absent_edges']} have no "
        f"vertex-control certificate, {js['undecided_edges']} undecided"
    )
    write_json(args.json, js, records=("edges", "edge_verdicts"))
    _export_certificates(certs, problem.name, gt.verdicts)
    return 0


def _cmd_predict(args: argparse.Namespace) -> int:
    from prts_verify.cells import cell_to_json
    from prts_verify.problems import load_problem
    from prts_verify.problems.check import check_budget
    from prts_verify.reach import ControlSet, ground_truth, predict_all
    from prts_verify.reach.export import edge_records

    check_output_file(args.json)
    certs = check_output_dir(args.certificates, flag="--certificates")
    problem = load_problem(args.file)
    est = check_budget(problem, "predict", force=args.force)
    gate = gate_constants(problem, allow=args.allow_unproved)
    system = problem.system()
    P_u = ControlSet.from_polytope(problem.P_u)
    with heartbeat("predict", est.seconds["predict"]):
        truth = ground_truth(problem.partition, system, P_u, name=problem.name)
        rep = predict_all(
            problem.partition, system, P_u, problem.L_df, problem.L_g, bounds=args.bounds, soundness=args.soundness,
            truth=truth, b_norm="socp" if args.formulation == "socp" else "l1"
        )
    js = rep.to_json()
    js["problem"] = problem.name
    js.update(gate)
    js["verdicts"] = edge_records(rep.verdicts, truth=rep.truth)
    js["combined_edges"] = [{"source": cell_to_json(s), "target": cell_to_json(t),
                             "class": c.value, "truth": rep.truth[(s, t)].value, "conflict": (s, t) in set(rep.conflicts)}
                            for (s, t), c in rep.combined.items()]
    comb = js["combined"]
    print(f"{problem.name}: Propositions 1-2 with bounds={args.bounds!r}, soundness={args.soundness!r}, "
          f"formulation={args.formulation!r}")
    print(
        f"  per (reference, source) pair: {js['classifications']} classifications -- certain {js['certain']}, "
        f"absent {js['absent']}, uncertain {js['uncertain']}; unsound vs ground truth: {js['unsound']}"
    )
    print(f"  combined over all adjacent references: {comb['edges']} edges -- certain {comb['certain']}, "
          f"absent {comb['absent']}, uncertain {comb['uncertain']} ({comb['decided_fraction']:.0%} decided); "
          f"unsound vs ground truth: {comb['unsound']}, conflicts: {comb['conflicts']}")
    if comb["edges"] and comb["decided_fraction"] < 0.05:
        print(_why_predictions_decide_little(problem, system, P_u, args.bounds))
    write_json(args.json, js, records=("verdicts", "combined_edges"))
    _export_certificates(certs, problem.name, rep.verdicts)
    return 0 if js["unsound"] == 0 else 1


def _why_predictions_decide_little(problem, system, P_u, bounds: str) -> str:
    """A hint when Propositions 1-2 decide (almost) nothing: the margin Appendix A puts on every
    vertex row one cell away, against what the controls can change."""
    import numpy as np

    from prts_verify.bounds import difference_bound

    part = problem.partition
    cells = list(part.cells)
    c0 = cells[len(cells) // 2]
    t0 = next(iter(part.neighbors(c0).values()))
    x_r, x_s = part.center_float(c0), part.center_float(t0)
    lin = system.linearize(x_r)
    db = difference_bound(x_r, x_s, lin.A, problem.L_df, problem.L_g, bounds=bounds)
    v = np.asarray(part.cell(t0).vertices_float)
    delta = max(float(db.delta(x)) for x in v)
    u_max = float(np.max(np.linalg.norm(np.asarray(P_u.polytope.vertices_float), axis=1)))
    b = float(np.linalg.norm(system.linearize(x_s).B, 2))
    return (f"  why so little: a prediction one cell away (d = {db.d:.3g}, {c0} for {t0}) carries a margin of up to "
            f"{delta:.3g} on every vertex row (L_df = {problem.L_df:g}, bounds {bounds!r}) on top of the reference's own "
            f"drift, and the controls change the velocity by at most |B| |u| ~ {b * u_max:.3g}; rows with a vanishing "
            "velocity at a vertex (a tie) are undecided by any model. The margins shrink with d and d^2: a finer grid "
            "or a smaller proved L_df decides more")


def _add_reach(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("ground-truth", help="every candidate edge under the true centre linearizations (Fig. 1 left)")
    p.add_argument("file", help="problem file or shipped problem name")
    p.add_argument("--json", metavar="PATH", help="write the result, one record per candidate edge")
    p.add_argument("--certificates", metavar="DIR", help="export every certificate exactly to DIR/certificates.json")
    add_gate_flags(p, constants=False)
    p.set_defaults(func=_cmd_ground_truth)
    p = sub.add_parser(
        "predict",
        help="Propositions 1-2 for every (reference, adjacent source) pair, checked against the ground truth",
        description="Exit code 1 when any verdict contradicts the ground truth (a soundness bug).",
    )
    p.add_argument("file", help="problem file or shipped problem name")
    p.add_argument("--bounds", choices=["paper", "tight"], default="tight", help="Appendix A bounds (docs/specification.md#erratum-4)")
    p.add_argument("--soundness", choices=["pwa", "nonlinear"], default="pwa", help="guarantee level (docs/specification.md#soundness-levels)")
    p.add_argument("--formulation", choices=["l1", "socp"], default="l1",
                   help="B-term of Prop. 1: eps_B ||n|| ||u||_1 (batched LPs) or, in addition, the tighter "
                        "eps_B ||n|| ||u||_2 (one SOCP per edge the L1 form leaves uncertain; exact check)")
    p.add_argument("--json", metavar="PATH", help="write the result, one record per (reference, edge) verdict")
    p.add_argument("--certificates", metavar="DIR", help="export every certificate exactly to DIR/certificates.json")
    add_gate_flags(p)
    p.set_defaults(func=_cmd_predict)
    p = sub.add_parser(
        "check-certificates",
        help="re-verify exported certificates from the file alone, in exact rational arithmetic",
        description="Exit code 1 when any certificate is rejected (the line says which and why).",
    )
    p.add_argument("path", help="a DIR written by --certificates, or its certificates.json")
    p.set_defaults(func=_cmd_check_certificates)


def _cmd_check_certificates(args: argparse.Namespace) -> int:
    from prts_verify.errors import CertificateError
    from prts_verify.reach.recheck import check_record

    p = Path(args.path)
    if p.is_dir():
        p = p / "certificates.json"
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError as e:
        raise CertificateError(f"no certificate file at {p}") from e
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise CertificateError(f"{p}: not a readable JSON file ({e})") from e
    recs = doc.get("certificates") if isinstance(doc, dict) else None
    if not isinstance(recs, list):
        raise CertificateError(f"{p}: expected an object with a 'certificates' array")
    bad = 0
    for k, rec in enumerate(recs):
        res = check_record(rec)
        if not res:
            bad += 1
            where = f"{rec.get('source')} -> {rec.get('target')}" if isinstance(rec, dict) else "?"
            print(f"REJECTED certificates[{k}] ({where}): {res.reason}")
    print(f"{len(recs) - bad} of {len(recs)} certificates re-verified exactly from {p}" + (f"; {bad} rejected" if bad else ""))
    return 0 if bad == 0 else 1


