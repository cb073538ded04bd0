"""Rule sample_blom_demand (workflow/rules/demand.smk): runs uastpr.stages.demand.sample_blom_demand."""

from uastpr.stages import run
from uastpr.stages.demand import sample_blom_demand

run(sample_blom_demand, snakemake)
