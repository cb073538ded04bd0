"""Rule plot_wind (workflow/rules/inputs.smk): runs uastpr.stages.inputs.plot_wind."""

from uastpr.stages import run
from uastpr.stages.inputs import plot_wind

run(plot_wind, snakemake)
