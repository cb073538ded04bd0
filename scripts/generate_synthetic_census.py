"""Rule generate_synthetic_census (workflow/rules/inputs.smk): runs uastpr.stages.inputs.generate_synthetic_census."""

from uastpr.stages import run
from uastpr.stages.inputs import generate_synthetic_census

run(generate_synthetic_census, snakemake)
