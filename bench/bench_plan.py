"""Measurement planning: simulated acquisition, planned against random and regular-grid designs.

Ground truth (a) synthetic materials from known models on the default hemisphere grid (theta
0-80 deg every 5, phi_o 0-180 every 10), measured with sd 0.002 on f cos(theta_i) plus 2% of f;
(b) the shared Cornell acryl_blue at 550 nm, its own 1,439 measured directions as the reachable
set and its measured values as the truth (they carry the instrument's noise; none added).
From 8 pairs to 128: the fit's l2 error on all the data at each count, the count each strategy
needs to come within 1.1x of the error of the fit to all data, 95% interval coverage of the
true parameters (synthetic), and the time of each planning step. ``--figure PATH`` also writes
the curves (docs/planning-curves.png is made so).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from brdfdb.measurement import Channels
from brdfdb.models import get_model
from brdfdb.plan.candidates import hemisphere_grid
from brdfdb.plan.simulate import COUNTS, TARGET, measured_truth, model_truth, simulate

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data"
BAND = Channels.spectral([550.0])

#: (name, truth model, its parameters, fitted model); one band, so that P stays small.
SYNTHETIC = (
    ("plastic (Blinn-Phong)", "blinn1977:classic", {"kd": [0.3], "ks": [0.4], "n": 60.0},
     "blinn1977:classic"),
    ("paint (Cook-Torrance)", "cook_torrance1982:beckmann_schlick",
     {"kd": [0.2], "ks": [0.6], "m": 0.2, "F0": [0.05]}, "cook_torrance1982:beckmann_schlick"),
    ("satin metal (GGX)", "walter2007:ggx_schlick", {"kd": [0.02], "ks": [0.9], "m": 0.15, "F0": [0.6]},
     "walter2007:ggx_schlick"),
)


def truths() -> list:
    grid = hemisphere_grid()
    out = [(model_truth(name, get_model(t), p, grid, 0.002, 0.02, BAND), fit_key)
           for name, t, p, fit_key in SYNTHETIC]
    path = SHARED / "cornell_astm" / "acryl_blue.astm"
    if path.is_file():
        from brdfdb.fit.data import select_channels
        from brdfdb.io import read_measurement

        m, _ = select_channels(read_measurement(path), "550")
        out.append((measured_truth(m), "cook_torrance1982:beckmann_schlick"))
    else:
        print(f"bench_plan: {path} not present; the real-data case is skipped")
    return out


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    figure = Path(argv[argv.index("--figure") + 1]) if "--figure" in argv else None
    rng = np.random.default_rng(20261216)
    results = []
    for truth, model in truths():
        e_all, runs = simulate(truth, model, rng)
        results.append((truth, model, e_all, runs))
        _print(truth, model, e_all, runs)
    times = [t for *_, runs in results for r in runs for t in r.plan_s]
    if times:
        print(f"planning step (Jacobians at 24 draws, greedy choice): median {np.median(times):.2f} s, "
              f"max {max(times):.2f} s over {len(times)} steps (target <= 1 s)")
    if figure is not None:
        _figure(results, figure)
        print(f"wrote {figure}")


def _print(truth, model, e_all: float, runs) -> None:
    need = {r.strategy: r.needed(TARGET * e_all) for r in runs}
    shown = {k: (str(v) if v is not None else f">{COUNTS[-1]}") for k, v in need.items()}
    print(f"{truth.name}, fit {model} ({truth.candidates.n:,} candidates; all-data error {e_all:.4g}): "
          f"directions to within {TARGET:g}x: planned {shown['planned']}, planned (render objective) "
          f"{shown['planned-render']}, random {shown['random']}, grid {shown['grid']}")
    for r in runs:
        errs = " ".join(f"{e / e_all:.3g}" for e in r.errors)
        cov = " ".join("-" if c is None else f"{c:.2f}" for c in r.coverage)
        print(f"  {r.strategy:14s} error / all-data error at {list(r.counts)}: {errs}")
        if any(c is not None for c in r.coverage):
            print(f"  {'':14s} 95% coverage of the true parameters: {cov}")


def _figure(results, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(results), figsize=(3.6 * len(results), 3.4), squeeze=False)
    styles = {"planned": ("C0", "o"), "planned-render": ("C3", "D"), "random": ("C1", "s"),
              "grid": ("C2", "^")}
    for ax, (truth, _model, e_all, runs) in zip(axes[0], results, strict=True):
        for r in runs:
            colour, marker = styles[r.strategy]
            ax.plot(r.counts, np.array(r.errors) / e_all, marker=marker, color=colour, label=r.strategy, ms=4)
        ax.axhline(TARGET, color="0.4", ls="--", lw=1, label=f"{TARGET:g}x all-data fit")
        ax.set_xscale("log", base=2)
        ax.set_yscale("log")
        ax.set_xticks(list(COUNTS)[::2], [str(c) for c in COUNTS[::2]])
        ax.set_xlabel("directions measured")
        ax.set_title(truth.name, fontsize=9)
    axes[0][0].set_ylabel("l2 error on all data / all-data fit's")
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
