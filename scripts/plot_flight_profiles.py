"""Rule plot_flight_profiles of workflow/rules/indicators.smk."""

from uastpr.stages import run
from uastpr.stages.indicators import plot_flight_profiles

run(plot_flight_profiles, snakemake)
