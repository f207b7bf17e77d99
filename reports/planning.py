"""The page's "what to measure next" section: a plan from the kept fit's posterior, its figure.

The plan is :func:`brdfdb.plan.planner.plan` with ``REPORT_BUDGET`` pairs on a coarser grid
than the command's default (the page is a summary; ``brdfdb plan`` gives the full one). The
figure draws the candidate pairs on the hemisphere of viewing directions (radius theta_o, angle
phi_o - phi_i), coloured by the model's predicted sd of f there (the largest over theta_i), and
the planned pairs on top, numbered in the order chosen and coloured by theta_i.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from brdfdb.errors import BrdfdbError
from brdfdb.plan.candidates import hemisphere_grid
from brdfdb.plan.planner import Plan, plan
from brdfdb.plan.posterior import posterior_for
from brdfdb.reports.data import FitView, Material

#: Pairs planned on the page, and the grid they are chosen from (degrees).
REPORT_BUDGET = 8
GRID_THETA_STEP = 10.0
GRID_PHI_STEP = 20.0
#: Posterior draws behind the page's plan (fewer than the command's: the page is a summary).
REPORT_DRAWS = 16


def _fit_to_plan(mat: Material) -> FitView | None:
    """The kept fit when it has a chain, else the best, else any fit with one."""
    kept, _ = mat.kept
    order = [f for f in (kept, mat.best) if f is not None] + list(mat.fits)
    return next((f for f in order if f.chain is not None and f.model.params), None)


def next_measurements(mat: Material, folder: Path, rel: str) -> dict[str, Any] | None:
    """The section's context (None: no fit with a posterior), its figure written to ``folder``."""
    f = _fit_to_plan(mat)
    if f is None:
        return None
    try:
        post = posterior_for(mat.name, mat.measurement, {**f.record, "id": f.id}, {"chain": f.chain},
                             REPORT_DRAWS)
        p = plan(post, hemisphere_grid(80.0, GRID_PHI_STEP, 0.0, GRID_THETA_STEP), REPORT_BUDGET)
    except BrdfdbError as exc:
        return {"title": f.title, "error": str(exc)}
    figure(p, folder / "plan.png")
    deg = np.degrees(p.chosen.angles)
    rows = [{"k": k + 1, "angles": [f"{v:.0f}" for v in deg[k]],
             "predicted": " ".join(f"{v:.4g}" for v in p.predicted[k]),
             "sd": " ".join(f"{v:.3g}" for v in p.predicted_sd[k])} for k in range(deg.shape[0])]
    shrink = [{"label": lab, "ratio": f"{r:.3f}", "percent": f"{100 * (1 - r):.1f}%"}
              for lab, r in zip(post.labels, p.shrinkage, strict=True)]
    return {"title": f.title, "error": "", "png": f"{rel}plan.png", "rows": rows, "shrink": shrink,
            "channels": ", ".join(post.channels), "budget": REPORT_BUDGET, "n_candidates": p.candidates.n,
            "seconds": f"{p.seconds:.2f}", "command": f"brdfdb plan {mat.name} --model {f.key} --budget 16 "
            "-o next.csv"}


def figure(p: Plan, path: Path) -> None:
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    deg = np.degrees(p.candidates.angles)
    dphi = np.mod(deg[:, 3] - deg[:, 1], 360.0)
    keys = np.round(np.column_stack([deg[:, 2], dphi]), 6)
    uniq, inv = np.unique(keys, axis=0, return_inverse=True)
    sd = np.zeros(uniq.shape[0])
    np.maximum.at(sd, inv.ravel(), p.map_sd)
    fig = plt.figure(figsize=(6.4, 4.2))
    ax = fig.add_subplot(1, 1, 1, projection="polar")
    ax.set_thetamin(0)
    ax.set_thetamax(180)
    pos = sd > 0
    norm = LogNorm(vmin=max(sd[pos].min(), sd.max() * 1e-4), vmax=sd.max()) if pos.any() else None
    sc = ax.scatter(np.radians(uniq[:, 1]), uniq[:, 0], c=np.where(pos, sd, np.nan), s=90, marker="s",
                    cmap="viridis", norm=norm, alpha=0.85, linewidths=0)
    fig.colorbar(sc, ax=ax, pad=0.1, shrink=0.8, label="predicted sd of f (sr⁻¹), largest over θi")
    chosen = np.degrees(p.chosen.angles)
    if chosen.size:
        cd = np.mod(chosen[:, 3] - chosen[:, 1], 360.0)
        ax.scatter(np.radians(cd), chosen[:, 2], c=chosen[:, 0], cmap="plasma", vmin=0, vmax=90, s=70,
                   edgecolors="white", linewidths=1.2, zorder=3)
        for k, (a, r) in enumerate(zip(cd, chosen[:, 2], strict=True)):
            ax.annotate(str(k + 1), (np.radians(a), r), textcoords="offset points", xytext=(6, 5),
                        color="white", fontsize=8, weight="bold", zorder=4)
    ax.set_rlim(0, 90)
    ax.set_rticks([30, 60, 90])
    ax.set_title("planned pairs (numbered, colour θi) over the predicted uncertainty\n"
                 "radius θo, angle φo − φi", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, format="png")
    plt.close(fig)
