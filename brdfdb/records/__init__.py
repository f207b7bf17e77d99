"""The typed records brdfdb passes between its layers (DESIGN.md, Records).

Light on purpose (no numerics beyond numpy): the store, the CLI and the report import them
without the fitter.

* :class:`FitRecord` (with :class:`ParamEstimate`): one stored fit, versioned, to/from JSON;
* :class:`FitWarning`: a warning's stable code, its parameters and its text;
* :class:`Selection`: which fit ``--select`` kept and why;
* :class:`CatalogueEntry`: one measurement in the store's listing.
"""

from brdfdb.records.catalogue import CatalogueEntry
from brdfdb.records.fit import RECORD_VERSION, FitRecord, ParamEstimate
from brdfdb.records.selection import Selection
from brdfdb.records.warnings import FitWarning

__all__ = ["RECORD_VERSION", "CatalogueEntry", "FitRecord", "FitWarning", "ParamEstimate", "Selection"]
