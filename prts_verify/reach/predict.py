"""Predicted reachability of unexplored cells: Propositions 1 and 2
(docs/specification.md#erratum-5, docs/specification.md#erratum-6).

For an unexplored source cell ``s`` and an explored reference ``r``, the rows are formed with
the vertices and facets of ``s`` and the model ``(A_r, B_r, c_r)`` of ``r``, perturbed by the
Appendix A bounds of the pair: :math:`\\varepsilon_B \\ge \\|B_s - B_r\\|` and
:math:`\\delta_j \\ge \\|(A_s v_j + c_s) - (A_r v_j + c_r)\\|` (``bounds="paper"``:
:math:`\\varepsilon_A\\|v_j\\| + \\varepsilon_c`; ``"tight"``: docs/specification.md#erratum-4).

* Prop. 1 (narrowed set feasible at every vertex) => CERTAIN for the true centre model of ``s``;
  solved as one LP per vertex in ``(u, t)``, ``t >= |u|``, or as the union of its ``2^m``
  orthant pieces (the same set), and re-verified with the exact ``|u_j|``.
* Prop. 2 (at *some* vertex, *every* closed orthant piece of the expanded set infeasible) =>
  ABSENT. The orthant is chosen per vertex: a single orthant shared by all vertices is unsound
  for Prop. 2 (see ``tests/canonical/test_reach_canonical.py``).

Every verdict of every reference is sound, so they combine: CERTAIN if any reference proves
it, ABSENT if any proves absence; both at once is a bug, reported as a conflict.
"""

from __future__ import annotations

import json
from collections import defaultdict
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from prts_verify.bounds import difference_bounds_batch, matrix_norm_upper
from prts_verify.dynamics.affine import AffineModel
from prts_verify.errors import DimensionError, OptionError
from prts_verify.numeric import round_up
from prts_verify.reach.conditions import CellGeometry, ControlSet, EdgeProblem, Soundness, edge_problem
from prts_verify.reach.decide import _own_radii, _rho, _verdict, _verdicts, ground_truth
from prts_verify.reach.engine import decide
from prts_verify.reach.outcome import VerdictCode
from prts_verify.reach.structured import cell_table, run_jobs
from prts_verify.verdict import CellId, EdgeClass, EdgeVerdict, combine

__all__ = ["PredictionReport", "combine_verdicts", "predict_all", "predict_edge", "predict_edges", "prediction_problem"]

BoundFn = Callable[[CellId, CellId], Any]


def _norm_up(x: np.ndarray) -> float:
    """Rigorous upper bound of the Euclidean norm of a non-negative float vector."""
    x = np.asarray(x, dtype=np.float64)
    if not np.any(x):
        return 0.0
    return float(round_up(np.sqrt(round_up(np.sum(x * x)))))


def _delta(bound: Any, geom: CellGeometry) -> np.ndarray:
    """``bound.delta`` at the cell's vertices, covering their float representation error.

    The float vertices may differ from the exact ones by rounding (cells with coordinates
    like 1/5); the bounds are Lipschitz in ``v``, so a rigorous upper bound of the Euclidean
    rounding error is passed on (0 for float-exact geometry).
    """
    V = geom.vertices_float
    if geom.float_exact:
        return bound.delta(V)
    # the largest Euclidean distance from a float vertex to its exact vertex, from the exact
    # per-coordinate errors (an absolute bound, so subnormal coordinates are covered too)
    dv = geom.vertex_error
    err = float(np.max(round_up(np.sqrt(round_up(np.sum(dv * dv, axis=-1))))))
    try:
        return bound.delta(V, v_err=err)
    except TypeError:
        # A user-supplied bound without v_err: inflate by the worst Lipschitz slope it can have.
        return bound.delta(V) + err * float(getattr(bound, "eps_A", 0.0) or 0.0)


