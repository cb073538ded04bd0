"""Rule reduce_blom of workflow/rules/indicators.smk."""

from uastpr.stages import run
from uastpr.stages.indicators import reduce_blom

run(reduce_blom, snakemake)
