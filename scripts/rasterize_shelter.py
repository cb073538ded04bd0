"""Rule rasterize_shelter of workflow/rules/inputs.smk."""

from uastpr.stages import run
from uastpr.stages.inputs import rasterize_shelter

run(rasterize_shelter, snakemake)
