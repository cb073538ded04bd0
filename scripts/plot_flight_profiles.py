"""Rule plot_flight_profiles (workflow/rules/indicators.smk): runs uastpr.stages.indicators.plot_flight_profiles."""

from uastpr.stages import run
from uastpr.stages.indicators import plot_flight_profiles

run(plot_flight_profiles, snakemake)
