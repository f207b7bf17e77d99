"""Before/after in one run: the four-model MERL-grid fit, the store read-back, model evaluation
and RGL resampling, timed on this tree and on a baseline commit, in interleaved pairs of fresh
processes.

``BRDFDB_BENCH_TASKS`` picks some of the tasks (``fit,store,models,rgl``). The baseline is
``BRDFDB_BENCH_BASELINE`` (a commit, branch or tag; default ``HEAD~1``), checked
out into a temporary git worktree and imported from there (``PYTHONPATH``), so both sides run
with the same interpreter and packages. The pairs alternate which side goes first, and each
figure is the median over pairs of a side's best of three repeats: a shared machine's load
drifts, and interleaving spreads the drift over both sides. The ratio after/before is printed
with the spread of the pairs, which is the noise a difference must exceed to count.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PAIRS = int(os.environ.get("BRDFDB_BENCH_PAIRS", "3"))

#: Run inside each tree (its folder the working directory): only APIs both sides have (the
#: prepared-data module moved once).
WORKER = r"""
import json, sys, time
from pathlib import Path
import numpy as np
task = sys.argv[1]
if task == "fit":
    from brdfdb.io import read_measurement
    from brdfdb.fit import FitOptions, fit
    # by the tree's own files: an editable install maps its own packages for any tree
    if Path("brdfdb/evaluation/data.py").exists():
        from brdfdb.evaluation.data import prepare_data
    else:
        from brdfdb.fit.data import prepare_data
    models = ("lambert1760:default", "phong1975:classic", "blinn1977:classic",
              "cook_torrance1982:beckmann_schlick")
    m = read_measurement(Path(sys.argv[2]), grid="merl")
    data = prepare_data(m)
    for k in models:  # imports and first-call costs are not fit time
        fit(data, k, FitOptions(uncertainty=False))
    times = []
    for _ in range(3):
        data = prepare_data(m)
        times.append(sum(fit(data, k, FitOptions(uncertainty=False)).wall_time_s for k in models))
    print(json.dumps(min(times)))
elif task == "models":
    from brdfdb.grids import merl_directions
    from brdfdb.models import get_model
    wi, wo = merl_directions()
    total = 0.0
    for key in ("lambert1760:default", "phong1975:classic", "blinn1977:classic",
                "cook_torrance1982:beckmann_schlick", "walter2007:ggx_conductor"):
        model = get_model(key)
        params = {p.name: np.full(3, p.default) if p.per_channel else p.default for p in model.params}
        best = np.inf
        for _ in range(3):
            t = time.perf_counter()
            model.eval(params, wi, wo)
            best = min(best, time.perf_counter() - t)
        total += best
    print(json.dumps(total))
elif task == "rgl":
    from brdfdb.io import read_measurement
    best = np.inf
    for _ in range(2):
        t = time.perf_counter()
        read_measurement(Path(sys.argv[2]), grid="merl")
        best = min(best, time.perf_counter() - t)
    print(json.dumps(best))
else:
    from bench.bench_store import merl_sized_measurement
    from brdfdb.store import Store
    import tempfile
    m = merl_sized_measurement()
    with tempfile.TemporaryDirectory() as tmp, Store(Path(tmp) / "b.sqlite") as store:
        store.ingest(m)
        times = []
        for _ in range(3):
            t = time.perf_counter()
            store.load(m.name)
            times.append(time.perf_counter() - t)
    print(json.dumps(min(times)))
"""

RGL_FILE = Path("/work/shared/data/rgl_epfl/colodur_napoli_4f_rgb.bsdf")
TASKS = {"four-model fit (s)": ("fit", str(RGL_FILE)), "store read-back (s)": ("store",),
         "five models' eval (s)": ("models",), "RGL to MERL grid (s)": ("rgl", str(RGL_FILE))}


def _run(tree: Path, task: tuple[str, ...]) -> float:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    out = subprocess.run([sys.executable, "-c", WORKER, *task], cwd=tree, env=env,
                         capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"bench_compare: {task[0]} failed in {tree}:\n{out.stderr[-2000:]}")
    return float(json.loads(out.stdout.strip().splitlines()[-1]))


def _baseline_tree(ref: str, parent: Path) -> Path:
    tree = parent / "baseline"
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "--quiet", str(tree), ref],
                   check=True)
    return tree


def main() -> None:
    ref = os.environ.get("BRDFDB_BENCH_BASELINE", "HEAD~1")
    chosen = os.environ.get("BRDFDB_BENCH_TASKS")  # e.g. "fit,store": a subset of the tasks
    tasks = {k: v for k, v in TASKS.items() if (len(v) == 1 or RGL_FILE.exists())
             and (not chosen or v[0] in chosen.split(","))}
    with tempfile.TemporaryDirectory() as tmp:
        try:
            base = _baseline_tree(ref, Path(tmp))
        except subprocess.CalledProcessError:
            print(f"bench_compare: cannot check out {ref!r} (not a git clone?); skipped")
            return
        try:
            short = subprocess.run(["git", "-C", str(base), "rev-parse", "--short", "HEAD"],
                                   capture_output=True, text=True).stdout.strip()
            print(f"bench_compare: this tree against {ref} ({short}), {PAIRS} interleaved pairs; "
                  f"load average {os.getloadavg()[0]:.1f}")
            for label, task in tasks.items():
                before, after = [], []
                for i in range(PAIRS):
                    sides = [(base, before), (ROOT, after)]
                    for tree, sink in sides if i % 2 == 0 else sides[::-1]:
                        sink.append(_run(tree, task))
                ratios = [a / b for a, b in zip(after, before, strict=True)]
                print(f"  {label:22s} before {' '.join(f'{t:.3f}' for t in before)} (median "
                      f"{statistics.median(before):.3f}); after {' '.join(f'{t:.3f}' for t in after)} "
                      f"(median {statistics.median(after):.3f}); after/before per pair "
                      f"{min(ratios):.2f}..{max(ratios):.2f}, median {statistics.median(ratios):.2f}")
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(base)], check=False)


if __name__ == "__main__":
    main()
