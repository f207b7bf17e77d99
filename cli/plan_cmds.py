"""``brdfdb plan``: which direction pairs to measure next, from a stored fit's posterior."""

from __future__ import annotations

from pathlib import Path

import click
import numpy as np
from rich.table import Table

from brdfdb.cli.common import console, existing_store_path, print_table, safe_text, store_option
from brdfdb.defaults import MAX_THETA_DEG
from brdfdb.errors import BrdfdbError
from brdfdb.plan.candidates import (
    DEFAULT_MIN_SEPARATION_DEG,
    DEFAULT_PHI_STEP_DEG,
    DEFAULT_THETA_STEP_DEG,
)
from brdfdb.plan.design import OBJECTIVES

#: Rows and columns of the printed uncertainty map (degrees).
MAP_STEP_DEG = 10.0
#: Candidates listed under the map: the most informative single measurements.
MAP_TOP = 10


def register(group: click.Group) -> None:
    group.add_command(plan_cmd)


@click.command("plan")
@click.argument("name")
@click.option("--model", default=None, help="The fit to plan from (alias or registry key) [default: the "
              "selected fit, else the lowest error among fits with a posterior]")
@click.option("--budget", type=int, required=True,
              help="Direction pairs to choose; 0 prints the current predicted uncertainty map.")
@click.option("-o", "--output", type=click.Path(path_type=Path), default=None,
              help="Goniometer CSV of the chosen pairs (budget 0: of every candidate), with predicted "
              "values and sd, for the lab to fill and `brdfdb ingest FILE --into NAME`.")
@click.option("--objective", type=click.Choice(OBJECTIVES), default="params",
              help="params: reduce the parameters' posterior (Bayesian D-optimal); render: reduce the "
              "predicted variance of f over the hemisphere, cosine-weighted; error: reduce the fit's "
              "expected metric error over the candidates.")
@click.option("--reachable", type=click.Path(path_type=Path), default=None,
              help="CSV of the direction pairs the instrument can reach (theta_i, phi_i, theta_o, phi_o).")
@click.option("--theta-max", type=float, default=None,
              help=f"Largest theta_i and theta_o, degrees [default: {MAX_THETA_DEG:g} for the grid; "
              "a --reachable set is kept whole unless given]")
@click.option("--phi-step", type=float, default=DEFAULT_PHI_STEP_DEG,
              help="Azimuth step of the grid, degrees.")
@click.option("--theta-step", type=float, default=DEFAULT_THETA_STEP_DEG,
              help="Polar step of the grid, degrees.")
@click.option("--min-separation", type=float, default=DEFAULT_MIN_SEPARATION_DEG,
              help="Smallest angle between wi and wo the instrument allows (a detector shadowing the "
              "source), degrees.")
@store_option
def plan_cmd(name: str, model: str | None, budget: int, output: Path | None, objective: str,
             reachable: Path | None, theta_max: float | None, phi_step: float, theta_step: float,
             min_separation: float, store_path: str | None) -> None:
    """Choose the next direction pairs to measure from a fit's posterior (greedy expected
    information); budget 0 prints where the model is least constrained."""
    from brdfdb.jobs.plan import load_posterior
    from brdfdb.plan.plan_csv import write_plan
    from brdfdb.plan.planner import plan

    if budget < 0:
        raise BrdfdbError(f"--budget {budget}: expected 0 (the uncertainty map) or a number of direction "
                          "pairs")
    candidates = _candidates(reachable, theta_max, phi_step, theta_step, min_separation)
    m, post = load_posterior(existing_store_path(store_path), name, model)
    result = plan(post, candidates, budget, objective)
    console.print(f"{safe_text(name)}: planning from fit {post.fit_id} ({post.model.key}, "
                  f"{post.draws.shape[0]} posterior draws), {candidates.n:,} candidate pairs "
                  f"({safe_text(candidates.source)}), objective {objective}")
    if budget == 0:
        _print_map(result)
    else:
        _print_plan(result)
    if output is not None:
        from brdfdb.safeio import write_file

        rows = None if budget else np.arange(candidates.n)
        write_file(output, write_plan(result, m, name, rows))
        n = len(result.rows) if budget else candidates.n
        console.print(f"wrote {safe_text(output)} ({n:,} rows); fill the value columns and run brdfdb ingest "
                      f"{safe_text(output)} --into {safe_text(name)}")
    console.print(f"planning took {result.seconds:.2f} s")


