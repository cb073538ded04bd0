"""Rule simulate_he_ratio of workflow/rules/simulate.smk."""

from uastpr.stages import run
from uastpr.stages.simulate import simulate_he_ratio

run(simulate_he_ratio, snakemake)
