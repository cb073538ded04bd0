"""Convergence stage (``workflow/rules/convergence.smk``): the headline indicators of the Blom
scenario and He Experiment I at several crash-run counts, as one table and a figure per study.

The simulations and reductions at each run count are the Blom and He rules themselves
(``use rule … with:`` in the rules file, the run count in their ``cfg`` param); this stage
only summarises their ``indicators.json`` (:mod:`uastpr.studies.convergence`).
"""

from __future__ import annotations

import logging

from ..io import read_json, write_csv
from ..studies.convergence import convergence_table

log = logging.getLogger(__name__)


def _he_results(files, runs: list, ratios: list) -> dict:
    files = [files] if isinstance(files, str) else list(files)
    if len(files) != len(runs) * len(ratios):
        raise ValueError(f"expected {len(runs)} x {len(ratios)} He indicator files, got {len(files)}")
    return {float(r): {q: read_json(files[i * len(ratios) + j]) for j, q in enumerate(ratios)}
            for i, r in enumerate(runs)}


def summarize_convergence(inputs, outputs, *, blom_runs: list, he_runs: list, ratios: list, blom_default: float,
                          he_default: float, label: str, he_histogram_runs: list = (),
                          he_histogram_default: float | None = None, estimators: dict | None = None) -> None:
    """The convergence table (``outputs["table"]``) and figures (``outputs["blom_figure"]``,
    ``outputs["he_figure"]``, both He estimators) from the indicators at each run count:
    ``inputs["blom"]`` one file per ``blom_runs`` value, ``inputs["he"]`` one per (``he_runs``
    value, ratio), ratios inner, ``inputs["he_histogram"]`` the same for ``he_histogram_runs``
    (the histogram estimator)."""
    from ..outputs import figures_risk as fr
    blom = {float(r): read_json(f) for r, f in zip(blom_runs, inputs["blom"], strict=True)}
    he = _he_results(inputs["he"], he_runs, ratios)
    hist = _he_results(inputs.get("he_histogram", []), list(he_histogram_runs), ratios) if he_histogram_runs else {}
    hist_default = None if he_histogram_default is None else float(he_histogram_default)
    table = convergence_table(blom, he, blom_default=float(blom_default), he_default=float(he_default),
                              scenario=label, he_histogram=hist, he_histogram_default=hist_default,
                              estimators=estimators)
    write_csv(table, outputs["table"])
    log.info("\n%s", table.drop(columns=["scenario"]).to_string(index=False))
    fr.convergence_figure(table[table["study"] == "blom2021"], outputs["blom_figure"],
                          title="Blom 2021 Table 2 vs crash runs", label=label)
    fr.convergence_figure(table[table["study"].str.startswith("he2022")], outputs["he_figure"],
                          title="He 2022 Tables 2-3 vs crash runs", label=label)
