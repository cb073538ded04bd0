"""Rule simulate_blom_chunk of workflow/rules/simulate.smk."""

from uastpr.stages import run
from uastpr.stages.simulate import simulate_blom_chunk

run(simulate_blom_chunk, snakemake)
