"""Rule simulate_he_ratio (workflow/rules/simulate.smk): runs uastpr.stages.simulate.simulate_he_ratio."""

from uastpr.stages import run
from uastpr.stages.simulate import simulate_he_ratio

run(simulate_he_ratio, snakemake)
