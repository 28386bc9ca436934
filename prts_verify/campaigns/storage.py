"""Results of a campaign: aggregation, the JSON result, checkpoints (resume) and reproducer files."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from prts_verify.campaigns.oracles import _oracle_vertex_margin
from prts_verify.campaigns.sampling import _system_from_params
from prts_verify.campaigns.settings import CampaignSettings, _empty_counts
from prts_verify.campaigns.simulation import _simulate, _World
from prts_verify.errors import DimensionError
from prts_verify.geometry import Polytope
from prts_verify.graph import EdgeClass
from prts_verify.partition import GridPartition
from prts_verify.reach import (
    Certificate,
    CertificateKind,
    ControlSet,
    classify_edges,
    edge_problem,
    predict_edges,
)

#: Wall-time floor (seconds) of the throughput figures: an empty campaign divides by it.
_MIN_WALL_TIME = 1e-12


@dataclass(frozen=True, eq=False)
class CampaignResult:
    """Aggregate of a campaign; ``to_json`` has the ``soundness`` keys of docs/specification.md#section-4."""

    settings: CampaignSettings
    cases: int
    counts: dict[str, dict[str, int]]
    checks: dict[str, int]
    violations: list[dict[str, Any]]
    chunks_done: int
    wall_time: float
    compute_time: float
    executor: str = "in-process"
    workers: int = 1
    reproducer_files: list[str] = field(default_factory=list)
    checkpoint: str | None = None

    @property
    def complete(self) -> bool:
        """Whether every chunk has run."""
        return self.chunks_done == self.settings.chunks

    @property
    def verdicts(self) -> dict[str, int]:
        """Verdict counts per class over all settings."""
        out = _empty_counts()
        for c in self.counts.values():
            for k, v in c.items():
                out[k] += v
        return out

    @property
    def total_verdicts(self) -> int:
        """Number of verdicts checked."""
        return sum(self.verdicts.values())

    @property
    def decided_fraction(self) -> float:
        """Fraction of verdicts that are CERTAIN or ABSENT."""
        v = self.verdicts
        return (v["certain"] + v["absent"]) / max(1, sum(v.values()))

    def deterministic_json(self) -> dict[str, Any]:
        """The part of :meth:`to_json` that depends only on the settings (no timings, paths)."""
        v = self.verdicts
        return {
            "cases": self.cases,
            "verdicts": v,
            "total_verdicts": sum(v.values()),
            "violations": len(self.violations),
            "violation_cases": [{k: x[k] for k in ("kind", "seed", "system", "case", "bounds", "soundness")}
                                | {"source": x["source"]["id"], "target": x["target"], "facet": x["facet"]}
                                for x in self.violations],
            "decided_fraction": self.decided_fraction,
            "by_setting": self.counts,
            "checks": self.checks,
            "complete": self.complete,
            "chunks": {"done": self.chunks_done, "total": self.settings.chunks},
            "settings": self.settings.to_json(),
        }

    def to_json(self) -> dict[str, Any]:
        """The ``soundness`` object of docs/specification.md#section-4, with throughput and the
        reproducing command."""
        d = self.deterministic_json()
        for vc, f in zip(d["violation_cases"], self.reproducer_files or [None] * len(self.violations)):
            vc["file"] = f
        t = max(self.wall_time, _MIN_WALL_TIME)
        d["throughput"] = {
            "verdicts_per_s": self.total_verdicts / t,
            "trajectories_per_s": self.checks.get("trajectories", 0) / t,
            "cases_per_s": self.cases / t,
            "wall_time": self.wall_time,
            "compute_time": self.compute_time,
            "executor": self.executor,
            "workers": self.workers,
        }
        d["checkpoint"] = self.checkpoint
        d["reproduce"] = _command(self.settings)
        return d

    def summary(self) -> str:
        """One line for the CLI: cases, verdicts, violations, throughput."""
        v = self.verdicts
        c = self.checks
        return (f"{self.cases} cases, {sum(v.values())} verdicts (certain {v['certain']}, absent {v['absent']}, "
                f"uncertain {v['uncertain']}; decided {self.decided_fraction:.1%}), {c.get('trajectories', 0)} "
                f"closed-loop trajectories, {len(self.violations)} violations; "
                f"{self.total_verdicts / max(self.wall_time, _MIN_WALL_TIME):.0f} verdicts/s over {self.wall_time:.1f} s"
                + ("" if self.complete else f" [partial: {self.chunks_done}/{self.settings.chunks} chunks]"))


def _command(s: CampaignSettings) -> str:
    """The CLI line of these settings; settings without a CLI flag follow as ``--name value``
    (``python -c`` with :func:`run_soundness_campaign` accepts them all as keywords)."""
    dims = " ".join(str(d) for d in s.dims)
    line = (f"prts-verify soundness --systems {s.systems} --cases {s.cases} --seed {s.seed} --dim {dims} "
            f"--bounds {','.join(s.bounds)} --soundness {','.join(s.soundness)}")
    default = CampaignSettings()
    for f in dataclasses.fields(s):
        if f.name in ("systems", "cases", "seed", "dims", "bounds", "soundness"):
            continue
        val = getattr(s, f.name)
        if val != getattr(default, f.name):
            line += f" --{f.name.replace('_', '-')} {','.join(map(str, val)) if isinstance(val, tuple) else val}"
    return line + " --json OUT"


