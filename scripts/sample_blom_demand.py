"""Rule sample_blom_demand: Blom 2021 Step 0, one row per flight (Parquet)."""

import pandas as pd

from uastpr.demand import blom_demand_for_config
from uastpr.io import read_raster, script_logging, write_json, write_table

log = script_logging(snakemake)  # noqa: F821
p = snakemake.params  # noqa: F821
pop, grid, _ = read_raster(snakemake.input.population)  # noqa: F821
wind = pd.read_parquet(snakemake.input.wind)  # noqa: F821
flights, summary = blom_demand_for_config(pop, grid, wind, p.scenario, p.blom, p.ua_types, p.cutoff_ms, p.seed)
write_table(flights, snakemake.output.flights)  # noqa: F821
write_json(summary, snakemake.output.summary)  # noqa: F821
