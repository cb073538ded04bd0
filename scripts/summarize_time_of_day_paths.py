"""Rule summarize_time_of_day_paths of workflow/rules/time_of_day.smk."""

from uastpr.stages import run
from uastpr.stages.time_of_day import summarize_time_of_day_paths

run(summarize_time_of_day_paths, snakemake)
