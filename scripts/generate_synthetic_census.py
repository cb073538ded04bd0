"""Rule generate_synthetic_census: the synthetic Delft-like city as a CBS-style GeoPackage."""

from uastpr.io import script_logging
from uastpr.synthetic import synthetic_city, write_cbs_grid

log = script_logging(snakemake)  # noqa: F821
p = snakemake.params  # noqa: F821
sc, syn = p.scenario, p.synthetic
gdf = synthetic_city(
    sc["hub_xy"], sc["extent"], seed=p.seed, radius_m=sc["service_radius_m"],
    residents_in_radius=syn["residents_in_radius"], square_side_m=sc["square_side_m"],
    residents_in_square=syn["residents_in_square"], grid_cell_m=syn["grid_cell_m"],
    analysis_cell_m=sc["cell_size_m"],
)
log.info("synthetic city: %d squares with residents, %d persons", len(gdf), gdf["aantal_inwoners"].sum())
write_cbs_grid(gdf, snakemake.output[0])  # noqa: F821
