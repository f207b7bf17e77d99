"""Commands on the reflectance models: models, eval, check-stability."""

from __future__ import annotations

import math

import click
import numpy as np
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from brdfdb.cli.common import (
    console,
    existing_store_path,
    json_option,
    print_json,
    print_table,
    store_option,
    text_callback,
)
from brdfdb.errors import BrdfdbError
from brdfdb.geometry import spherical_to_vector
from brdfdb.models import all_models
from brdfdb.models.base import Model, Param
from brdfdb.stability import REL_TOL, STAGES, StabilityReport, check_models, failures, validate_params
from brdfdb.tabulated.empirical import Empirical
from brdfdb.tabulated.listing import get_model, listed_models

RGB_LABELS = ("r", "g", "b")


def register(group: click.Group) -> None:
    for command in (models, eval_model, check_stability):
        group.add_command(command)


# --- models -----------------------------------------------------------------------------------


def _param_dict(p: Param) -> dict[str, object]:
    return {"name": p.name, "unit": p.unit, "lower": p.lower, "upper": p.upper, "default": p.default,
            "per_channel": p.per_channel, "log_scale": p.log_scale, "linear": p.linear, "guide": p.guide}


def _facts_dict(m: Model) -> dict[str, object]:
    """The model's facts for JSON: a NaN (no microfacet ks to convert) as null."""
    return {k: None if isinstance(v, float) and math.isnan(v) else v for k, v in m.facts().items()}


def _facts_text(m: Model) -> str:
    """The facts in one line, those a model does not have ("none", NaN) left out."""
    shown = [f"{k} {v:g}" if isinstance(v, float) else f"{k} {v}" for k, v in _facts_dict(m).items()
             if v not in ("none", None) and not isinstance(v, bool)]
    return "; ".join([*shown, "isotropic" if m.isotropic else "anisotropic"])


def _model_dict(m: Model) -> dict[str, object]:
    return {"key": m.key, "name": m.name, "variant": m.variant, "title": m.title, "category": m.category,
            "reference": m.reference, "facts": _facts_dict(m), "params": [_param_dict(p) for p in m.params]}


@click.command()
@json_option
def models(as_json: bool) -> None:
    """List every model variant with its facts and parameters (unit, bounds, default, how it is fitted)."""
    registered = listed_models()
    if as_json:
        print_json([_model_dict(m) for m in registered])
        return
    for m in registered:
        table = Table(title=f"{m.key}: {m.title} ({m.category})", caption=f"{_facts_text(m)}\n{m.reference}",
                      title_justify="left")
        for col in ("param", "unit", "bounds", "default", "channels", "search", "guide"):
            table.add_column(col, overflow="fold")
        if not m.params:
            table.add_row("-", "", "", "", "", "", "no parameters: evaluates a stored measurement "
                          "(brdfdb eval empirical --measurement NAME)")
        for p in m.params:
            search = "linear (solved)" if p.linear else ("log scale" if p.log_scale else "linear scale")
            table.add_row(p.name, p.unit, f"[{p.lower:g}, {p.upper:g}]", f"{p.default:g}",
                          "per channel" if p.per_channel else "shared", search, p.guide)
        print_table(table)


# --- eval -------------------------------------------------------------------------------------


def parse_param(text: str) -> tuple[str, list[float]]:
    """``name=v`` or ``name=v1,v2,v3`` into (name, values)."""
    name, sep, raw = text.partition("=")
    name = name.strip()
    if not sep or not name:
        raise BrdfdbError(f"--param {text!r}: expected name=value or name=v1,v2,v3")
    values = []
    for item in raw.split(","):
        try:
            values.append(float(item))
        except ValueError:
            raise BrdfdbError(f"--param {text!r}: {item.strip()!r} is not a number") from None
    return name, values


def _angle(name: str, degrees: float) -> float:
    if not math.isfinite(degrees):
        raise BrdfdbError(f"{name} must be a finite angle in degrees, got {degrees}")
    return math.radians(degrees)


@click.command("eval")
@click.argument("model_key", metavar="MODEL")
@click.option("--param", "-p", "param_texts", multiple=True, metavar="NAME=V[,V,...]",
              help="Parameter value, one per channel or one for all; repeat for each [default: the model's]")
