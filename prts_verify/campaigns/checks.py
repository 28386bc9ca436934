"""One case of a campaign: draw it, predict every edge, check every verdict against the oracles."""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from prts_verify.campaigns.identified import identified_models
from prts_verify.campaigns.oracles import (
    _fails_for_every_model,
    _oracle_vertex_margin_fast,
    _verify_controls_float_batch,
)
from prts_verify.campaigns.sampling import _cell_box, _draw_case, _draw_system
from prts_verify.campaigns.settings import CampaignSettings, _empty_counts
from prts_verify.campaigns.simulation import _sim_verdict, _World
from prts_verify.cells import cell_to_json
from prts_verify.graph import EdgeClass
from prts_verify.numeric import ORACLE_MARGIN_TOL
from prts_verify.reach import (
    Certificate,
    CertificateKind,
    classify_edges,
    edge_problem,
    predict_edges,
)


def run_case(settings: CampaignSettings, j: int, k: int) -> dict[str, Any]:
    """Run case ``k`` of system ``j`` and check every verdict (see the module docstring).

    Returns a JSON-able dict: ``counts`` per "bounds/soundness" setting, ``checks`` (numbers
    of checks done, per kind) and ``violations`` (each with everything a reproducer needs).

    Parameters
    ----------
    settings : CampaignSettings
        The campaign's settings (bounds, soundness levels, pairs, checks).
    j, k : int
        System and case indices (the case depends only on ``(seed, j, k)``).
    """
    sysm = _draw_system(settings.seed, j, settings.dims, settings.problems, settings.problem_fraction)
    rng = np.random.default_rng(np.random.SeedSequence([settings.seed, j, k]))
    case = _draw_case(rng, sysm, settings)
    part, U, truth = case.partition, case.P_u, sysm.truth
    checks = {"certain_verified": 0, "certain_exact": 0, "absent_vs_own": 0, "absent_oracle": 0,
              "oracle_inconclusive": 0, "trajectories": 0, "trajectories_inconclusive": 0,
              "own_nonlinear_certain": 0}
    counts: dict[str, dict[str, int]] = {}
    violations: list[dict[str, Any]] = []
    if not case.pairs:
        return {"system": j, "case": k, "counts": counts, "checks": checks, "violations": violations}
    cells = sorted({c for p in case.pairs for c in p})
    # the truth: float linearizations with their rigorous enclosures (grid centres are dyadic
    # here, so the float centres are the exact ones)
    if hasattr(truth, "linearize_many"):
        models = dict(zip(cells, truth.linearize_many(np.stack([part.center_float(c) for c in cells]))))
    else:
        models = {c: truth.linearize(part.center_float(c)) for c in cells}
    sources = sorted({s for _r, s in case.pairs})
    own_edges = [(s, t) for s in sources for _i, t in sorted(part.neighbors(s).items())]
    own = classify_edges(part, models, U, edges=own_edges)
    world: _World | None = None
    refs, pairs = models, case.pairs
    if settings.family == "identified":
        # the references are identified from data and carry their data bounds; the truth stays
        refs, id_checks = identified_models(rng, truth, part, U, cells, sysm.L_df, sysm.L_g)
        for key, val in id_checks.items():
            checks[key] = checks.get(key, 0) + val
        pairs = [(r, s) for r, s in case.pairs if r in refs]
        # the identified cells' own verdicts, checked like predictions with the cell as its own reference
        pairs += [(c, c) for c in sorted(refs)]

    def record(kind: str, bounds: str, sound: str, key: tuple, v: Any, detail: dict[str, Any]) -> None:
        r, s, t = key
        violations.append({
            "kind": kind, "seed": settings.seed, "system": j, "case": k, "bounds": bounds, "soundness": sound,
            "source": _cell_box(part, s), "target": cell_to_json(t), "reference": _cell_box(part, r),
            "facet": v.facet if v is not None else None,
            "verdict": v.edge_class.value if v is not None else None,
            "margin": None if v is None or not math.isfinite(v.margin) else v.margin,
            "reason": v.reason if v is not None else "", "detail": detail,
            "partition": {"lower": [float(x) for x in part.lower], "upper": [float(x) for x in part.upper],
                          "shape": list(part.shape)},
            "P_u": case.u_desc, "system_params": sysm.params(),
        })

    for bounds in settings.bounds:
        for sound in settings.soundness:
            V = _verdicts(part, pairs, refs, U, sysm, bounds, sound)
            cnt = counts.setdefault(f"{bounds}/{sound}", _empty_counts())
            certain_keys, absent_keys = [], []
            for key, v in V.items():
                cnt[v.edge_class.value] += 1
                if v.edge_class is EdgeClass.CERTAIN:
                    certain_keys.append(key)
                elif v.edge_class is EdgeClass.ABSENT:
                    absent_keys.append(key)
            # CERTAIN: the controls certify the TRUE centre linearization of s (Prop. 1).
            certs = [Certificate(CertificateKind.VERTEX_CONTROLS,
                                 edge_problem(part.cell(key[1]), V[key].facet, models[key[1]], U),
                                 controls=V[key].certificate.controls) for key in certain_keys]
            float_ok = _verify_controls_float_batch(certs, U)
            for q, key in enumerate(certain_keys):
                _r, s, t = key
                v = V[key]
                cert = certs[q]
                ok = float_ok[q]
                checks["certain_verified"] += 1
                if q < settings.exact_checks:
                    ok_exact = cert.verify(exact=True)
                    checks["certain_exact"] += 1
                    if ok_exact != ok and ok:
                        record("float_exact_disagree", bounds, sound, key, v, {})
                    ok = ok and ok_exact
                if not ok:
                    # the strong check holds the controls against EVERY model of the truth's
                    # enclosure; a violation needs them to fail for every one of them
                    if _fails_for_every_model(part.cell(s), v.facet, models[s], U, v.certificate.controls):
                        record("prop1_controls_fail_true_model", bounds, sound, key, v,
                               {"controls": np.asarray(v.certificate.controls).tolist()})
                    else:
                        checks["certain_within_enclosure"] = checks.get("certain_within_enclosure", 0) + 1
                if (s, t) in own and own[(s, t)].edge_class is EdgeClass.ABSENT:
                    record("prop1_certain_vs_own_absent", bounds, sound, key, v, {})
            # ABSENT: the true model has no certificate (own decision, independent LP oracle).
            n_or = len(absent_keys) if settings.oracle_checks < 0 else min(settings.oracle_checks, len(absent_keys))
            oracle_idx = set(np.linspace(0, len(absent_keys) - 1, n_or).round().astype(int).tolist()) if n_or else set()
            for q, key in enumerate(absent_keys):
                _r, s, t = key
                v = V[key]
                checks["absent_vs_own"] += 1
                if (s, t) in own and own[(s, t)].edge_class is EdgeClass.CERTAIN:
                    record("prop2_absent_vs_own_certain", bounds, sound, key, v, {})
                if q in oracle_idx:
                    jv = int(v.certificate.vertex)
                    val = _oracle_vertex_margin_fast(part.cell(s), v.facet, models[s], U, jv)
                    checks["absent_oracle"] += 1
                    if math.isnan(val) or 0.0 < val <= ORACLE_MARGIN_TOL:
                        checks["oracle_inconclusive"] += 1
                    elif val > ORACLE_MARGIN_TOL:
                        record("prop2_absent_vs_lp_oracle", bounds, sound, key, v, {"vertex": jv, "oracle": val})
            # nonlinear CERTAIN: closed loop of the TRUE dynamics.
            if sound == "nonlinear" and certain_keys:
                world = world or _World(truth, part)
                n_sim = min(settings.max_trajectories, len(certain_keys))
                pick = np.linspace(0, len(certain_keys) - 1, n_sim).round().astype(int)
                for q in sorted(set(pick.tolist())):
                    key = certain_keys[q]
                    _sim_verdict(settings, rng, world, part, key, V[key], bounds, sound, checks, record)
    if "nonlinear" in settings.soundness:
        own_nl = classify_edges(part, models, U, edges=own_edges, soundness="nonlinear", L_df=sysm.L_df,
                                L_g=sysm.L_g)
        cert = [(s, t) for (s, t), v in own_nl.items() if v.edge_class is EdgeClass.CERTAIN]
        checks["own_nonlinear_certain"] += len(cert)
        if cert:
            world = world or _World(truth, part)
            n_sim = min(settings.max_trajectories, len(cert))
            for q in sorted(set(np.linspace(0, len(cert) - 1, n_sim).round().astype(int).tolist())):
                s, t = cert[q]
                _sim_verdict(settings, rng, world, part, (s, s, t), own_nl[(s, t)], "own", "nonlinear", checks,
                             record)
    return {"system": j, "case": k, "counts": counts, "checks": checks, "violations": violations}


