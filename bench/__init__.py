"""Benchmarks: speed is measured here, never asserted in tests. Run ``python -m bench [NAME]``."""