@click.option("--theta-i", type=float, required=True, help="Light polar angle from the normal, degrees.")
@click.option("--theta-o", type=float, required=True, help="Viewer polar angle from the normal, degrees.")
@click.option("--phi-o", type=float, required=True, help="Viewer azimuth, degrees.")
@click.option("--phi-i", type=float, default=0.0, help="Light azimuth, degrees.")
@click.option("--measurement", callback=text_callback("--measurement"),
              help="Stored measurement to evaluate (the empirical model only).")
@store_option
@json_option
def eval_model(model_key: str, param_texts: tuple[str, ...], theta_i: float, theta_o: float, phi_o: float,
               phi_i: float, measurement: str | None, store_path: str | None, as_json: bool) -> None:
    """Evaluate MODEL (alias, name or name:variant) at one direction pair; prints f in sr^-1 per channel."""
    model = _bind(get_model(model_key), measurement, store_path)
    raw: dict[str, list[float]] = {}
    for text in param_texts:
        name, values = parse_param(text)
        if name in raw:
            raise BrdfdbError(f"--param {name} given twice")
        raw[name] = values
    params = validate_params(model, raw)
    wi = spherical_to_vector(_angle("--theta-i", theta_i), _angle("--phi-i", phi_i))
    wo = spherical_to_vector(_angle("--theta-o", theta_o), _angle("--phi-o", phi_o))
    values = np.atleast_1d(model.eval(params, wi, wo)).tolist()
    labels = _channel_labels(model, len(values))
    if as_json:
        print_json({"model": model.key, "params": {k: v.tolist() for k, v in params.items()},
                    "channels": labels, "theta_i": theta_i, "phi_i": phi_i, "theta_o": theta_o,
                    "phi_o": phi_o, "unit": "sr^-1", "values": values})
        return
    where = f"theta_i={theta_i:g} phi_i={phi_i:g} theta_o={theta_o:g} phi_o={phi_o:g} deg"
    given = " ".join(f"{k}={','.join(f'{x:g}' for x in v)}" for k, v in params.items())
    console.print(f"{model.key} at {where}; {given}")
    table = Table()
    table.add_column("channel")
    table.add_column("f (sr^-1)", justify="right")
    for label, v in zip(labels, values, strict=True):
        table.add_row(label, f"{v:.10g}")
    print_table(table)


def _channel_labels(model: Model, n: int) -> list[str]:
    """A bound measurement's own channels (wavelengths in nm, or its colour channels); else r, g, b
    for three values, ch0, ch1, ... otherwise."""
    m = getattr(model, "measurement", None)
    if m is not None and len(m.channels) == n:
        wl = m.channels.wavelengths_nm
        return [f"{w:g} nm" for w in wl] if wl is not None else list(m.channels.names)
    return list(RGB_LABELS) if n == 3 else [f"ch{i}" for i in range(n)]


def _bind(model: Model, measurement: str | None, store_path: str | None) -> Model:
    """The empirical model bound to a stored measurement; parametric models as they are."""
    if model.category != "empirical":
        if measurement:
            raise BrdfdbError(f"--measurement goes with the empirical model, not {model.key}")
        return model
    if not measurement:
        raise BrdfdbError("the empirical model evaluates a stored measurement: give --measurement NAME")
    from brdfdb.io import source_table
    from brdfdb.jobs.stores import open_store

    with open_store(existing_store_path(store_path), read_only=True) as store:
        m = store.load(measurement)
        table = source_table(m.source.format, store.source_bytes(measurement), m.source.file_name)
        return Empirical.from_measurement(m, table)


# --- check-stability --------------------------------------------------------------------------


def _report_dict(r: StabilityReport) -> dict[str, object]:
    return {"model": r.key, "ok": r.ok, "evaluations": r.evaluations, "nonfinite": r.nonfinite,
            "negative": r.negative, "nonzero_below_horizon": r.nonzero_below_horizon, "raised": r.raised,
            "has_reference": r.has_reference, "compared": r.compared, "worst_rel_err": r.worst_rel_err,
            "worst_case": r.worst_case, "inaccurate": r.inaccurate, "underflow_garbage": r.underflow_garbage,
            "gradient_nonfinite": r.gradient_nonfinite, "examples": r.examples}