def _verdicts(part: Any, pairs: list, refs: dict, U: Any, sysm: Any, bounds: str, sound: str) -> dict:
    """Prop. 1-2 for the (reference, source) pairs, and own-model verdicts for the pairs (c, c)
    (the identified family), keyed ``(r, s, t)`` alike."""
    cross = [(r, s) for r, s in pairs if r != s]
    V = predict_edges(part, cross, refs, U, L_df=sysm.L_df, L_g=sysm.L_g, bounds=bounds, soundness=sound) if cross else {}
    selves = sorted({r for r, s in pairs if r == s})
    if selves:
        edges = [(c, t) for c in selves for _i, t in sorted(part.neighbors(c).items())]
        own = classify_edges(part, {c: refs[c] for c in selves}, U, edges=edges, soundness=sound, L_df=sysm.L_df,
                             L_g=sysm.L_g)
        V = {**V, **{(s, s, t): v for (s, t), v in own.items()}}
    return V


def run_chunk(settings_json: dict[str, Any], chunk: int) -> dict[str, Any]:
    """Task entry point (picklable): every case of the systems of one chunk.

    Parameters
    ----------
    settings_json : dict
        ``CampaignSettings.to_json()`` (a plain dict, so the task pickles cheaply).
    chunk : int
        Index of the chunk of systems to run.
    """
    settings = CampaignSettings.from_json(settings_json)
    t0 = time.perf_counter()
    first = chunk * settings.chunk_size
    last = min(settings.systems, first + settings.chunk_size)
    if settings.family == "adversarial":
        from prts_verify.campaigns.adversarial import run_adversarial_case as run
    else:
        run = run_case
    cases = [run(settings, j, k) for j in range(first, last) for k in range(settings.cases)]
    return {"chunk": chunk, "cases": cases, "elapsed": time.perf_counter() - t0}
