"""Rule simulate_blom_chunk: crash runs of one chunk of Blom flights -> Zarr store."""

from uastpr._numba import set_threads
from uastpr.io import script_logging
from uastpr.pipeline import simulate_blom_chunk

log = script_logging(snakemake)  # noqa: F821
threads = set_threads(snakemake.threads)  # noqa: F821
simulate_blom_chunk(snakemake.input.flights, snakemake.input.population, int(snakemake.wildcards.chunk),  # noqa: F821
                    snakemake.params.cfg, snakemake.output[0], threads=threads)  # noqa: F821
