"""Rule summarize_experiment of workflow/rules/experiment.smk."""

from uastpr.stages import run
from uastpr.stages.experiment import summarize_experiment

run(summarize_experiment, snakemake)
