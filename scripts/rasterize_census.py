"""Rule rasterize_census: census areas -> persons per cell on the analysis grid (GeoTIFF)."""

from uastpr.census import population_for_config
from uastpr.io import script_logging, write_json, write_raster

log = script_logging(snakemake)  # noqa: F821
p = snakemake.params  # noqa: F821
path = snakemake.input.census if snakemake.input else None  # noqa: F821
pop, grid, summary = population_for_config(p.census, p.column, p.scenario, p.he_radius_m, path)
write_raster(snakemake.output.raster, pop, grid, units="persons per cell",  # noqa: F821
             description="residents per analysis cell", tags={"label": p.scenario["label"],
                                                             "census_source": p.census["source"]})
write_json(summary, snakemake.output.summary)  # noqa: F821
