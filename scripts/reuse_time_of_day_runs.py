"""Rule reuse_time_of_day_runs of workflow/rules/time_of_day.smk."""

from uastpr.stages import run
from uastpr.stages.time_of_day import reuse_time_of_day_runs

run(reuse_time_of_day_runs, snakemake)
