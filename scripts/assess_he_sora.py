"""Rule assess_he_sora of workflow/rules/sora.smk."""

from uastpr.stages import run
from uastpr.stages.sora import assess_he_sora

run(assess_he_sora, snakemake)