def predict_edge(
    cell_s: Any,
    exit_facet: int,
    model_r: AffineModel,
    bound: Any,
    P_u: object,
    *,
    rho: float = 0.0,
    backend: object = "enumeration",
    formulation: str = "orthant",
) -> EdgeVerdict:
    """Classify one exit of an unexplored cell from a reference model and a difference bound.

    Parameters
    ----------
    cell_s : Polytope or CellGeometry
        The unexplored source cell.
    exit_facet : int
    model_r : AffineModel
        The reference's model.
    bound : object with ``eps_B`` and ``delta(v)``
        E.g. :class:`prts_verify.bounds.DifferenceBound` for the pair (r, s); only these two
        are used, so the engine does not depend on how they were computed.
    P_u : ControlSet, Polytope or (lower, upper)
    rho : float
        Nonlinear margin of ``s`` (0 at ``pwa``).
    backend : {"enumeration", "clarabel", "cvxpy"} or LPBackend
        Proposal LP solver (verified, never trusted; :func:`prts_verify.reach.engine.decide`).
    formulation : {"orthant", "t"}
        How Prop. 1's union over the ``2^m`` sign orthants is solved: one LP per orthant or
        the single LP with ``t >= |u|`` (docs/specification.md#erratum-5; equal
        answers).

    Returns
    -------
    EdgeVerdict

    Raises
    ------
    PartitionError, DimensionError, NonFiniteError
        Bad input (:func:`prediction_problem`).

    Notes
    -----
    Paper: Prop. 1 eq. (narrow ineq), Prop. 2 eq. (expand ineq); roles and orthants as in
    docs/specification.md#erratum-5 and docs/specification.md#erratum-6.
    """
    prob = prediction_problem(cell_s, exit_facet, model_r, bound, P_u, rho=rho)
    dec = decide([prob], backend=backend, formulation=formulation)[0]
    return _verdict(dec, None, None, int(exit_facet), "Prop. 1-2")


def prediction_problem(cell_s: Any, exit_facet: int, model_r: AffineModel, bound: Any, P_u: object, *,
                       rho: float = 0.0) -> EdgeProblem:
    """The vertex conditions of one exit of an unexplored cell under a reference model, with
    the difference bound of the pair: the one problem Prop. 1-2 (:func:`predict_edge`) and its
    SOCP form (:func:`prts_verify.reach.socp.predict_edge_socp`) decide.

    .. math::

        \\delta_j \\ge \\|(A_s v_j + c_s) - (A_r v_j + c_r)\\|, \\qquad
        \\varepsilon_B \\ge \\|B_s - B_r\\|

    Parameters
    ----------
    cell_s, exit_facet, model_r, bound, P_u, rho
        As for :func:`predict_edge`.

    Returns
    -------
    EdgeProblem
        ``delta`` holds ``bound.delta`` at the vertices (covering their float rounding); the
        reference model's enclosure radius, if any, is added by
        :func:`~prts_verify.reach.conditions.edge_problem`.

    Raises
    ------
    DimensionError
        ``bound`` without ``eps_B`` and ``delta(v)``, or bad dimensions (``edge_problem``).
    PartitionError, NonFiniteError
        As for :func:`~prts_verify.reach.conditions.edge_problem`.

    Notes
    -----
    Paper: Prop. 1 eq. (narrow ineq), Prop. 2 eq. (expand ineq), Appendix A; corrected as in
    docs/specification.md#erratum-4, docs/specification.md#erratum-5 and docs/specification.md#erratum-6.
    """
    geom = cell_s if isinstance(cell_s, CellGeometry) else CellGeometry.of(cell_s)
    if not hasattr(bound, "eps_B") or not hasattr(bound, "delta"):
        raise DimensionError(f"bound: expected an object with eps_B and delta(v), got {type(bound).__name__}")
    delta = np.asarray(_delta(bound, geom), dtype=float)
    return edge_problem(geom, exit_facet, model_r, P_u, eps_B=float(bound.eps_B), delta=delta, rho=rho)


