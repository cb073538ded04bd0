"""Rule plot_blom_risk (workflow/rules/indicators.smk): runs uastpr.stages.indicators.plot_blom_risk."""

from uastpr.stages import run
from uastpr.stages.indicators import plot_blom_risk

run(plot_blom_risk, snakemake)
