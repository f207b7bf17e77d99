"""An anisotropic measurement of known truth, for the report's anisotropic views.

Truth: brdfdb's own anisotropic GGX (``heitz2014:ggx_schlick``, Heitz 2014 / Walter 2007, checked
against Mitsuba 3 in tests/models and tests/fit) with alpha_u = 0.08 along its u axis, alpha_v =
0.3 across it, the u axis turned by ROTATION from the tangent, grey (one value in R, G and B),
no noise. The report is what is tested here, not the model.

Sampling, goniometer-like as tests/fit/test_anisotropic_recovery.py: incidence 0, 30, 60 deg at
four light azimuths phi_i (0, 45, 90, 135 deg from the tangent), detector 0-80 deg in 5 deg steps
at eight azimuths relative to the plane of incidence.
"""

from __future__ import annotations

import numpy as np

from brdfdb.geometry import directions_to_angles
from brdfdb.measurement import Channels, Measurement, SourceInfo
from brdfdb.models import get_model
from tests.directions import goniometer_pairs

KEY = "heitz2014:ggx_schlick"
ROTATION = np.radians(30.0)
TRUTH = {"kd": [0.05] * 3, "ks": [1.0] * 3, "alpha_u": 0.08, "alpha_v": 0.3, "rotation": ROTATION,
         "F0": [0.9] * 3}
PHI_I_DEG = (0.0, 45.0, 90.0, 135.0)


def truth_params() -> dict[str, np.ndarray]:
    return {k: np.asarray(v, dtype=np.float64) for k, v in TRUTH.items()}


def anisotropic_measurement(name: str = "brushed") -> Measurement:
    wi, wo = goniometer_pairs((0.0, 30.0, 60.0), PHI_I_DEG)
    f = np.asarray(get_model(KEY).eval(truth_params(), wi, wo), dtype=np.float64)
    return Measurement(name=name, angles=directions_to_angles(wi, wo), values=f,
                       valid=np.ones(f.shape, dtype=bool), channels=Channels.rgb(),
                       source=SourceInfo(file_name=f"{name}.csv", format="synthetic"),
                       metadata={"SAMPLE_NAME": name}, grid="scattered", weights=None,
                       isotropic=False, isotropy_basis="values", tangent_phi=0.0)