def _print_report(r: StabilityReport) -> None:
    status = "[green]ok[/green]" if r.ok else "[red]FAILED[/red]"
    table = Table(title=f"{r.key}: {status}", title_justify="left", show_header=False)
    table.add_column("check")
    table.add_column("result", overflow="fold")
    worst = (f"{r.worst_rel_err:.3g} (tolerance {REL_TOL:g}, {r.compared} values)" if r.has_reference
             else "n/a (model has no reference_mp)")
    rows = [("values checked", str(r.evaluations)), ("non-finite", str(r.nonfinite)),
            ("negative", str(r.negative)), ("non-zero below horizon", str(r.nonzero_below_horizon)),
            ("raised", str(r.raised)), ("worst rel. error vs mpmath", worst),
            ("worst case", r.worst_case or "-"), ("beyond tolerance", str(r.inaccurate)),
            ("not ~0 where float64 underflows", str(r.underflow_garbage)),
            ("non-finite parameter gradients", f"{r.gradient_nonfinite} of {r.gradients}")]
    for check, result in rows:
        table.add_row(check, result)
    for example in r.examples:
        table.add_row("[red]example[/red]", example)
    print_table(table)


def _summary_table(reports: list[StabilityReport]) -> Table:
    """One line per model: the verdict, the worst error against mpmath and what failed."""
    failed = sum(not r.ok for r in reports)
    verdict = "every model passed" if not failed else f"{failed} of {len(reports)} models FAILED"
    models_text = f"{len(reports)} model{'' if len(reports) == 1 else 's'}"
    table = Table(title=f"check-stability: {models_text}, {verdict}", title_justify="left",
                  caption=f"worst rel. error against the 50-digit mpmath reference (tolerance {REL_TOL:g})",
                  caption_justify="left")
    for col in ("model", "result", "worst rel. error", "failures"):
        table.add_column(col, justify="right" if col == "worst rel. error" else "left")
    for r in reports:
        status = "[green]ok[/green]" if r.ok else "[red]FAILED[/red]"
        worst = f"{r.worst_rel_err:.2g}" if r.has_reference and r.compared else "no reference"
        table.add_row(r.key, status, worst, ", ".join(failures(r)) or "none")
    return table


@click.command("check-stability")
@click.argument("model_key", metavar="[MODEL]", required=False)
@click.option("--no-reference", is_flag=True, help="Skip the comparison with the mpmath reference.")
@click.option("--no-gradients", is_flag=True, help="Skip the finite-difference gradient check.")
@click.option("--details", is_flag=True, help="Every check of every model after the summary "
              "[default: the checks of failed models only]")
@json_option
def check_stability(model_key: str | None, no_reference: bool, no_gradients: bool, details: bool,
                    as_json: bool) -> None:
    """Run the extreme-case sweep (grazing, degenerate, parameter bounds) on MODEL or every model.

    Prints a summary (one line per model), then the checks of the models that failed (--details:
    of every model). Exits 1 if any value is non-finite, negative or non-zero below the horizon,
    or any other check fails.
    """
    chosen = [get_model(model_key)] if model_key else all_models()
    with Progress(TextColumn("{task.description}"), BarColumn(), TimeElapsedColumn(),
                  console=console, transient=True, disable=not console.is_terminal) as progress:
        stages = [s for s, on in zip(STAGES, (True, not no_reference, not no_gradients), strict=True) if on]
        task = progress.add_task("check-stability", total=len(chosen) * len(stages))

        def on_stage(model: Model, index: int, stage: str) -> None:
            progress.update(task, completed=index * len(stages) + stages.index(stage),
                            description=f"model {index + 1}/{len(chosen)} {model.key}: {stage}")

        reports = check_models(chosen, reference=not no_reference, gradients=not no_gradients,
                               on_stage=on_stage)
    if as_json:
        print_json([_report_dict(r) for r in reports])
    else:
        print_table(_summary_table(reports))
        for r in reports:
            if details or not r.ok:
                _print_report(r)
    failed = [r.key for r in reports if not r.ok]
    if failed:  # a BrdfdbError: main() prints it on one line and exits 1
        raise BrdfdbError(f"stability check failed for {', '.join(failed)}")
