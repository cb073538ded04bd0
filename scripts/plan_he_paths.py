"""Rule plan_he_paths (workflow/rules/plan.smk): runs uastpr.stages.plan.plan_he_paths."""

from uastpr.stages import run
from uastpr.stages.plan import plan_he_paths

run(plan_he_paths, snakemake)
