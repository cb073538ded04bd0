"""Rule plan_he_paths: risk-weighted paths to the He destinations for every ratio."""

import pandas as pd

from uastpr.io import read_raster, script_logging
from uastpr.plan import plan_for_config

log = script_logging(snakemake)  # noqa: F821
p = snakemake.params  # noqa: F821
out = snakemake.output  # noqa: F821
pop, grid, _ = read_raster(snakemake.input.population)  # noqa: F821
od = pd.read_parquet(snakemake.input.od)  # noqa: F821
plan_for_config(pop, grid, od, p.scenario, p.plan, p.he_radius_m, out.paths, out.summary, out.figure)
