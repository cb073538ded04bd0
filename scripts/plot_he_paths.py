"""Rule plot_he_paths of workflow/rules/plan.smk."""

from uastpr.stages import run
from uastpr.stages.plan import plot_he_paths

run(plot_he_paths, snakemake)
