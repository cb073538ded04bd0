"""Rule summarize_he_experiment2 (workflow/rules/indicators.smk): runs uastpr.stages.indicators.summarize_he_experiment2."""

from uastpr.stages import run
from uastpr.stages.indicators import summarize_he_experiment2

run(summarize_he_experiment2, snakemake)
