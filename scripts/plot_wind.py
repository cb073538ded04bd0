"""Rule plot_wind of workflow/rules/inputs.smk."""

from uastpr.stages import run
from uastpr.stages.inputs import plot_wind

run(plot_wind, snakemake)
