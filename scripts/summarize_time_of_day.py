"""Rule summarize_time_of_day of workflow/rules/time_of_day.smk."""

from uastpr.stages import run
from uastpr.stages.time_of_day import summarize_time_of_day

run(summarize_time_of_day, snakemake)
