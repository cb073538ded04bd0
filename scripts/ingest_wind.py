"""Rule ingest_wind of workflow/rules/inputs.smk."""

from uastpr.stages import run
from uastpr.stages.inputs import ingest_wind

run(ingest_wind, snakemake)
