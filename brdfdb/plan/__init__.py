"""Measurement planning: which direction pairs to measure next, from a fit's posterior.

* :mod:`brdfdb.plan.posterior` reads a stored fit's emcee chain back (draws, covariance, noise);
* :mod:`brdfdb.plan.candidates` the reachable direction pairs (a hemisphere grid or a file);
* :mod:`brdfdb.plan.design` the greedy Bayesian D-optimal / V-optimal choice on arrays;
* :mod:`brdfdb.plan.planner` joins them: Jacobians at posterior draws, the plan, predictions;
* :mod:`brdfdb.plan.plan_csv` writes the plan as a goniometer CSV and reads a filled one back;
* :mod:`brdfdb.plan.simulate` the simulated acquisition of the benchmark.
"""
