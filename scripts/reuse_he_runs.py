"""Rule reuse_he_runs: He Experiment III failure-rate and fatality-model variants from stored runs."""

from uastpr.io import script_logging
from uastpr.pipeline import reuse_he_runs

log = script_logging(snakemake)  # noqa: F821
w = snakemake.wildcards  # noqa: F821
reuse_he_runs(snakemake.input.base, snakemake.input.population, snakemake.params.cfg, w.param,  # noqa: F821
              float(w.value), snakemake.output[0])  # noqa: F821
