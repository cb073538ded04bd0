"""Rule plot_he_paths (workflow/rules/plan.smk): runs uastpr.stages.plan.plot_he_paths."""

from uastpr.stages import run
from uastpr.stages.plan import plot_he_paths

run(plot_he_paths, snakemake)
