"""Rule summarize_experiment (workflow/rules/experiment.smk): runs uastpr.stages.experiment.summarize_experiment."""

from uastpr.stages import run
from uastpr.stages.experiment import summarize_experiment

run(summarize_experiment, snakemake)
