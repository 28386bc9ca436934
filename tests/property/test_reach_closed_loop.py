"""Closed loop: CERTAIN edges at soundness="nonlinear" steer the TRUE nonlinear paper system
out through the intended facet, never another, within T0."""

from __future__ import annotations

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp

from prts_verify.dynamics.system import ControlAffineSystem
from prts_verify.graph import EdgeClass
from prts_verify.numeric import SIM_ATOL, SIM_RTOL
from prts_verify.partition import GridPartition
from prts_verify.reach.decide import classify_edges
from prts_verify.reach.feedback import synthesize_feedback
from prts_verify.reach.timing import time_bound


def _paper():
    x1, x2, u1, u2 = sp.symbols("x1 x2 u1 u2")
    return ControlAffineSystem(
        [x1, x2], [u1, u2],
        [-0.5 * sp.sin(0.1 * x1 - 0.2 * x2) - 4.5, -0.2 * sp.sin(0.3 * x1 - 0.1 * x2) - 4.5],
        [[1 + 0.02 * x1, 0.02 * x2], [-0.02 * x1, 1 - 0.02 * x2]],
    )


def test_nonlinear_certain_edges_exit_through_intended_facet_within_T0():
    system = _paper()
    G = GridPartition([-10, -10], [10, 10], [20, 20])
    rng = np.random.default_rng(0)
    cells = [G.cells[i] for i in rng.choice(len(G.cells), 12, replace=False)]
    models = {c: system.linearize(G.center_float(c)) for c in cells}
    verdicts = classify_edges(G, models, ([-5, -5], [5, 5]), soundness="nonlinear", L_df=0.03, L_g=0.03)
    certain = [v for v in verdicts.values() if v.edge_class is EdgeClass.CERTAIN]
    assert len(certain) >= 5
    for v in certain[:8]:
        P = G.cell(v.source)
        Af, bf = P.A_float, P.b_float
        law = synthesize_feedback(v.certificate)
        T0 = time_bound(v)
        lo, hi = P.vertices_float.min(axis=0), P.vertices_float.max(axis=0)
        for x0 in rng.uniform(lo, hi, (3, 2)):
            def rhs(_t, x, law=law):
                return system.velocity(x, law(x))

            events = []
            for i in range(len(bf)):
                def ev(_t, x, i=i, Af=Af, bf=bf):
                    return Af[i] @ x - bf[i] - 1e-9  # leaves facet i's half-space
                ev.terminal = True
                ev.direction = 1
                events.append(ev)
            sol = solve_ivp(rhs, (0.0, T0 * 1.01 + 1e-6), x0, events=events, rtol=SIM_RTOL, atol=SIM_ATOL)
            hit = [i for i, te in enumerate(sol.t_events) if len(te)]
            assert hit == [v.facet], (v, x0, hit)
            assert sol.t_events[v.facet][0] <= T0
