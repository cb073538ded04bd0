"""Rule ingest_wind: KNMI hourly file (or calm) -> hourly wind at 120 m (Parquet)."""

from uastpr.io import script_logging, write_json, write_table
from uastpr.wind import calm_table, ingest_knmi

log = script_logging(snakemake)  # noqa: F821
p = snakemake.params  # noqa: F821
w = p.wind
if w["source"] == "calm":
    table, summary = calm_table(w["cutoff_speed_ms"])
else:
    table, summary = ingest_knmi(snakemake.input.wind, seed=p.seed,  # noqa: F821
                                 measurement_height_m=w["measurement_height_m"],
                                 shear_exponent=w["shear_exponent"], cutoff_speed_ms=w["cutoff_speed_ms"])
summary["wind_source"] = w["source"]
write_table(table, snakemake.output.table)  # noqa: F821
write_json(summary, snakemake.output.summary)  # noqa: F821
