"""The page's "what to measure next" section: a plan from the kept fit's posterior, its figure.

The plan is :func:`brdfdb.plan.planner.plan` with ``REPORT_BUDGET`` pairs on a coarser grid
than the command's default (the page is a summary; ``brdfdb plan`` gives the full one). The
figure draws the candidate pairs on the hemisphere of viewing directions (radius theta_o, angle
phi_o - phi_i), coloured by the model's predicted sd of f there (the largest over theta_i), and
the planned pairs on top, numbered in the order chosen and coloured by theta_i; pairs that share a
viewing direction are fanned out about it, and each number sits clear of every marker and label
(with a leader line when it had to move away).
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
from brdfdb.reports.anisotropy import shows_anisotropy
from brdfdb.reports.data import FitView, Material
from brdfdb.safemath import FloatArray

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
    anisotropic = shows_anisotropy(mat)
    figure(p, folder / "plan.png", mirrored=not anisotropic)
    deg = np.degrees(p.chosen.angles)
    rows = [{"k": k + 1, "angles": [f"{v:.0f}" for v in deg[k]],
             "predicted": " ".join(f"{v:.4g}" for v in p.predicted[k]),
             "sd": " ".join(f"{v:.3g}" for v in p.predicted_sd[k])} for k in range(deg.shape[0])]
    shrink = [{"label": lab, "ratio": f"{r:.3f}", "percent": f"{100 * (1 - r):.1f}%"}
              for lab, r in zip(post.labels, p.shrinkage, strict=True)]
    return {"title": f.title, "error": "", "png": f"{rel}plan.png", "rows": rows, "shrink": shrink,
            "channels": ", ".join(post.channels), "budget": REPORT_BUDGET, "n_candidates": p.candidates.n,
            "seconds": f"{p.seconds:.2f}", "command": f"brdfdb plan {mat.name} --model {f.key} --budget 16 "
            "-o next.csv", "anisotropic": anisotropic}


#: Resolution of the figure (the labels of crowded pairs need more than matplotlib's 100).
FIGURE_DPI = 130
#: Label layout of the planned pairs, in the disc's own units (1 = 1 degree of theta_o of radius):
#: markers (radius about 2.7 units) closer than FAN, e.g. pairs sharing a viewing direction
#: (differing in theta_i only), are fanned out FAN apart, and
#: each number goes to the first spot of a ring of offsets (outward first) that clears every
#: marker and every label already placed, with a leader line when beyond LABEL_NEAR.
FAN = 6.0
FAN_ROUNDS = 30
MARKER_R = 3.2
LABEL_PT = 8
LABEL_H = 5.5
LABEL_W_PER_CHAR = 3.4
LABEL_NEAR = 7.5
LABEL_DISTANCES = (7.0, 11.0, 15.0, 20.0, 26.0)
LABEL_DIRECTIONS = 16
#: The disc's rim (theta_o = 90 degrees), and the radius beyond which labels look inward first.
RIM = 90.0
RIM_INWARD = 60.0
#: Markers within this distance of one another count as a crowd its labels move away from.
CROWD = 20.0


def _disc_xy(phi_deg: FloatArray, theta_deg: FloatArray) -> FloatArray:
    a = np.radians(phi_deg)
    return np.column_stack([theta_deg * np.cos(a), theta_deg * np.sin(a)])


def _polar(xy: FloatArray) -> tuple[FloatArray, FloatArray]:
    return np.arctan2(xy[:, 1], xy[:, 0]), np.hypot(xy[:, 0], xy[:, 1])


def _fanned(xy: FloatArray) -> FloatArray:
    """Markers spread so that none overlaps another: those on one spot evenly on a small circle
    about it, then any two closer than FAN pushed apart along their line (a few rounds)."""
    out = xy.copy()
    keys = [tuple(np.round(v, 6)) for v in xy]
    for key in dict.fromkeys(keys):
        same = [i for i, k in enumerate(keys) if k == key]
        if len(same) > 1:
            ring = np.radians(90.0 + 360.0 * np.arange(len(same)) / len(same))
            rad = FAN / (2.0 * np.sin(np.pi / len(same)))  # neighbours FAN apart
            out[same] = xy[same] + rad * np.column_stack([np.cos(ring), np.sin(ring)])
    for _ in range(FAN_ROUNDS):
        d = out[:, None, :] - out[None, :, :]
        dist = np.hypot(d[..., 0], d[..., 1])
        np.fill_diagonal(dist, FAN)  # a marker does not push itself
        push = 0.5 * np.maximum(FAN - dist, 0.0) / np.maximum(dist, 1e-9)
        if not push.any():
            break
        out = out + np.einsum("ij,ijk->ik", push, d)
    return out


def label_spots(xy: FloatArray) -> FloatArray:
    """Where each marker's number goes (K, 2): the first offset, nearest first and away from its
    crowd first (:func:`_away`), whose label box clears every marker and every label placed
    before it, inside the disc if it can (else the farthest)."""
    placed: list[tuple[FloatArray, FloatArray]] = []  # (centre, half size)
    out = np.empty_like(xy)
    for k, at in enumerate(xy):
        half = np.array([0.5 * LABEL_W_PER_CHAR * len(str(k + 1)) + 0.6, 0.5 * LABEL_H])
        base = _away(at, xy)
        turns = base + 2 * np.pi * np.array(_nearest_first(LABEL_DIRECTIONS)) / LABEL_DIRECTIONS
        tries = [at + d * np.array([np.cos(t), np.sin(t)]) for d in LABEL_DISTANCES for t in turns]
        inside = [c for c in tries if np.hypot(*c) + half.max() <= RIM]
        out[k] = next((c for c in inside + tries if _clear(c, half, xy, placed)), tries[-1])
        placed.append((out[k], half))
    return out


def _away(at: FloatArray, xy: FloatArray) -> float:
    """The direction a label first tries: away from the other markers within CROWD of this one,
    else outward from the centre (inward by the rim, where the angle labels are)."""
    d = xy - at
    dist = np.hypot(d[:, 0], d[:, 1])
    near = (dist > 1e-9) & (dist < CROWD)
    if near.any():
        v = -d[near].mean(axis=0)
        if np.hypot(*v) > 1e-9:
            return float(np.arctan2(v[1], v[0]))
    r = float(np.hypot(*at))
    base = float(np.arctan2(at[1], at[0])) if r > 1e-9 else np.pi / 2
    return base + (np.pi if r > RIM_INWARD else 0.0)


def _nearest_first(n: int) -> list[int]:
    """0, 1, -1, 2, -2, ...: steps of a ring of n directions, nearest the first direction first."""
    return [0, *[s * i for i in range(1, n // 2 + 1) for s in (1, -1)][: n - 1]]


def _clear(c: FloatArray, half: FloatArray, markers: FloatArray,
           placed: list[tuple[FloatArray, FloatArray]]) -> bool:
    """The label box at c (half size ``half``) touches no marker and no placed label."""
    near = np.clip(markers, c - half, c + half)  # nearest point of the box to each marker
    if np.any(np.hypot(*(near - markers).T) < MARKER_R):
        return False
    return all(np.any(np.abs(c - oc) >= half + oh) for oc, oh in placed)


def figure(p: Plan, path: Path, mirrored: bool = True) -> None:
    import matplotlib.pyplot as plt

    fig = plan_figure(p, mirrored)
    fig.savefig(path, format="png", dpi=FIGURE_DPI)
    plt.close(fig)


def plan_figure(p: Plan, mirrored: bool = True):
    """The candidates' predicted sd and the planned pairs on the disc of viewing directions;
    ``mirrored`` draws the half phi_o - phi_i in [0, 180] twice, which only isotropic BRDFs allow."""
    import matplotlib.pyplot as plt
    from matplotlib import patheffects
    from matplotlib.colors import LogNorm

    deg = np.degrees(p.candidates.angles)
    dphi = np.mod(deg[:, 3] - deg[:, 1], 360.0)
    keys = np.round(np.column_stack([deg[:, 2], dphi]), 6)
    uniq, inv = np.unique(keys, axis=0, return_inverse=True)
    sd = np.zeros(uniq.shape[0])
    np.maximum.at(sd, inv.ravel(), p.map_sd)
    # isotropic data is symmetric in phi_o - phi_i -> -(phi_o - phi_i): draw both halves, so that
    # the plane of incidence is a diameter and no planned pair sits on the frame
    halves = 2 if mirrored else 1  # an anisotropic BRDF differs on the other side: not drawn
    ang = np.concatenate([uniq[:, 1], 360.0 - uniq[:, 1]][:halves])
    rad = np.concatenate([uniq[:, 0], uniq[:, 0]][:halves])
    val = np.concatenate([sd, sd][:halves])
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
        xy = _fanned(_disc_xy(cd, chosen[:, 2]))
        th, r = _polar(xy)
        pts = ax.scatter(th, r, c=chosen[:, 0], cmap="plasma", vmin=0, vmax=90, s=60, marker="o",
                         edgecolors="black", linewidths=0.8, zorder=3)
        halo = [patheffects.withStroke(linewidth=2.5, foreground="white")]  # readable over the map
        for k, (at, spot) in enumerate(zip(xy, label_spots(xy), strict=True)):
            lt, lr = _polar(spot[None])
            far = np.hypot(*(spot - at)) > LABEL_NEAR
            ax.annotate(str(k + 1), (th[k], r[k]), xytext=(lt[0], lr[0]), textcoords="data", ha="center",
                        va="center", color="black", fontsize=LABEL_PT, weight="bold", zorder=4,
                        annotation_clip=False, path_effects=halo,
                        arrowprops=dict(arrowstyle="-", lw=0.6, color="0.15", shrinkA=0, shrinkB=3.5)
                        if far else None)
        fig.colorbar(pts, ax=ax, pad=0.08, shrink=0.5, location="bottom", label="θi of a planned pair (°)")
    ax.set_rlim(0, 90)
    ax.set_rticks([30, 60, 90])
    angle = "φo − φi (mirrored)" if mirrored else "φo − φi, light at φi = 0 (not mirrored: anisotropic)"
    ax.set_title(f"planned pairs, numbered in the order chosen\nradius θo, angle {angle}", fontsize=9)
    fig.tight_layout()
    return fig
