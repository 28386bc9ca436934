"""Reachability core: vertex conditions (1a)-(2b), Propositions 1-2, certificates, feedback, T0.

Imports stay light here: cvxpy/clarabel are imported only when their backend is created.
"""

from prts_verify.reach.certificates import Certificate, CertificateKind
from prts_verify.reach.conditions import CellGeometry, ControlSet, EdgeProblem, Side, Soundness, edge_problem
from prts_verify.reach.decide import GroundTruth, classify_edge, classify_edges, ground_truth
from prts_verify.reach.engine import decide
from prts_verify.reach.feedback import (
    AffineFeedback,
    ApproachLaw,
    FeedbackLaw,
    approach_law,
    synthesize_affine_feedback,
    synthesize_feedback,
)
from prts_verify.reach.lp import LPStatus
from prts_verify.reach.outcome import Decision
from prts_verify.reach.predict import (
    PredictionReport,
    combine_verdicts,
    predict_all,
    predict_edge,
    predict_edges,
)
from prts_verify.reach.socp import SocpCertificate, predict_edge_socp
from prts_verify.reach.timing import time_bound
from prts_verify.verdict import EdgeVerdict

__all__ = [
    "AffineFeedback",
    "CellGeometry",
    "Certificate",
    "CertificateKind",
    "ControlSet",
    "Decision",
    "EdgeProblem",
    "EdgeVerdict",
    "ApproachLaw",
    "FeedbackLaw",
    "approach_law",
    "GroundTruth",
    "LPStatus",
    "PredictionReport",
    "SocpCertificate",
    "Side",
    "Soundness",
    "classify_edge",
    "classify_edges",
    "combine_verdicts",
    "decide",
    "edge_problem",
    "ground_truth",
    "predict_all",
    "predict_edge",
    "predict_edge_socp",
    "predict_edges",
    "synthesize_affine_feedback",
    "synthesize_feedback",
    "time_bound",
]