def _aggregate(settings: CampaignSettings, chunks: dict[int, dict[str, Any]]) -> tuple[int, dict, dict, list]:
    counts: dict[str, dict[str, int]] = {}
    checks: dict[str, int] = {}
    violations: list[dict[str, Any]] = []
    cases = 0
    for ch in sorted(chunks):
        for case in sorted(chunks[ch]["cases"], key=lambda c: (c["system"], c["case"])):
            cases += 1
            for key, cnt in case["counts"].items():
                tgt = counts.setdefault(key, _empty_counts())
                for k, v in cnt.items():
                    tgt[k] += v
            for k, v in case["checks"].items():
                checks[k] = checks.get(k, 0) + v
            violations.extend(case["violations"])
    counts = {k: counts[k] for k in sorted(counts)}
    return cases, counts, checks, violations


def _read_checkpoint(path: Path, settings: CampaignSettings) -> dict[int, dict[str, Any]]:
    done: dict[int, dict[str, Any]] = {}
    if not path.exists():
        return done
    with path.open(encoding="utf-8") as fh:
        lines = fh.read().splitlines()
    if not lines:
        return done
    head = json.loads(lines[0])
    if head.get("digest") != settings.digest():
        raise DimensionError(f"checkpoint {path} belongs to other settings ({head.get('settings')}); "
                             "remove it or run without --resume")
    for line in lines[1:]:
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            break  # a line cut by an interruption: that chunk is simply redone
        done[int(rec["chunk"])] = rec
    return done


def checkpoint_path(out: str | Path) -> Path:
    """The checkpoint (JSON lines) next to the output ``out``: ``OUT.checkpoint.jsonl``."""
    p = Path(out)
    return p.with_name(p.name + ".checkpoint.jsonl")


def write_reproducers(violations: list[dict[str, Any]], directory: str | Path) -> list[str]:
    """Write one JSON reproducer per violation; returns the paths.

    Parameters
    ----------
    violations : list of dict
        The violations of a campaign result.
    directory : str or Path
        Where to write them (created if missing).
    """
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    out = []
    for i, v in enumerate(violations):
        p = d / f"violation_s{v['seed']}_sys{v['system']}_case{v['case']}_{i}.json"
        p.write_text(json.dumps(v, indent=1) + "\n", encoding="utf-8")
        out.append(str(p))
    return out


# ----------------------------------------------------------------------------- replay
def replay_reproducer(path: str | Path) -> dict[str, Any]:
    """Re-run the case of a reproducer file and return its fresh violations.

    The file names the settings-independent seed triple ``(seed, system, case)``; the system
    parameters, cell, facet, reference and verdict stored beside it document the violation
    without the toolbox. The replay uses the stored system parameters (so it also works after
    the random family changes) with the campaign defaults for everything else.

    Parameters
    ----------
    path : str or Path
        A reproducer file written by :func:`write_reproducers`.
    """
    rec = json.loads(Path(path).read_text(encoding="utf-8"))
    sysm = _system_from_params(rec["system_params"])
    part = GridPartition(rec["partition"]["lower"], rec["partition"]["upper"], rec["partition"]["shape"])
    pu = rec["P_u"]
    if "problem" in pu:
        U = ControlSet.from_polytope(sysm.problem.P_u)
    elif "vertices" in pu:
        U = ControlSet.from_polytope(Polytope.from_float_vrep(np.asarray(pu["vertices"])))
    else:
        U = ControlSet.box(pu["lower"], pu["upper"])
    r, s = tuple(rec["reference"]["id"]), tuple(rec["source"]["id"])
    t = tuple(rec["target"])
    models = {c: sysm.truth.linearize(part.center_float(c)) for c in {r, s}}
    out: dict[str, Any] = {"file": str(path), "kind": rec["kind"]}
    if rec["bounds"] == "own":
        v = classify_edges(part, {s: models[s]}, U, edges=[(s, t)], soundness="nonlinear", L_df=sysm.L_df,
                           L_g=sysm.L_g)[(s, t)]
    else:
        V = predict_edges(part, [(r, s)], models, U, L_df=sysm.L_df, L_g=sysm.L_g, bounds=rec["bounds"],
                          soundness=rec["soundness"])
        v = V[(r, s, t)]
    out["verdict"] = v.edge_class.value
    own = classify_edges(part, {s: models[s]}, U, edges=[(s, t)])[(s, t)]
    out["own_model"] = own.edge_class.value
    if v.edge_class is EdgeClass.CERTAIN:
        prob = edge_problem(part.cell(s), v.facet, models[s], U)
        out["controls_verify_true_model"] = Certificate(
            CertificateKind.VERTEX_CONTROLS, prob, controls=v.certificate.controls).verify(exact=True)
        if rec["kind"] == "closed_loop" and "x0" in rec["detail"]:
            sim = _simulate(_World(sysm.truth, part), v, part.cell(s), np.asarray(rec["detail"]["x0"]), 1e9)
            out["closed_loop"] = sim
    elif v.edge_class is EdgeClass.ABSENT:
        out["oracle"] = _oracle_vertex_margin(part.cell(s), v.facet, models[s], U, int(v.certificate.vertex))
    return out
