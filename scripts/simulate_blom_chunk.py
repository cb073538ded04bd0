"""Rule simulate_blom_chunk (workflow/rules/simulate.smk): runs uastpr.stages.simulate.simulate_blom_chunk."""

from uastpr.stages import run
from uastpr.stages.simulate import simulate_blom_chunk

run(simulate_blom_chunk, snakemake)
