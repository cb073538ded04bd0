"""Rule summarize_volume_aware of workflow/rules/volume_aware.smk."""

from uastpr.stages import run
from uastpr.stages.volume_aware import summarize_volume_aware

run(summarize_volume_aware, snakemake)
