"""Rule reuse_he_runs of workflow/rules/simulate.smk."""

from uastpr.stages import run
from uastpr.stages.simulate import reuse_he_runs

run(reuse_he_runs, snakemake)
