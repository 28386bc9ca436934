"""The figure of a mission sweep (:func:`prts_verify.campaigns.sweep.run_sweep`).

Left: success rate per (planner, bounds, soundness) setting. Right: cells explored per mission against
the ground-truth path length of its pair (filled: reached, hollow: not reached).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg", force=False)

import matplotlib.pyplot as plt
import numpy as np

__all__ = ["plot_sweep"]


def _as_json(result: Any) -> dict[str, Any]:
    if isinstance(result, dict):
        return result
    if isinstance(result, (str, Path)):
        import json

        return json.loads(Path(result).read_text(encoding="utf-8"))
    return result.to_json()


def plot_sweep(result: Any, path: str | Path | None = None):
    """Draw a sweep: a :class:`SweepResult`, its ``to_json()`` dict, or a ``sweep.json`` path.

    Parameters
    ----------
    result : SweepResult, dict or path
    path : path, optional
        Saved there (format from the suffix) when given.

    Returns
    -------
    matplotlib.figure.Figure
    """
    d = _as_json(result)
    summary = d["summary"]
    rows = d["rows"]
    labels = [f"{s.get('planner', 'paper')}\n{s['bounds']}\n{s['soundness']}" for s in summary]
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    x = np.arange(len(summary))
    ax0.bar(x, [100 * s["success_rate"] for s in summary], color="#1f5fd6")
    for xi, s in zip(x, summary):
        ax0.text(xi, 100 * s["success_rate"] + 1, f"{s['success_rate']:.0%}\n({s['runs']} runs)", ha="center",
                 va="bottom", fontsize=8)
    ax0.set_xticks(x, labels)
    ax0.set_ylim(0, 115)
    ax0.set_ylabel("missions reaching the target cell (%)")
    ax0.set_title(f"{d.get('problem', '')}: success rate")
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, s in enumerate(summary):
        sel = [r for r in rows if r["bounds"] == s["bounds"] and r["soundness"] == s["soundness"]
               and r.get("planner", "paper") == s.get("planner", "paper")]
        hops = np.array([r["hops"] for r in sel], dtype=float) + (k - (len(summary) - 1) / 2) * 0.15
        expl = np.array([r["cells_explored"] for r in sel], dtype=float)
        ok = np.array([r["success"] for r in sel], dtype=bool)
        c = colors[k % len(colors)]
        ax1.scatter(hops[ok], expl[ok], color=c, label=labels[k].replace("\n", " "), s=22)
        ax1.scatter(hops[~ok], expl[~ok], facecolors="none", edgecolors=c, s=22)
    ax1.set_xlabel("ground-truth path length of the pair (cells)")
    ax1.set_ylabel("cells explored (identified)")
    ax1.set_title("exploration per mission (hollow: not reached)")
    ax1.legend(fontsize=8)
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig
