"""The one layer that opens stores and runs executors: ingest, the fit batch, export, report, plan.

Everything below it is computation on values (fit, evaluation, export, reports' page building);
everything above it (the CLI) parses, calls a job and prints. Stores are opened only by
:func:`brdfdb.jobs.stores.open_store`; batch work runs only on an
:class:`brdfdb.jobs.executors.Executor`.
"""
