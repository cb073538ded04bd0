"""Rule sample_blom_demand of workflow/rules/demand.smk."""

from uastpr.stages import run
from uastpr.stages.demand import sample_blom_demand

run(sample_blom_demand, snakemake)
