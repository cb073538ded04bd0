"""Rule reuse_experiment_runs of workflow/rules/experiment.smk."""

from uastpr.stages import run
from uastpr.stages.experiment import reuse_experiment_runs

run(reuse_experiment_runs, snakemake)
