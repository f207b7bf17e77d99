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

from brdfdb.defaults import MAX_THETA_DEG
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
        record = {**f.record.to_json(), "id": f.id}
        post = posterior_for(mat.name, mat.measurement, record, {"chain": f.chain}, REPORT_DRAWS)
        p = plan(post, hemisphere_grid(MAX_THETA_DEG, GRID_PHI_STEP, 0.0, GRID_THETA_STEP), REPORT_BUDGET)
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
    # isotropic data is symmetric in phi_o - phi_i -> -(phi_o - phi_i): draw both halves, so that
    # the plane of incidence is a diameter and no planned pair sits on the frame
    ang = np.concatenate([uniq[:, 1], 360.0 - uniq[:, 1]])
    rad = np.concatenate([uniq[:, 0], uniq[:, 0]])
    val = np.concatenate([sd, sd])
    fig = plt.figure(figsize=(6.4, 5.6))
    ax = fig.add_subplot(1, 1, 1, projection="polar")
    pos = val > 0
    norm = LogNorm(vmin=max(val[pos].min(), val.max() * 1e-4), vmax=val.max()) if pos.any() else None
    sc = ax.scatter(np.radians(ang), rad, c=np.where(pos, val, np.nan), s=28, marker="s", cmap="viridis",
                    norm=norm, linewidths=0)
    fig.colorbar(sc, ax=ax, pad=0.1, shrink=0.8, label="predicted sd of f (sr⁻¹), largest over θi")
    chosen = np.degrees(p.chosen.angles)
    if chosen.size:
        cd = np.mod(chosen[:, 3] - chosen[:, 1], 360.0)
        pts = ax.scatter(np.radians(cd), chosen[:, 2], c=chosen[:, 0], cmap="plasma", vmin=0, vmax=90, s=60,
                         marker="o", edgecolors="black", linewidths=0.8, zorder=3)
        # pairs differing only in theta_i share a viewing direction: one label lists them all
        spots: dict[tuple[float, float], list[str]] = {}
        for k, (a, r) in enumerate(zip(cd, chosen[:, 2], strict=True)):
            spots.setdefault((round(float(a), 6), round(float(r), 6)), []).append(str(k + 1))
        for (a, r), ks in spots.items():
            ax.annotate(",".join(ks), (np.radians(a), r), textcoords="offset points", xytext=(0, 7),
                        ha="center", color="black", fontsize=7, weight="bold", zorder=4)
        fig.colorbar(pts, ax=ax, pad=0.08, shrink=0.5, location="bottom", label="θi of a planned pair (°)")
    ax.set_rlim(0, 90)
    ax.set_rticks([30, 60, 90])
    ax.set_title("planned pairs, numbered in the order chosen\nradius θo, angle φo − φi (mirrored)",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, format="png")
    plt.close(fig)
