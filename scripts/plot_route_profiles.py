"""Rule plot_route_profiles of workflow/rules/map.smk."""

from uastpr.stages import run
from uastpr.stages.map import plot_route_profiles

run(plot_route_profiles, snakemake)
