"""Rule plot_wind: wind-speed distribution and wind rose at 120 m (Blom 2021 Figs 2-3)."""

import pandas as pd

from uastpr.figures import wind_rose, wind_speed_distribution
from uastpr.io import script_logging

log = script_logging(snakemake)  # noqa: F821
p = snakemake.params  # noqa: F821
table = pd.read_parquet(snakemake.input.table)  # noqa: F821
wind_speed_distribution(table, snakemake.output.speed, label=p.label, cutoff_ms=p.cutoff_ms)  # noqa: F821
wind_rose(table, snakemake.output.rose, label=p.label)  # noqa: F821
