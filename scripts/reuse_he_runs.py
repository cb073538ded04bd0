"""Rule reuse_he_runs (workflow/rules/simulate.smk): runs uastpr.stages.simulate.reuse_he_runs."""

from uastpr.stages import run
from uastpr.stages.simulate import reuse_he_runs

run(reuse_he_runs, snakemake)
