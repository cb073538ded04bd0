"""Rule build_he_destinations (workflow/rules/demand.smk): runs uastpr.stages.demand.build_he_destinations."""

from uastpr.stages import run
from uastpr.stages.demand import build_he_destinations

run(build_he_destinations, snakemake)
