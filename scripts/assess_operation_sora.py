"""Rule assess_operation_sora of workflow/rules/sora.smk."""

from uastpr.stages import run
from uastpr.stages.sora import assess_operation_sora

run(assess_operation_sora, snakemake)