def predict_edges(
    partition: Any,
    pairs: Iterable[tuple[CellId, CellId]],
    models_r: Mapping[CellId, AffineModel],
    P_u: object,
    *,
    L_df: float,
    L_g: float,
    bounds: str | BoundFn = "tight",
    soundness: str | Soundness = "pwa",
    backend: object = "enumeration",
    formulation: str = "orthant",
    b_norm: str = "l1",
) -> dict[tuple[CellId, CellId, CellId], EdgeVerdict]:
    """Classify every edge out of ``s`` for every pair ``(r, s)`` in one batch.

    Parameters
    ----------
    partition : Partition
    pairs : iterable of (r, s)
        Reference (explored) and source (unexplored) cells.
    models_r : mapping r -> AffineModel
        The reference models (``x_e`` is the reference centre; else the cell centre).
    P_u : ControlSet, Polytope or (lower, upper)
    L_df, L_g : float
        Lipschitz constants (Assumption 2).
    bounds : {"paper", "tight"} or callable (r, s) -> bound
        How ``eps_B`` and ``delta`` are computed (:func:`prts_verify.bounds.difference_bound`).
    soundness : {"pwa", "nonlinear"}
    backend, formulation : see :func:`prts_verify.reach.engine.decide`
    b_norm : {"l1", "socp"}
        How Prop. 1 bounds the B-difference term: ``"l1"`` (:math:`\\varepsilon_B\\|n\\|\\|u\\|_1`,
        the batched LPs) or ``"socp"``: additionally, every edge the L1 form leaves UNCERTAIN
        with :math:`\\varepsilon_B > 0` and ``m >= 2`` is tried with the tighter
        :math:`\\varepsilon_B\\|n\\|\\|u\\|_2` (:func:`prts_verify.reach.socp.decide_socp`, one
        Clarabel call per edge, checked exactly; CERTAIN only, ABSENT stays with Prop. 2). The
        SOCP form is never weaker than the L1 one, so this equals running it on every edge.

    Returns
    -------
    dict (r, s, t) -> EdgeVerdict

    Notes
    -----
    The bounds relate the *true centre linearizations* of ``r`` and ``s``; with an identified
    reference model the identification error is not covered (docs/specification.md#erratum-10).
    """
    sound = Soundness.parse(soundness)
    U = ControlSet.parse(P_u)
    geoms: dict[CellId, CellGeometry] = {}
    rhos: dict[CellId, float] = {}
    nbrs: dict[CellId, list] = {}
    verrs: dict[CellId, float] = {}

    def geom(c: CellId) -> CellGeometry:
        g = geoms.get(c)
        if g is None:
            g = geoms[c] = CellGeometry.of(partition.cell(c))
        return g

    table = cell_table(partition)
    cerr_of = {}

    def cerr(c: CellId) -> float:
        e = cerr_of.get(c)
        if e is None:
            e = cerr_of[c] = _norm_up(table.center_err[table.index[c]])
        return e

    mindex: dict[CellId, int] = {}
    mlist: list[AffineModel] = []
    m_norm: list[float] = []
    # one row per pair; the jobs (one per exit of s) index into them
    p_src: list[CellId] = []
    p_model: list[int] = []
    p_enc: list[Any] = []
    p_eps: list[float] = []
    p_delta: list[np.ndarray | None] = []
    p_xr: list[np.ndarray] = []
    p_cerr: list[float] = []
    todo: list[tuple[CellId, CellId, int]] = []
    refs: list[CellId] = []
    jpair: list[int] = []
    for r, s in pairs:
        if r not in models_r:
            raise DimensionError(f"no model given for the reference cell {r!r}")
        mdl = models_r[r]
        if s not in table.index:
            raise DimensionError(f"unknown source cell {s!r}")
        if not isinstance(mdl, AffineModel) or mdl.n != partition.n or mdl.m != U.m:
            raise DimensionError(f"model of reference {r!r}: expected n={partition.n}, m={U.m}, got {mdl!r}")
        enc = getattr(mdl, "enclosure", None)
        k = mindex.get(r)
        if k is None:
            k = mindex[r] = len(mlist)
            mlist.append(mdl)
            # the bounds relate EXACT linearizations: ||A_r|| covers the float A_r's error
            A_err = 0.0 if enc is None else _norm_up(enc.E_A.reshape(-1))
            nrm = matrix_norm_upper(mdl.A)
            m_norm.append(float(round_up(nrm + A_err)) if A_err else nrm)
        if callable(bounds):
            gs = geom(s)
            bd = bounds(r, s)
            delta = np.asarray(_delta(bd, gs), dtype=float).reshape(-1)
            eps_B = float(bd.eps_B)
            if delta.shape != (gs.M,) or not np.all(np.isfinite(delta)) or np.any(delta < 0) or not eps_B >= 0:
                raise DimensionError(f"bound for ({r!r}, {s!r}): need eps_B >= 0 and one delta >= 0 per vertex")
            p_delta.append(delta)
            p_eps.append(eps_B)
        else:
            p_delta.append(None)
            p_eps.append(0.0)
        p_xr.append(mdl.x_e if mdl.x_e is not None else partition.center_float(r))
        # the float centres' rounding (zero where the centres are floats)
        p_cerr.append(cerr(s) + cerr(r))
        p_src.append(s)
        p_model.append(k)
        p_enc.append(enc)
        if s not in rhos:
            rhos[s] = 0.0 if sound is Soundness.PWA else _rho(sound, geom(s), partition.center_float(s), U, L_df,
                                                               L_g, cerr(s))
        nb = nbrs.get(s)
        if nb is None:
            nb = nbrs[s] = sorted(partition.neighbors(s).items())
        q = len(p_src) - 1
        for i, t in nb:
            todo.append((s, t, int(i)))
            refs.append(r)
            jpair.append(q)
    if not todo:
        return {}
    P = len(p_src)
    src_rows = np.fromiter((table.index[s] for s in p_src), dtype=np.intp, count=P)
    Mmax = int(table.M[src_rows].max())
    Dp = np.zeros((P, Mmax))
    eps_p = np.asarray(p_eps)
    if callable(bounds):
        for q, d in enumerate(p_delta):
            Dp[q, : d.shape[0]] = d
    else:
        # Appendix A bounds of every pair at once (the per-pair formulas, vectorized)
        for s in set(p_src):
            if s not in verrs:
                # the largest Euclidean rounding error of the source's float vertices (the
                # table's exact per-coordinate errors; zero for float-exact cells)
                row = table.index[s]
                dv = table.verr[table.struct[row]][table.local[row]]
                verrs[s] = float(np.max(round_up(np.sqrt(round_up(np.sum(dv * dv, axis=-1)))))) if dv.any() else 0.0
        Xs = table.centers[src_rows]
        Xr = np.stack(p_xr)
        An = np.asarray(m_norm)[np.asarray(p_model, dtype=np.intp)]
        Ce = np.asarray(p_cerr)
        Ve = np.fromiter((verrs[s] for s in p_src), dtype=np.float64, count=P)
        st = table.struct[src_rows]
        for sv in np.unique(st).tolist():
            ids = np.nonzero(st == sv)[0]
            V = table.vertices[sv][table.local[src_rows[ids]]]
            e, dl = difference_bounds_batch(Xr[ids], Xs[ids], An[ids], L_df, L_g, V, bounds=bounds,
                                            center_err=Ce[ids], v_err=Ve[ids])
            eps_p[ids] = e
            Dp[ids, : V.shape[1]] = dl
    # the reference's float model stands for its exact linearization: its enclosure radius at
    # the source's vertices is added (vectorized over the pairs)
    jp = np.asarray(jpair, dtype=np.intp)
    mu = None
    if any(e is not None for e in p_enc):
        per = _own_radii(partition, p_src, p_enc, U)
        Dp[:, : per.shape[1]] += per
        mu = per.max(axis=1)[jp]
    D = Dp[jp]
    jcell = [s for s, _t, _i in todo]
    jmodel = np.asarray(p_model, dtype=np.intp)[jp]
    jrho = np.fromiter((rhos[s] for s in jcell), dtype=np.float64, count=len(jcell))
    if b_norm not in ("l1", "socp"):
        raise OptionError(f"b_norm must be 'l1' or 'socp', got {b_norm!r}")
    res, cls, marg, slack, reasons = run_jobs(
        partition, jcell, np.array([i for _s, _t, i in todo], dtype=np.intp), mlist, jmodel,
        U, eps_p[jp], D, jrho, backend=backend, formulation=formulation, mu=mu)
    out = _verdicts(todo, res, cls, marg, slack, reasons, "Prop. 1-2", refs)
    if b_norm == "socp" and U.m >= 2:
        from prts_verify.reach.socp import decide_socp

        eps_j = eps_p[jp]
        for k in np.nonzero((cls == VerdictCode.UNCERTAIN) & (eps_j > 0))[0].tolist():
            s, t, i = todo[k]
            v = decide_socp(res.problem(k))
            if v.edge_class is EdgeClass.CERTAIN:
                out[(refs[k], s, t)] = v.replace(source=s, target=t, reference=refs[k],
                                                 reason=f"Prop. 1 (SOCP) from {refs[k]}: {v.reason.split(': ', 1)[-1]}")
    return out


