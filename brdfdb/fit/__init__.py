"""Fitting reflectance models to measurements: variable projection, nlopt, emcee.

Pure computation: nothing here opens a store, a file or a process pool (``brdfdb.jobs`` does,
and hands prepared data in). The data preparation and the metrics it shares with export and the
reports are in :mod:`brdfdb.evaluation`.

Public API::

    from brdfdb.fit import fit, FitOptions
    result = fit(measurement, "blinn1977:classic", FitOptions(metric="l2", bands="550", seed=1))
    record, arrays = result.to_record(), result.arrays()   # what Store.save_fit takes
"""

from __future__ import annotations

from brdfdb.fit.fitter import FitOptions, fit
from brdfdb.fit.result import FitResult, ParamEstimate

__all__ = ["FitOptions", "FitResult", "ParamEstimate", "fit"]
