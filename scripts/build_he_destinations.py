"""Rule build_he_destinations of workflow/rules/demand.smk."""

from uastpr.stages import run
from uastpr.stages.demand import build_he_destinations

run(build_he_destinations, snakemake)
