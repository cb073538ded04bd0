"""Rule summarize_he_experiment1 (workflow/rules/indicators.smk): runs uastpr.stages.indicators.summarize_he_experiment1."""

from uastpr.stages import run
from uastpr.stages.indicators import summarize_he_experiment1

run(summarize_he_experiment1, snakemake)
