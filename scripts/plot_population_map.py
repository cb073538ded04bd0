"""Rule plot_population_map: Blom 2021 Fig 1 for the scenario."""

from uastpr.figures import population_map
from uastpr.io import read_raster, script_logging

log = script_logging(snakemake)  # noqa: F821
p = snakemake.params  # noqa: F821
pop, grid, _ = read_raster(snakemake.input.raster)  # noqa: F821
sc = p.scenario
population_map(pop, grid, sc["hub_xy"], snakemake.output[0], label=sc["label"],  # noqa: F821
               radii_m=(sc["service_radius_m"], p.he_radius_m), square_side_m=sc["square_side_m"])
