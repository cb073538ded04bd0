"""Rule plot_population_map of workflow/rules/inputs.smk."""

from uastpr.stages import run
from uastpr.stages.inputs import plot_population_map

run(plot_population_map, snakemake)
