"""Measurement planning: simulated acquisition, planned against random and regular-grid designs.

Ground truth (a) synthetic materials from known models on the default hemisphere grid (theta
0-80 deg every 5, phi_o 0-180 every 10), measured with sd 0.002 on f cos(theta_i) plus 2% of f
(every refit is told the noise is of that mixed form); (b) the shared Cornell acryl_blue at
550 nm, its own 1,439 measured directions as the reachable set and its measured values as the
truth (they carry the instrument's noise; none added; the refits choose their noise model).
From 8 pairs to 128, each strategy refitted with its posterior (brdfdb/plan/simulate.py): the
fit's l2 error on every candidate, of its reported optimum (the headline) and of its posterior
median, in expectation
against a new measurement (known truths) and in sample; the count each strategy needs to come
within 1.1x of the all-data fit's error (estimated and scored the same way) and stay there; the
mean 95% interval coverage of the true parameters at each count (synthetic); refits whose search
ended above the true parameters' error; the time of each planning step. ``--figure PATH`` also
writes the curves (median over repeats); ``--repeats N`` repeats each material with new start
pairs and noise (docs/planning-curves.png: ``python -m bench.bench_plan --repeats 3 --figure
docs/planning-curves.png``).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from brdfdb.measurement import Channels
from brdfdb.models import get_model
from brdfdb.plan.candidates import hemisphere_grid
from brdfdb.plan.simulate import (
    COUNTS,
    ESTIMATES,
    PRIMARY,
    SCORES,
    STRATEGIES,
    TARGET,
    Simulation,
    measured_truth,
    model_truth,
    simulate,
)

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
        from brdfdb.evaluation.data import select_channels
        from brdfdb.io import read_measurement

        m, _ = select_channels(read_measurement(path), "550")
        out.append((measured_truth(m), "cook_torrance1982:beckmann_schlick"))
    else:
        print(f"bench_plan: {path} not present; the real-data case is skipped")
    return out


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    figure = Path(argv[argv.index("--figure") + 1]) if "--figure" in argv else None
    repeats = int(argv[argv.index("--repeats") + 1]) if "--repeats" in argv else 1
    rng = np.random.default_rng(20261216)
    results = []
    for truth, model in truths():
        reps = [simulate(truth, model, rng) for _ in range(repeats)]
        results.append((truth, model, reps))
        _print(truth, model, reps)
    for strategy in STRATEGIES:
        times = [t for *_, reps in results for sim in reps for t in sim.run(strategy).plan_s]
        if times:
            print(f"planning step of {strategy} (Jacobians at 24 draws, greedy choice): median "
                  f"{np.median(times):.2f} s, max {max(times):.2f} s over {len(times)} steps (target <= 1 s)")
    if figure is not None:
        _figure(results, figure)
        print(f"wrote {figure}")


def _needed(reps: list[Simulation], strategy: str, key=PRIMARY) -> list[int | None]:
    return [sim.run(strategy).needed(TARGET * sim.reference[key], key) for sim in reps]


def _shown(v: float | None) -> str:
    return f">{COUNTS[-1]}" if v is None else f"{v:g}"


def _median_needed(values: list[int | None]) -> str:
    """Median over repeats, a repeat that never came within the target counted as above 128."""
    x = sorted(np.inf if v is None else v for v in values)
    m = float(np.median(x))
    return _shown(None if not np.isfinite(m) else m)


def _print(truth, model, reps: list[Simulation]) -> None:
    strategies = [r.strategy for r in reps[0].runs]
    ref = ", ".join(f"{sim.reference[PRIMARY]:.4g}" for sim in reps)
    others = [(e, s) for e in ESTIMATES for s in SCORES if (e, s) != PRIMARY]
    print(f"{truth.name}, fit {model} ({truth.candidates.n:,} candidates; all-data fit's error "
          f"{ref}), directions to within {TARGET:g}x ({PRIMARY[0]}, {PRIMARY[1]} error; "
          f"median over {len(reps)} repeat(s) [each repeat]; then the other estimates and scores):")
    print(f"  {'':14s} {'':5s}  {'':{4 * len(reps) + 6}s}  " + "  ".join(f"{e}/{s}" for e, s in others))
    for s in strategies:
        need = _needed(reps, s)
        alt = "  ".join(f"{_median_needed(_needed(reps, s, k)):>{len('/'.join(k))}s}" for k in others)
        print(f"  {s:14s} {_median_needed(need):>5s}  [{', '.join(_shown(v) for v in need)}]  {alt}")
    for s in strategies:
        shown = " ".join(f"{v:.3g}" for v in np.median([sim.ratio(s) for sim in reps], axis=0))
        print(f"  {s:14s} median error / all-data fit's at {list(COUNTS)}: {shown}")
        cov = [sim.run(s).coverage for sim in reps]
        if any(c is not None for row in cov for c in row):
            mean = [np.mean([row[k] for row in cov if row[k] is not None]) for k in range(len(COUNTS))]
            print(f"  {'':14s} 95% interval coverage of the true parameters (mean): "
                  + " ".join(f"{c:.2f}" for c in mean))
        missed = np.sum([sim.run(s).search_missed for sim in reps], axis=0)
        if missed.any():
            print(f"  {'':14s} refits whose search ended above the known parameters' error: "
                  + " ".join(str(int(k)) for k in missed))


#: The figure's rows: each refit's reported optimum, then its posterior median (expected error;
#: a measured truth's in-sample error).
FIGURE_ROWS = (("optimum", "expected"), ("median", "expected"))


def _figure(results, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(FIGURE_ROWS), len(results), figsize=(3.6 * len(results), 6.4),
                             squeeze=False, sharex=True)
    styles = {"planned": ("C0", "o"), "planned-render": ("C3", "D"), "planned-error": ("C4", "v"),
              "random": ("C1", "s"), "grid": ("C2", "^")}
    for row, key in zip(axes, FIGURE_ROWS, strict=True):
        for ax, (truth, _model, reps) in zip(row, results, strict=True):
            for s, (colour, marker) in styles.items():
                curves = [sim.ratio(s, key) for sim in reps]
                ax.plot(COUNTS, np.median(curves, axis=0), marker=marker, color=colour, label=s, ms=4)
            ax.axhline(TARGET, color="0.4", ls="--", lw=1, label=f"{TARGET:g}x all-data fit")
            ax.set_xscale("log", base=2)
            ax.set_yscale("log")
            ax.set_xticks(list(COUNTS)[::2], [str(c) for c in COUNTS[::2]])
            score = "expected" if truth.noise_var is not None else "in-sample (measured truth)"
            ax.set_title(f"{truth.name}: {key[0]}, {score}", fontsize=8)
        row[0].set_ylabel(f"l2 error of the {key[0]} /\nthe all-data fit's (median of repeats)", fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("directions measured")
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
