"""Rule generate_synthetic_wind: a synthetic hourly record in the KNMI station-file layout."""

from uastpr.io import script_logging
from uastpr.synthetic import synthetic_wind, write_knmi

log = script_logging(snakemake)  # noqa: F821
p = snakemake.params  # noqa: F821
syn = p.synthetic
rows = synthetic_wind(seed=p.seed, **syn)
log.info("synthetic wind: %d hours, mean FH %.2f m/s", len(rows["fh"]), rows["fh"].mean() / 10)
write_knmi(rows, snakemake.output[0], seed=p.seed, weibull_k=syn["weibull_k"],  # noqa: F821
           weibull_c_ms=syn["weibull_c_ms"], calm_share=syn["calm_share"])
