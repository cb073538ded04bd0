"""Rule ingest_wind (workflow/rules/inputs.smk): runs uastpr.stages.inputs.ingest_wind."""

from uastpr.stages import run
from uastpr.stages.inputs import ingest_wind

run(ingest_wind, snakemake)
