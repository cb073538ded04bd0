"""Rule simulate_he_sensitivity of workflow/rules/simulate.smk."""

from uastpr.stages import run
from uastpr.stages.simulate import simulate_he_sensitivity

run(simulate_he_sensitivity, snakemake)