def _candidates(reachable: Path | None, theta_max: float | None, phi_step: float, theta_step: float,
                min_separation: float):
    from brdfdb import io as bio
    from brdfdb.plan import candidates as cand

    if reachable is None:
        return cand.hemisphere_grid(MAX_THETA_DEG if theta_max is None else theta_max, phi_step,
                                    min_separation, theta_step)
    data, _ = bio.read_file(reachable, "csv")
    c = cand.read_reachable(reachable, data)
    if theta_max is not None:
        c = cand.limit_theta(c, theta_max)
    c = cand.limit_separation(c, min_separation)
    if c.n == 0:
        raise BrdfdbError(f"{reachable}: no direction pair is left after --theta-max and --min-separation")
    return c


def _print_plan(result) -> None:
    chans = result.post.channels
    table = Table(title=f"next {len(result.rows)} direction pairs (in the order chosen)")
    for col in ("#", "θi", "φi", "θo", "φo", "predicted f", "sd", "noise sd", "gain"):
        table.add_column(col, justify="right")
    deg = np.degrees(result.chosen.angles)
    for k in range(deg.shape[0]):
        table.add_row(str(k + 1), *(f"{v:.1f}" for v in deg[k]), _vals(result.predicted[k]),
                      _vals(result.predicted_sd[k]), _vals(result.noise_sd[k]), f"{result.gains[k]:.3g}")
    table.caption = f"values per channel ({', '.join(chans)}), sr^-1; gain: the criterion when chosen"
    print_table(table)
    shrink = Table(title="predicted 68% interval of each parameter, after / before")
    for col in ("parameter", "ratio", "shrinkage"):
        shrink.add_column(col, justify="left" if col == "parameter" else "right")
    for label, r in zip(result.post.labels, result.shrinkage, strict=True):
        shrink.add_row(safe_text(label), f"{r:.3f}", f"{100 * (1 - r):.1f}%")
    print_table(shrink)


def _print_map(result) -> None:
    """Predicted sd of f (channel mean) over theta_i x theta_o, the largest over phi, then the
    candidates where one measurement would tell most."""
    deg = np.degrees(result.candidates.angles)
    bins = np.arange(0.0, 90.0, MAP_STEP_DEG)
    ti = np.digitize(deg[:, 0], bins) - 1
    to = np.digitize(deg[:, 2], bins) - 1
    table = Table(title="predicted sd of f (sr^-1), largest over azimuth: rows θi, columns θo "
                  "(10° bins, lower edge)")
    table.add_column("θi \\ θo", justify="right")
    used_o = sorted(set(to.tolist()))
    for j in used_o:
        table.add_column(f"{bins[j]:g}", justify="right")
    for i in sorted(set(ti.tolist())):
        cells = []
        for j in used_o:
            sel = (ti == i) & (to == j)
            cells.append(f"{result.map_sd[sel].max():.2g}" if sel.any() else "")
        table.add_row(f"{bins[i]:g}", *cells)
    print_table(table)
    top = np.argsort(-result.map_gain)[:MAP_TOP]
    best = Table(title=f"the {len(top)} pairs where one measurement tells most")
    for col in ("θi", "φi", "θo", "φo", "predicted f", "sd", "information (nats)"):
        best.add_column(col, justify="right")
    for k in top:
        best.add_row(*(f"{v:.1f}" for v in deg[k]), f"{result.map_mean[k]:.4g}", f"{result.map_sd[k]:.3g}",
                     f"{result.map_gain[k]:.3g}")
    print_table(best)


def _vals(v: np.ndarray) -> str:
    return " ".join(f"{x:.4g}" for x in v)
