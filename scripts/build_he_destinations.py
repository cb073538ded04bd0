"""Rule build_he_destinations: He 2022 Step 0, the OD destinations (Parquet)."""

from uastpr.demand import he_demand_for_config
from uastpr.io import read_raster, script_logging, write_json, write_table

log = script_logging(snakemake)  # noqa: F821
p = snakemake.params  # noqa: F821
pop, grid, _ = read_raster(snakemake.input.population)  # noqa: F821
od, summary = he_demand_for_config(pop, grid, p.scenario, p.he)
write_table(od, snakemake.output.od)  # noqa: F821
write_json(summary, snakemake.output.summary)  # noqa: F821
