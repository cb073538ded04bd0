"""Rule simulate_he_ratio: crash runs of every He OD path of one risk-weight ratio -> Zarr store."""

from uastpr.io import script_logging
from uastpr.pipeline import simulate_he_paths

log = script_logging(snakemake)  # noqa: F821
i = snakemake.input  # noqa: F821
simulate_he_paths(i.paths, i.od, i.population, i.wind, snakemake.wildcards.ratio.replace("-", ":"), snakemake.params.cfg,  # noqa: F821
                  snakemake.output[0])  # noqa: F821
