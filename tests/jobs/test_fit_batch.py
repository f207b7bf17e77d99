"""The fit batch's schedule: the largest tasks start first, so that no long task starts last and
leaves the other workers idle (longest processing time first)."""

from __future__ import annotations

from brdfdb.fit.fitter import FitOptions
from brdfdb.jobs.fit_batch import run_batch
from brdfdb.store import Store
from tests.conftest import make_measurement


def test_materials_are_fitted_largest_first(tmp_path) -> None:
    path = tmp_path / "s.sqlite"
    sizes = {"a_small": 60, "b_large": 900, "c_mid": 300}
    with Store(path) as s:
        for name, n in sizes.items():
            s.ingest(make_measurement(n=n, name=name, seed=n))
    started: list[str] = []  # in-process: each task runs, and ends, in the order it was submitted
    report = run_batch(path, sorted(sizes), ["lambert1760:default"], FitOptions(uncertainty=False),
                       on_done=lambda job, total: started.append(job.material))
    assert not report.failures
    assert started == sorted(sizes, key=sizes.get, reverse=True)


def test_more_models_weigh_as_more_work(tmp_path) -> None:
    """Work is samples x models: a material with two models left outweighs one twice its size
    with one model left (its first model fitted already)."""
    path = tmp_path / "s.sqlite"
    models = ["lambert1760:default", "blinn1977:classic"]
    with Store(path) as s:
        s.ingest(make_measurement(n=200, name="both_left", seed=2))
        s.ingest(make_measurement(n=350, name="one_left", seed=3))
    options = FitOptions(uncertainty=False)
    run_batch(path, ["one_left"], models[:1], options)
    started: list[str] = []
    run_batch(path, ["both_left", "one_left"][::-1], models, options,
              on_done=lambda job, total: started.append(job.material))
    assert started == ["both_left", "one_left"]
