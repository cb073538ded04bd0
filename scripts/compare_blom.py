"""Rule compare_blom of workflow/rules/indicators.smk."""

from uastpr.stages import run
from uastpr.stages.indicators import compare_blom

run(compare_blom, snakemake)
