"""Rule reduce_operation of workflow/rules/operation.smk."""

from uastpr.stages import run
from uastpr.stages.operation import reduce_operation

run(reduce_operation, snakemake)
