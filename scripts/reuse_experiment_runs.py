"""Rule reuse_experiment_runs (workflow/rules/experiment.smk): runs uastpr.stages.experiment.reuse_experiment_runs."""

from uastpr.stages import run
from uastpr.stages.experiment import reuse_experiment_runs

run(reuse_experiment_runs, snakemake)
