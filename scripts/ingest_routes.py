"""Rule ingest_routes of workflow/rules/operation.smk."""

from uastpr.stages import run
from uastpr.stages.operation import ingest_routes

run(ingest_routes, snakemake)