def combine_verdicts(
    verdicts: Mapping[tuple[CellId, CellId, CellId], EdgeVerdict],
) -> tuple[dict[tuple[CellId, CellId], EdgeClass], list[tuple[CellId, CellId]]]:
    """Combine the verdicts of all references per edge (docs/specification.md#edge-classes).

    Returns ``(classes, conflicts)``: CERTAIN if any reference proves it, ABSENT if any proves
    absence; edges where both happen are listed in ``conflicts`` (a bug to report) and kept
    UNCERTAIN in ``classes``. The rule is :func:`prts_verify.verdict.combine`, the graph's.
    """
    per_edge: dict[tuple[CellId, CellId], list[EdgeVerdict]] = defaultdict(list)
    for (_r, s, t), v in verdicts.items():
        per_edge[(s, t)].append(v)
    classes: dict[tuple[CellId, CellId], EdgeClass] = {}
    conflicts = []
    for k, vs in per_edge.items():
        c = combine(vs)
        classes[k] = c.verdict.edge_class
        if c.conflict:
            conflicts.append(k)
    return classes, conflicts


def _counts(classes: Iterable[EdgeClass]) -> dict[str, int]:
    out = {c.value: 0 for c in EdgeClass}
    for c in classes:
        out[c.value] += 1
    return out


