"""Rule reduce_he_variant (workflow/rules/indicators.smk): runs uastpr.stages.indicators.reduce_he_variant."""

from uastpr.stages import run
from uastpr.stages.indicators import reduce_he_variant

run(reduce_he_variant, snakemake)
