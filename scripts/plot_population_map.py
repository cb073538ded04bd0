"""Rule plot_population_map (workflow/rules/inputs.smk): runs uastpr.stages.inputs.plot_population_map."""

from uastpr.stages import run
from uastpr.stages.inputs import plot_population_map

run(plot_population_map, snakemake)
