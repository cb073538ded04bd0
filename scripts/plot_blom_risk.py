"""Rule plot_blom_risk of workflow/rules/indicators.smk."""

from uastpr.stages import run
from uastpr.stages.indicators import plot_blom_risk

run(plot_blom_risk, snakemake)
