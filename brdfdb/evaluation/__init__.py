"""What fit, export and the reports share to judge a BRDF against a measurement.

:mod:`~brdfdb.evaluation.data` prepares the samples a fit or an error sees (channels, the angle
cut, weights, the mask); :mod:`~brdfdb.evaluation.metrics` defines the error metrics;
:mod:`~brdfdb.evaluation.select` ranks fits and chooses among them. This layer sits below fit,
export and the reports, and above models, records and the ground floor: it never imports them.
"""
