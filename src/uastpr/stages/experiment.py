"""A user's own sweep (``workflow/rules/experiment.smk``, an ``experiment`` section from a
``config/experiments/*.yaml`` file): one directory per variant, named by its parameters, then a
summary table and figure.

A variant that changes only keys of :data:`uastpr.risk.reuse.REUSABLE_MODEL_KEYS` takes the stored
runs of the base He simulation (rule ``reuse_experiment_runs``); any other variant simulates
He's paths again (rule ``simulate_experiment_variant``).
"""

from __future__ import annotations

import logging

from ..io import read_json, write_csv
from ..studies.experiment import summary_table
from .indicators import reduce_simulation
from .simulate import reuse_runs, simulate_he_paths

log = logging.getLogger(__name__)


def reuse_experiment_runs(inputs, outputs, *, cfg: dict, values: dict) -> None:
    """One variant from the base He simulation's stored runs (failure rate, fatality model,
    shelter: no descent is repeated)."""
    reuse_runs(inputs["base"], inputs["population"], cfg, outputs["store"], {k: float(v) for k, v in values.items()},
               inputs.get("shelter"))


def simulate_experiment_variant(inputs, outputs, *, cfg: dict, ratio: str) -> None:
    """One variant by simulating He's paths of ``ratio`` with the variant's config."""
    simulate_he_paths(inputs["paths"], inputs["od"], inputs["population"], inputs["wind"], ratio, cfg,
                      outputs["store"], inputs.get("shelter"))


def reduce_experiment_variant(inputs, outputs, *, cfg: dict, service_radius_m: float) -> dict:
    """One variant's store reduced to its IR map, path table and indicators."""
    return reduce_simulation([inputs["store"]], inputs["population"], cfg, service_radius_m, outputs,
                             inputs.get("service_areas"))


def summarize_experiment(inputs, outputs, *, experiment: dict, points: list[dict], names: list[str], reuse: bool,
                         label: str) -> None:
    """One row per variant (``outputs["table"]``) and the summary figure (``outputs["figure"]``)."""
    from ..outputs import figures_risk as fr
    table = summary_table(points, names, [read_json(f) for f in inputs["indicators"]], reused=reuse, label=label)
    write_csv(table, outputs["table"])
    log.info("\n%s", table.to_string(index=False))
    fr.experiment_summary(table, list(points[0]), outputs["figure"], label=label, name=experiment["name"],
                          description=experiment["description"])
