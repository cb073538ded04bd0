"""Rule export_operation_routes of workflow/rules/operation.smk."""

from uastpr.stages import run
from uastpr.stages.operation import export_operation_routes

run(export_operation_routes, snakemake)
