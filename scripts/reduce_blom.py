"""Rule reduce_blom (workflow/rules/indicators.smk): runs uastpr.stages.indicators.reduce_blom."""

from uastpr.stages import run
from uastpr.stages.indicators import reduce_blom

run(reduce_blom, snakemake)
