"""Rule generate_synthetic_census of workflow/rules/inputs.smk."""

from uastpr.stages import run
from uastpr.stages.inputs import generate_synthetic_census

run(generate_synthetic_census, snakemake)
