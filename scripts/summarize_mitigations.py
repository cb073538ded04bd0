"""Rule summarize_mitigations of workflow/rules/mitigations.smk."""

from uastpr.stages import run
from uastpr.stages.mitigations import summarize_mitigations

run(summarize_mitigations, snakemake)
