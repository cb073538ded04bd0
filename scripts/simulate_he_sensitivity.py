"""Rule simulate_he_sensitivity (workflow/rules/simulate.smk): runs uastpr.stages.simulate.simulate_he_sensitivity."""

from uastpr.stages import run
from uastpr.stages.simulate import simulate_he_sensitivity

run(simulate_he_sensitivity, snakemake)
