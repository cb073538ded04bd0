"""Rule generate_synthetic_wind of workflow/rules/inputs.smk."""

from uastpr.stages import run
from uastpr.stages.inputs import generate_synthetic_wind

run(generate_synthetic_wind, snakemake)
