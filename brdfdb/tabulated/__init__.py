"""BRDFs given as tables rather than formulas: a measurement interpolated (the empirical model,
:mod:`brdfdb.tabulated.empirical`) and the RGL files' warped tables (Dupuy & Jakob 2018,
:mod:`brdfdb.tabulated.rgl`).

The RGL evaluator depends only on the ground floor, so the RGL reader (:mod:`brdfdb.io.rgl`)
resamples its file through it without knowing any model; the empirical model is a
:class:`~brdfdb.models.base.Model` and sits above :mod:`brdfdb.models`. Every model a user can
name (the registry's parametric models and the empirical one) is listed by
:mod:`brdfdb.tabulated.listing`.
"""
