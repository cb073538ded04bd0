"""Rule summarize_he_experiment1: He 2022 Tables 2-3, Figs 6, 7 and A1 over the ratio sweep."""

import pandas as pd

from uastpr import figures_risk as fr
from uastpr.compare import he_experiment1
from uastpr.io import atomic_path, read_json, read_raster, script_logging

log = script_logging(snakemake)  # noqa: F821
i, o, p = snakemake.input, snakemake.output, snakemake.params  # noqa: F821
label = p.scenario["label"]
inds = {r: read_json(f) for r, f in zip(p.ratios, i.indicators)}
table, comparison = he_experiment1(inds, label)
for df, out in ((table, o.table), (comparison, o.comparison)):
    with atomic_path(out) as tmp:
        df.to_csv(tmp, index=False)
log.info("\n%s", table.to_string(index=False))
irs = {f"ω_r:ω_l = {r}": read_raster(f)[0] for r, f in zip(p.ratios, i.irs)}
grid = read_raster(i.irs[0])[1]
fr.ir_maps_by_variant(irs, grid, o.fig6, label=label, title="Annual IR per risk-weight ratio (He Fig 6)",
                      hub_xy=p.scenario["hub_xy"])
fr.tradeoff(table, o.fig7, label=label)
tables = {r: pd.read_parquet(f, columns=["weight", "cgrfh"]) for r, f in zip(p.ratios, i.tables)}
fr.cgrfh_histograms_by_variant(tables, o.figA1, label=label, title="CGRfh per risk-weight ratio (He Fig A1)")