@dataclass(frozen=True, eq=False)
class PredictionReport:
    """What ``prts-verify predict`` prints (docs/specification.md#section-4)."""

    bounds: str
    soundness: str
    verdicts: dict[tuple[CellId, CellId, CellId], EdgeVerdict] = field(repr=False)
    truth: dict[tuple[CellId, CellId], EdgeClass] = field(repr=False)
    combined: dict[tuple[CellId, CellId], EdgeClass] = field(repr=False)
    conflicts: list[tuple[CellId, CellId]]

    @property
    def unsound(self) -> list[tuple[CellId, CellId, CellId]]:
        """The (r, s, t) verdicts contradicted by the ground truth."""
        return [k for k, v in self.verdicts.items() if v.edge_class.contradicts(self.truth[(k[1], k[2])])]

    def to_json(self) -> dict[str, Any]:
        """The ``predict`` object of docs/specification.md#section-4."""
        c = _counts(v.edge_class for v in self.verdicts.values())
        cc = _counts(self.combined.values())
        cu = sum(v.contradicts(self.truth[k]) for k, v in self.combined.items())
        n = max(1, len(self.combined))
        return {
            "bounds": self.bounds,
            "soundness": self.soundness,
            "classifications": len(self.verdicts),
            "certain": c["certain"],
            "absent": c["absent"],
            "uncertain": c["uncertain"],
            "unsound": len(self.unsound),
            "combined": {
                "edges": len(self.combined),
                "certain": cc["certain"],
                "absent": cc["absent"],
                "uncertain": cc["uncertain"],
                "unsound": cu,
                "conflicts": len(self.conflicts),
                "decided_fraction": (cc["certain"] + cc["absent"]) / n,
            },
        }

    def dumps(self) -> str:
        """``to_json`` as a JSON string."""
        return json.dumps(self.to_json())

    def __repr__(self) -> str:
        j = self.to_json()
        cb = j["combined"]
        return (f"PredictionReport(bounds={self.bounds!r}, soundness={self.soundness!r}: {j['classifications']} "
                f"classifications, combined {cb['certain']} certain / {cb['absent']} absent / {cb['uncertain']} "
                f"uncertain of {cb['edges']} edges, unsound {j['unsound']}, conflicts {cb['conflicts']})")

    def _repr_html_(self) -> str:
        j = self.to_json()
        cb = j["combined"]

        def row(label: str, d: dict) -> str:
            return (f"<tr><td>{label}</td><td>{d['certain']}</td><td>{d['absent']}</td><td>{d['uncertain']}</td>"
                    f"<td>{d['unsound']}</td></tr>")

        return (f"<b>PredictionReport</b> (Prop. 1-2, bounds={self.bounds}, soundness={self.soundness})"
                "<table><tr><th></th><th>certain</th><th>absent</th><th>uncertain</th><th>unsound</th></tr>"
                + row(f"per (reference, source) pair ({j['classifications']})", j)
                + row(f"combined per edge ({cb['edges']})", cb)
                + f"</table>decided: {cb['decided_fraction']:.1%}; conflicts: {cb['conflicts']}")


