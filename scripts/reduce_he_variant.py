"""Rule reduce_he_variant of workflow/rules/indicators.smk."""

from uastpr.stages import run
from uastpr.stages.indicators import reduce_he_variant

run(reduce_he_variant, snakemake)
