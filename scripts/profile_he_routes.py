"""Rule profile_he_routes of workflow/rules/map.smk."""

from uastpr.stages import run
from uastpr.stages.map import profile_he_routes

run(profile_he_routes, snakemake)
