"""Rule generate_synthetic_wind (workflow/rules/inputs.smk): runs uastpr.stages.inputs.generate_synthetic_wind."""

from uastpr.stages import run
from uastpr.stages.inputs import generate_synthetic_wind

run(generate_synthetic_wind, snakemake)
