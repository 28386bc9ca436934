"""Own-model decisions: the vertex conditions (1a)-(2b) under a cell's own affine model.

Used for explored cells (identified model) and for the ground truth (true centre
linearizations, docs/specification.md#ground-truth). At ``soundness="nonlinear"`` the CERTAIN side is
tightened by ``||n_i|| rho`` so that the certificate holds for the true ``f(x) + g(x) u`` in the cell;
ABSENT always refers to the model itself (docs/specification.md#erratum-2: "no vertex-control
certificate of this form exists"), so it is not tightened.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from prts_verify.cells import cell_to_json
from prts_verify.dynamics.affine import AffineModel
from prts_verify.errors import DimensionError, PartitionError, UnsupportedExpressionError
from prts_verify.geometry import Polytope
from prts_verify.numeric import VECTOR_NORM_ROUND_REL
from prts_verify.reach.conditions import (
    CellGeometry,
    ControlSet,
    Soundness,
    edge_problem,
    nonlinear_rho,
)
from prts_verify.reach.engine import decide
from prts_verify.reach.outcome import Decision, VerdictCode
from prts_verify.reach.structured import (
    JobResults,
    LinearizedModels,
    _ModelSeq,
    bulk_objects,
    candidate_edges,
    candidate_jobs,
    cell_table,
    run_jobs,
    table_radii,
)
from prts_verify.verdict import CellId, EdgeClass, EdgeVerdict, _Deferred, new_verdict

__all__ = ["GroundTruth", "classify_edge", "classify_edges", "ground_truth"]


def _rho(soundness: Soundness, geom: CellGeometry, x_e: np.ndarray, U: ControlSet,
         L_df: float | None, L_g: float | None, x_err: float = 0.0) -> float:
    if soundness is Soundness.PWA:
        return 0.0
    if L_df is None or L_g is None:
        raise DimensionError("soundness='nonlinear' needs the Lipschitz constants L_df and L_g")
    return nonlinear_rho(geom, x_e, U, L_df, L_g, x_err=x_err)


def _verdict(dec: Decision, s: CellId, t: CellId, facet: int, reason: str, reference: CellId | None = None
             ) -> EdgeVerdict:
    return EdgeVerdict(s, t, facet, dec.edge_class, dec.certificate, dec.margin,
                       f"{reason}: {dec.reason}", reference, dec.slack_lower)


def classify_edge(
    cell: Polytope,
    exit_facet: int,
    model: AffineModel,
    P_u: object,
    *,
    soundness: str | Soundness = "pwa",
    L_df: float | None = None,
    L_g: float | None = None,
    backend: object = "enumeration",
) -> EdgeVerdict:
    """Classify the exit of one polytope through ``exit_facet`` under its own model.

    .. math::  n_e^\\top (A v_j + B u_j + c) > 0,\\quad
               n_i^\\top (A v_j + B u_j + c) \\le 0\\ (i \\in W_j \\setminus \\{e\\}),\\quad u_j \\in P_u

    Parameters
    ----------
    cell : Polytope
    exit_facet : int
    model : AffineModel
        Its ``x_e`` (else the vertex centroid) is the centre for ``rho``.
    P_u : ControlSet, Polytope or (lower, upper)
    soundness : {"pwa", "nonlinear"}
    L_df, L_g : float
        Needed for ``"nonlinear"``.
    backend : LP backend name or object

    Returns
    -------
    EdgeVerdict
        ``source`` and ``target`` are None.

    Raises
    ------
    PartitionError, DimensionError, NonFiniteError, EmptyPolytopeError, UnboundedError

    Notes
    -----
    Paper: conditions (1a)-(2b), corrected as in docs/specification.md#erratum-2.
    """
    sound = Soundness.parse(soundness)
    U = ControlSet.parse(P_u)
    geom = CellGeometry(cell) if isinstance(cell, Polytope) else cell
    prob = edge_problem(geom, exit_facet, model, U)
    x_e = model.x_e if model.x_e is not None else geom.polytope.centroid_float
    rho = _rho(sound, geom, x_e, U, L_df, L_g)
    if rho:
        prob = edge_problem(geom, exit_facet, model, U, rho=rho)
    dec = decide([prob], backend=backend)[0]
    return _verdict(dec, None, None, int(exit_facet), "own model")


def classify_edges(
    partition: Any,
    models: Mapping[CellId, AffineModel],
    P_u: object,
    *,
    soundness: str | Soundness = "pwa",
    L_df: float | None = None,
    L_g: float | None = None,
    edges: Iterable[tuple[CellId, CellId]] | None = None,
    backend: object = "enumeration",
    formulation: str = "orthant",
) -> dict[tuple[CellId, CellId], EdgeVerdict]:
    """Classify many candidate edges ``s -> t`` under the models of their sources, in one batch.

    Parameters
    ----------
    partition : GridPartition or PolytopePartition
    models : mapping cell id -> AffineModel
        The model of every source cell to classify (edges out of cells without a model are
        skipped).
    P_u : ControlSet, Polytope or (lower, upper)
    soundness : {"pwa", "nonlinear"}
    L_df, L_g : float, optional
        Needed for ``"nonlinear"``.
    edges : iterable of (s, t), optional
        Default: every candidate edge whose source has a model.
    backend, formulation
        See :func:`prts_verify.reach.engine.decide`.

    Returns
    -------
    dict (s, t) -> EdgeVerdict

    Raises
    ------
    PartitionError
        An edge between non-adjacent cells, an unknown cell.
    DimensionError
        A model of the wrong dimension.
    """
    sound = Soundness.parse(soundness)
    U = ControlSet.parse(P_u)
    if edges is None:
        todo = [(s, t, i) for s, t, i in candidate_edges(partition) if s in models]
    else:
        todo = []
        for s, t in edges:
            if s not in models:
                raise PartitionError(f"no model given for the source cell {s!r}")
            todo.append((s, t, partition.shared_facet(s, t)[0]))
    if not todo:
        return {}
    n = partition.n
    src_index: dict[CellId, int] = {}
    mlist: list[AffineModel] = []
    rho_s: list[float] = []
    mu_s: list[np.ndarray | None] = []
    for s, _t, _i in todo:
        if s in src_index:
            continue
        mdl = models[s]
        if not isinstance(mdl, AffineModel) or mdl.n != n or mdl.m != U.m:
            raise DimensionError(f"model of cell {s!r}: expected an AffineModel with n={n}, m={U.m}, got {mdl!r}")
        src_index[s] = len(mlist)
        mlist.append(mdl)
        enc = mdl.enclosure
        mu_s.append(enc)
        if sound is Soundness.PWA:
            rho_s.append(0.0)
        else:
            x_e = mdl.x_e if mdl.x_e is not None else partition.center_float(s)
            x_err = 0.0 if enc is None else float(np.linalg.norm(enc.x_err)) * (1.0 + VECTOR_NORM_ROUND_REL)
            rho_s.append(_rho(sound, CellGeometry.of(partition.cell(s)), x_e, U, L_df, L_g, x_err))
    cells = [s for s, _t, _i in todo]
    midx = np.fromiter((src_index[s] for s in cells), dtype=np.intp, count=len(cells))
    facet = np.fromiter((i for _s, _t, i in todo), dtype=np.intp, count=len(cells))
    rho = np.asarray(rho_s)[midx]
    delta = mu = None
    if any(x is not None for x in mu_s):
        # a true linearization's enclosure radius at the cell's vertices is carried like delta
        per = _own_radii(partition, list(src_index), mu_s, U)
        delta = per[midx]
        mu = delta.max(axis=1)
    res, cls, marg, slack, reasons = run_jobs(partition, cells, facet, mlist, midx, U, np.zeros(len(cells)), delta,
                                              rho, backend=backend, formulation=formulation, mu=mu)
    return _verdicts(todo, res, cls, marg, slack, reasons, "own model", None)


_CLASS = tuple(c.edge_class for c in VerdictCode)  # index = the engine's code
_UNC = int(VerdictCode.UNCERTAIN)  # a plain int: compared once per verdict in bulk


def _own_radii(partition: Any, sources: list, encs: list, U: ControlSet) -> np.ndarray:
    """Enclosure radii (K, max M) of the models ``encs`` (None: zeros) at the vertices of their
    own cells ``sources``, vectorized over the cells."""
    from prts_verify.dynamics.enclosure import enclosure_radii

    table = cell_table(partition)
    rows = np.fromiter((table.index[s] for s in sources), dtype=np.intp, count=len(sources))
    have = np.array([e is not None for e in encs])
    n = partition.n
    m = U.m
    EA = np.zeros((len(encs), n, n))
    EB = np.zeros((len(encs), n, m))
    Ec = np.zeros((len(encs), n))
    Xc = np.zeros((len(encs), n))
    Xe = np.zeros((len(encs), n))
    for k, e in enumerate(encs):
        if e is not None:
            EA[k], EB[k], Ec[k], Xc[k], Xe[k] = e.E_A, e.E_B, e.E_c, e.x_c, e.x_err
    u_bar = U.abs_max_upper
    out = table_radii(table, rows, lambda ids, V, dv: enclosure_radii(
        EA[ids][:, None], EB[ids][:, None], Ec[ids][:, None], Xc[ids][:, None], Xe[ids][:, None], V, dv, u_bar))
    out[~have] = 0.0
    return out


def _verdicts(todo: list, res: JobResults, cls: np.ndarray, marg: np.ndarray, slack: np.ndarray,
              reasons: list[str], prefix: str, refs: list | None) -> dict:
    """EdgeVerdicts of a job batch, certificates deferred (built on first access)."""
    out = {}
    cert = res.certificate
    pre: dict[str, str] = {}
    with bulk_objects():
        _fill(out, todo, cls, marg, slack, reasons, prefix, refs, cert, pre)
    return out


def _fill(out: dict, todo: list, cls: np.ndarray, marg: np.ndarray, slack: np.ndarray, reasons: list[str],
          prefix: str, refs: list | None, cert: Any, pre: dict) -> None:
    # The verdicts are built without the frozen-dataclass __init__ (one object.__setattr__ per
    # field): ``new_verdict`` fills the instance dict with exactly the entries __init__ makes
    # (tests/reach/test_kernels.py compares them), in the same order.
    new = new_verdict
    for k, ((s, t, i), c, mg, sl, why) in enumerate(zip(todo, cls.tolist(), marg.tolist(), slack.tolist(), reasons)):
        if refs is None:  # own models: one reason string per distinct engine reason
            r = pre.get(why)
            if r is None:
                r = pre[why] = f"{prefix}: {why}"
            out[(s, t)] = new(s, t, i, _CLASS[c], _Deferred(cert, (k,)) if c != _UNC else None, mg, r, None, sl)
            continue
        ref = refs[k]
        r = pre.get((ref, why))
        if r is None:
            r = pre[(ref, why)] = f"{prefix} from {ref}: {why}"
        out[(ref, s, t)] = new(s, t, i, _CLASS[c], _Deferred(cert, (k,)) if c != _UNC else None, mg, r, ref, sl)


@dataclass(frozen=True, eq=False)
class GroundTruth:
    """Ground-truth edge set (docs/specification.md#ground-truth) with its verdicts; ``to_json`` gives the
    ``ground-truth`` object of docs/specification.md#section-4."""

    problem: str
    verdicts: dict[tuple[CellId, CellId], EdgeVerdict]
    cells: int
    models: Mapping[CellId, AffineModel] = field(repr=False)

    @property
    def existing(self) -> list[tuple[CellId, CellId]]:
        """The edges that exist (CERTAIN under the true linearization)."""
        return [k for k, v in self.verdicts.items() if v.edge_class is EdgeClass.CERTAIN]

    def counts(self) -> dict[str, int]:
        """Verdict counts per class."""
        out = {c.value: 0 for c in EdgeClass}
        for v in self.verdicts.values():
            out[v.edge_class.value] += 1
        return out

    def to_json(self) -> dict[str, Any]:
        """The ``ground-truth`` object of docs/specification.md#section-4."""
        c = self.counts()
        return {
            "problem": self.problem,
            "cells": self.cells,
            "candidate_edges": len(self.verdicts),
            "existing_edges": c["certain"],
            "absent_edges": c["absent"],
            "undecided_edges": c["uncertain"],
            "edges": [[cell_to_json(s), cell_to_json(t)]
                      for s, t in self.existing],
        }

    def dumps(self) -> str:
        """``to_json`` as a JSON string."""
        return json.dumps(self.to_json())

    def __repr__(self) -> str:
        c = self.counts()
        name = f"{self.problem!r}, " if self.problem else ""
        return (f"GroundTruth({name}{self.cells} cells, {len(self.verdicts)} candidate edges: "
                f"{c['certain']} exist, {c['absent']} absent, {c['uncertain']} undecided)")

    def _repr_html_(self) -> str:
        c = self.counts()
        reasons: dict[str, int] = {}
        for v in self.verdicts.values():
            if v.edge_class is EdgeClass.UNCERTAIN:
                key = v.reason.split(":")[1].strip() if ":" in v.reason else v.reason
                reasons[key] = reasons.get(key, 0) + 1
        rows = "".join(f"<tr><td>{k}</td><td>{n}</td></tr>" for k, n in sorted(reasons.items(), key=lambda x: -x[1]))
        why = f"<br><i>undecided, by reason</i><table>{rows}</table>" if rows else ""
        return (f"<b>GroundTruth</b> {self.problem or ''}: {self.cells} cells, {len(self.verdicts)} candidate edges"
                f"<table><tr><th>exist (certain)</th><th>no certificate (absent)</th><th>undecided</th></tr>"
                f"<tr><td>{c['certain']}</td><td>{c['absent']}</td><td>{c['uncertain']}</td></tr></table>{why}")


def ground_truth(partition: Any, system: Any, P_u: object, *, name: str = "", backend: object = "enumeration",
                 ) -> GroundTruth:
    """Decide every candidate edge under the true centre linearization of its source cell.

    Parameters
    ----------
    partition : Partition
    system : ControlAffineSystem
        Anything with ``linearize(x_e) -> AffineModel``.
    P_u : ControlSet, Polytope or (lower, upper)
    name : str
        Problem name for the JSON output.
    backend : {"enumeration", "clarabel", "cvxpy"} or LPBackend
        Proposal LP solver (:func:`prts_verify.reach.lp.get_backend`); its answers are
        verified, never trusted.

    Returns
    -------
    GroundTruth
        ``existing`` = CERTAIN edges. Any UNCERTAIN edge here is a numerically degenerate tie
        that neither certificate could settle; it is reported, never rounded to a class.

    Notes
    -----
    Paper: Fig. 1 (left); eq. (piecewise affine) at every cell centre (docs/specification.md#ground-truth).
    """
    table = cell_table(partition)
    lm = LinearizedModels.of(system, table.cells, table.centers, table.center_err)
    if lm is None:
        models = {cid: system.linearize(partition.center_float(cid)) for cid in partition.cells}
        verdicts = classify_edges(partition, models, P_u, backend=backend)
        return GroundTruth(name, verdicts, len(partition.cells), models)
    U = ControlSet.parse(P_u)
    if lm.B.shape[1:] != (partition.n, U.m):
        raise DimensionError(f"system: g(x) has shape {lm.B.shape[1:]}, expected ({partition.n}, {U.m})")
    todo, cells, midx, facet = candidate_jobs(partition)  # lm's cells are the table's: same rows
    zeros = np.zeros(len(cells))
    # the rows use the float linearization; its rigorous enclosure radius mu(v) at the cell's own
    # vertices is carried like delta, so the verdicts hold for the exact linearization
    allrows = np.arange(len(table.cells), dtype=np.intp)
    u_bar = U.abs_max_upper
    if lm.enclosure is None:
        raise UnsupportedExpressionError(
            "ground_truth: the system's expressions have no interval extension here, so the float "
            "linearizations cannot be enclosed rigorously (supported: + * pow sin cos exp log sqrt Abs tanh atan)")
    mu_cell = table_radii(table, allrows, lambda ids, V, dv: lm.radii(allrows[ids], V, dv, u_bar))
    delta = mu_cell[midx]
    res, cls, marg, slack, reasons = run_jobs(partition, cells, facet, _ModelSeq(lm), midx, U, zeros, delta, zeros,
                                              backend=backend, formulation="orthant",
                                              model_arrays=(lm.A, lm.B, lm.c), mu=delta.max(axis=1), rowsel=midx)
    verdicts = _verdicts(todo, res, cls, marg, slack, reasons, "own model", None)
    return GroundTruth(name, verdicts, len(partition.cells), lm)
