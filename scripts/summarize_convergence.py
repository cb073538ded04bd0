"""Rule summarize_convergence of workflow/rules/convergence.smk."""

from uastpr.stages import run
from uastpr.stages.convergence import summarize_convergence

run(summarize_convergence, snakemake)
