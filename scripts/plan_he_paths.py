"""Rule plan_he_paths of workflow/rules/plan.smk."""

from uastpr.stages import run
from uastpr.stages.plan import plan_he_paths

run(plan_he_paths, snakemake)
