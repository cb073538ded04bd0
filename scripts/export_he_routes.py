"""Rule export_he_routes of workflow/rules/indicators.smk."""

from uastpr.stages import run
from uastpr.stages.indicators import export_he_routes

run(export_he_routes, snakemake)
