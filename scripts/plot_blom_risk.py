"""Rule plot_blom_risk: Blom 2021 Figs 5-8 and the FN curve."""

import pandas as pd

from uastpr import figures_risk as fr
from uastpr.io import read_json, read_raster, script_logging

log = script_logging(snakemake)  # noqa: F821
i, o, sc = snakemake.input, snakemake.output, snakemake.params.scenario  # noqa: F821
table = pd.read_parquet(i.table)
ir, grid, _ = read_raster(i.ir)
pop, _, _ = read_raster(i.population)
result = read_json(i.indicators)
label = sc["label"]
fr.cgrfh_histogram(table, o.fig5, label=label)
fr.paths_above_threshold(pd.read_parquet(i.flights), table, sc["hub_xy"], pop, grid, o.fig6, label=label)
fr.ir_map(ir, grid, o.fig7, label=label, hub_xy=sc["hub_xy"])
fr.contours_on_population(ir, pop, grid, sc["hub_xy"], o.fig8, label=label)
fr.fn_curve(result, o.fn, label=label)
