"""Rule summarize_he_experiment3 (workflow/rules/indicators.smk): runs uastpr.stages.indicators.summarize_he_experiment3."""

from uastpr.stages import run
from uastpr.stages.indicators import summarize_he_experiment3

run(summarize_he_experiment3, snakemake)
