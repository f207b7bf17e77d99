"""The plan job: the measurement and a fit's posterior loaded from the store for the planner."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from brdfdb.jobs.stores import open_store


def load_posterior(location: str | Path, name: str, model: str | None) -> tuple[Any, Any]:
    """(measurement, posterior) of ``name``'s fit (``model``, else the default choice)."""
    from brdfdb.plan.posterior import choose_fit, posterior_for

    with open_store(location, read_only=True) as store:
        m = store.load(name)
        record = choose_fit(name, store.fits(name), model)
        return m, posterior_for(name, m, record, store.fit_arrays(int(record["id"])))
