"""HTML report generation (installed as ``brdfdb.reports``)."""
