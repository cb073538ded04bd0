"""Rule summarize_he_experiment1 of workflow/rules/indicators.smk."""

from uastpr.stages import run
from uastpr.stages.indicators import summarize_he_experiment1

run(summarize_he_experiment1, snakemake)
