"""brdfdb: a measured-BRDF database, fitter and report generator."""

from brdfdb.errors import BrdfdbError
from brdfdb.measurement import Channels, Measurement, SourceInfo

__version__ = "0.1.0"

__all__ = ["BrdfdbError", "Channels", "Measurement", "SourceInfo", "__version__"]
