"""Rule descent_mode_statistics of workflow/rules/mitigations.smk."""

from uastpr.stages import run
from uastpr.stages.mitigations import descent_mode_statistics

run(descent_mode_statistics, snakemake)
