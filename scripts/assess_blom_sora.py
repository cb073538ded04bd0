"""Rule assess_blom_sora of workflow/rules/sora.smk."""

from uastpr.stages import run
from uastpr.stages.sora import assess_blom_sora

run(assess_blom_sora, snakemake)
