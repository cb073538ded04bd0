"""Rule population_by_period of workflow/rules/time_of_day.smk."""

from uastpr.stages import run
from uastpr.stages.time_of_day import population_by_period

run(population_by_period, snakemake)
