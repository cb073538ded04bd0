"""Rule rasterize_census (workflow/rules/inputs.smk): runs uastpr.stages.inputs.rasterize_census."""

from uastpr.stages import run
from uastpr.stages.inputs import rasterize_census

run(rasterize_census, snakemake)
