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


def estimator_model(model: dict) -> dict:
    """The keywords of the estimators (:class:`uastpr.risk.estimator.PathEstimator`,
    :func:`uastpr.risk.route_profile.route_profiles`) from the ``model`` config section:
    ``shelter_probability`` is :func:`uastpr.inputs.shelter.kernel_constant` of ``model.shelter`` (0 for
    a spatial shelter, whose P(S) is then in the exposed population the caller passes)."""
    from ..inputs.shelter import kernel_constant

    return {"failure_rate_per_h": model["failure_rate_per_h"], "fatality_a_j": model["fatality_a_j"],
            "fatality_b": model["fatality_b"], "shelter_probability": kernel_constant(model["shelter"])}


def _he_sensitivity_parameters() -> tuple[str, ...]:
    from ..schema import load_schema

    he = load_schema()["properties"]["demand"]["properties"]["he"]["properties"]
    return tuple(he["sensitivity"]["properties"])


#: He Experiment III's parameters (the schema's ``demand.he.sensitivity`` keys), and the two
#: groups they fall in: those that reuse the base simulation's stored runs and those that
#: re-simulate the descents (rule ``reuse_he_runs`` / ``simulate_he_sensitivity``).
HE_SENSITIVITY_PARAMETERS = _he_sensitivity_parameters()
HE_SENSITIVITY_REUSED = tuple(p for p in HE_SENSITIVITY_PARAMETERS if p in REUSABLE_MODEL_KEYS)
HE_SENSITIVITY_RESIMULATED = tuple(p for p in HE_SENSITIVITY_PARAMETERS if p not in REUSABLE_MODEL_KEYS)
