"""Which variants may reuse stored crash runs (He simulations, Experiment III, experiments).

A He simulation stores every run's path index, impact cell, footprint and impact energy, and
takes its per-path estimates from them with the estimator core (:mod:`uastpr.risk.estimator`).
Changing the failure rate only rescales ``P(e|i)``; changing the fatality model (a, b) only
changes ``P(F|E)`` of each stored energy; the shelter only the population the runs meet;
none moves a descent, so such a variant is estimated from the stored runs without a crash
simulation job.  The stored runs hold impact cells, not densities: the population is read at
estimation time, the exposed one for a spatial shelter (:func:`uastpr.inputs.shelter.population_at_risk`).
"""

from __future__ import annotations

#: The model keys the estimators apply to stored runs: a variant that changes only these
#: reuses the runs (they move no descent).
REUSABLE_MODEL_KEYS = ("failure_rate_per_h", "fatality_a_j", "fatality_b", "shelter")
