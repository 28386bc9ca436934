"""Per-edge JSON records and the exact, self-contained export of certificates.

A record says, for one candidate edge (and, for Propositions 1-2, one reference), its class,
the reason, the margin of the deciding LP and the kind of its certificate. The export writes
every certificate with *all* the data its check needs -- the source cell as an H-representation
with its vertices, the exit facet, rigorous upper bounds of the normal norms, the model
``(A, B, c)``, ``P_u``, ``eps_B``, ``delta`` (as stored in the edge problem: for true
linearizations it already includes the model-enclosure radius), ``rho`` and the witness --
with every number an exact rational written as a string (``"-3/8"``). The values are the exact
rationals of the floats the solver saw (``Fraction(float)`` is lossless), so the exported
certificate is the very one :meth:`Certificate.verify` checks.

:mod:`prts_verify.reach.recheck` re-verifies such a file with the standard library alone.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from fractions import Fraction
from typing import Any

import numpy as np

from prts_verify.cells import cell_to_json
from prts_verify.reach.certificates import Certificate, CertificateKind
from prts_verify.verdict import EdgeClass, EdgeVerdict

__all__ = ["CERTIFICATE_SCHEMA", "certificate_kind", "certificate_record", "edge_records"]

CERTIFICATE_SCHEMA = "prts-verify-certificate/1"

_KIND_OF_CLASS = {EdgeClass.CERTAIN: CertificateKind.VERTEX_CONTROLS.value, EdgeClass.ABSENT: CertificateKind.FARKAS.value,
                  EdgeClass.UNCERTAIN: None}


def certificate_kind(v: EdgeVerdict) -> str | None:
    """The kind of ``v``'s certificate, read from its class (CERTAIN: vertex controls, ABSENT:
    Farkas multipliers, UNCERTAIN: none) so that thousands of records do not build them; a
    CERTAIN verdict of the SOCP form of Prop. 1 says so in its reason."""
    if v.edge_class is EdgeClass.CERTAIN and "(SOCP)" in v.reason:
        return CertificateKind.SOCP.value
    return _KIND_OF_CLASS[v.edge_class]


def edge_records(verdicts: Mapping[tuple, EdgeVerdict], *, truth: Mapping | None = None) -> list[dict[str, Any]]:
    """One JSON object per verdict: ``source``, ``target``, ``facet``, ``class``, ``reason``,
    ``margin`` (``null`` when infinite or undefined), ``reference``, ``certificate`` (its kind or
    ``null``), and ``truth`` (the ground-truth class) when ``truth`` is given.

    Parameters
    ----------
    verdicts : mapping (source, target) -> EdgeVerdict
        The verdicts.
    """
    out = []
    for v in verdicts.values():
        d = v.to_json()
        d["certificate"] = certificate_kind(v)
        if truth is not None:
            t = truth.get((v.source, v.target))
            d["truth"] = None if t is None else t.value
        out.append(d)
    return out


def _q(x: object) -> str:
    return str(x if isinstance(x, Fraction) else Fraction(float(x)))


def _qvec(xs: Iterable[object]) -> list[str]:
    return [_q(x) for x in xs]


def certificate_record(v: EdgeVerdict, *, problem_name: str = "") -> dict[str, Any] | None:
    """The exact, self-contained record of ``v``'s certificate (``None`` for UNCERTAIN).

    Parameters
    ----------
    v : EdgeVerdict
        The verdict.
    problem_name : str
        Recorded in the record (which problem it belongs to).
    """
    cert: Certificate | None = v.certificate
    if cert is None:
        return None
    ep = cert.problem
    cell = ep.cell
    A, B, c = ep.model.A, ep.model.B, ep.model.c
    rec: dict[str, Any] = {
        "schema": CERTIFICATE_SCHEMA,
        "problem": problem_name,
        "source": cell_to_json(v.source),
        "target": cell_to_json(v.target),
        "reference": cell_to_json(v.reference),
        "class": v.edge_class.value,
        "kind": cert.kind.value,
        "reason": v.reason,
        "cell": {
            "A": [_qvec(r) for r in cell.normals],
            "b": _qvec(cell.polytope.b),
            "vertices": [_qvec(r) for r in cell.vertices],
        },
        "exit_facet": int(ep.exit_facet),
        "norm_upper": _qvec(cell.norm_ub.tolist()),
        "model": {"A": [_qvec(r) for r in np.asarray(A).tolist()], "B": [_qvec(r) for r in np.asarray(B).tolist()],
                  "c": _qvec(np.asarray(c).tolist())},
        "P_u": {"A": [_qvec(r) for r in ep.P_u.polytope.A], "b": _qvec(ep.P_u.polytope.b)},
        "eps_B": _q(ep.eps_B),
        "delta": _qvec(np.asarray(ep.delta).tolist()),
        "rho": _q(ep.rho),
    }
    if cert.kind in (CertificateKind.VERTEX_CONTROLS, CertificateKind.SOCP):
        rec["controls"] = [_qvec(r) for r in np.asarray(cert.controls).tolist()]
    else:
        j = int(cert.vertex)
        rec["vertex"] = j
        rec["nonstrict_facets"] = list(ep.nonstrict_facets(j))
        rec["pieces"] = [{"sigma": None if sigma is None else [int(s) for s in sigma],
                          "y": _qvec(np.asarray(y, dtype=float).reshape(-1).tolist())}
                         for sigma, y in cert.pieces]
    for key in ("eps_B", "rho"):
        if not math.isfinite(float(Fraction(rec[key]))):
            raise ValueError(f"{key} is not finite")  # cannot happen: EdgeProblem validates it
    return rec