def predict_all(
    partition: Any,
    system: Any,
    P_u: object,
    L_df: float,
    L_g: float,
    *,
    bounds: str = "tight",
    soundness: str | Soundness = "pwa",
    truth: Any = None,
    backend: object = "enumeration",
    b_norm: str = "l1",
) -> PredictionReport:
    """For every ordered pair (reference ``r``, adjacent source ``s``), with ``r`` modelled by its
    true centre linearization, classify every edge out of ``s``; compare with the ground truth.

    Parameters
    ----------
    partition, system, P_u, L_df, L_g
        As for :func:`ground_truth` and :func:`predict_edges`.
    bounds : {"paper", "tight"}
    soundness : {"pwa", "nonlinear"}
    truth : GroundTruth, optional
        Reused if given (else computed).
    backend : {"enumeration", "clarabel", "cvxpy"} or LPBackend
        Proposal LP solver of both the ground truth and the predictions (verified, never
        trusted; :func:`prts_verify.reach.engine.decide`).
    b_norm : {"l1", "socp"}
        The B-term of Prop. 1 (:func:`predict_edges`).

    Returns
    -------
    PredictionReport
        ``to_json()`` has the keys of docs/specification.md#section-4.
    """
    sound = Soundness.parse(soundness)
    gt = truth if truth is not None else ground_truth(partition, system, P_u, backend=backend)
    models = gt.models
    pairs = [(r, s) for r in partition.cells for _i, s in sorted(partition.neighbors(r).items())]
    verdicts = predict_edges(partition, pairs, models, P_u, L_df=L_df, L_g=L_g, bounds=bounds,
                             soundness=sound, backend=backend, b_norm=b_norm)
    combined, conflicts = combine_verdicts(verdicts)
    truth_cls = {k: v.edge_class for k, v in gt.verdicts.items()}
    return PredictionReport(str(bounds), sound.value, verdicts, truth_cls, combined, conflicts)
