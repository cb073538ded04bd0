"""Rules reduce_blom / reduce_he_ratio: chunk stores -> IR raster and dataset, per-flight table, indicators."""

from uastpr.io import script_logging
from uastpr.pipeline import reduce_and_report

log = script_logging(snakemake)  # noqa: F821
o = snakemake.output  # noqa: F821
reduce_and_report(list(snakemake.input.chunks), snakemake.input.population, snakemake.params.cfg,  # noqa: F821
                  snakemake.params.service_radius_m,  # noqa: F821
                  {"ir_tif": o.ir_tif, "ir_zarr": o.ir_zarr, "table": o.table, "indicators": o.indicators,
                   "contours": o.contours})
