"""Fitting reflectance models to measurements: metrics, variable projection, nlopt, emcee.

Public API::

    from brdfdb.fit import fit, FitOptions
    result = fit(measurement, "blinn1977:classic", FitOptions(metric="l2", bands="550", seed=1))
    record, arrays = result.to_record(), result.arrays()   # what Store.save_fit takes
"""

from __future__ import annotations

from brdfdb.fit.data import FitData, prepare_data
from brdfdb.fit.fitter import FitOptions, fit
from brdfdb.fit.metrics import METRICS, get_metric
from brdfdb.fit.result import FitResult, ParamEstimate

__all__ = ["METRICS", "FitData", "FitOptions", "FitResult", "ParamEstimate", "fit", "get_metric",
           "prepare_data"]
