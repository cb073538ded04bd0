"""Rule compare_blom (workflow/rules/indicators.smk): runs uastpr.stages.indicators.compare_blom."""

from uastpr.stages import run
from uastpr.stages.indicators import compare_blom

run(compare_blom, snakemake)
