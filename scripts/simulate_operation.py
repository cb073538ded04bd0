"""Rule simulate_operation of workflow/rules/operation.smk."""

from uastpr.stages import run
from uastpr.stages.operation import simulate_operation

run(simulate_operation, snakemake)
