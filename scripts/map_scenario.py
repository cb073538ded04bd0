"""Rule map_scenario of workflow/rules/map.smk."""

from uastpr.stages import run
from uastpr.stages.map import map_scenario

run(map_scenario, snakemake)
