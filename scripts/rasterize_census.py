"""Rule rasterize_census of workflow/rules/inputs.smk."""

from uastpr.stages import run
from uastpr.stages.inputs import rasterize_census

run(rasterize_census, snakemake)
