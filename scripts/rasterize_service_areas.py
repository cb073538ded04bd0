"""Rule rasterize_service_areas of workflow/rules/inputs.smk."""

from uastpr.stages import run
from uastpr.stages.inputs import rasterize_service_areas

run(rasterize_service_areas, snakemake)
