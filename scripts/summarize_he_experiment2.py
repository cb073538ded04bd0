"""Rule summarize_he_experiment2: He 2022 Experiment II (flight volume) by rescaling one simulation."""

import pandas as pd
from uastpr import figures_risk as fr
from uastpr.compare import he_experiment2, he_experiment2_comparison
from uastpr.io import atomic_path, read_raster, script_logging
from uastpr.store import open_store

log = script_logging(snakemake)  # noqa: F821
i, o, p = snakemake.input, snakemake.output, snakemake.params  # noqa: F821
_, grid, _ = read_raster(i.population)
log1m = open_store(i.sim)["log1m_ir"][:]
table = pd.read_parquet(i.table)
volumes = p.he["volume_sweep_packages_per_person"]
sweep, irs = he_experiment2(log1m, table, grid, volumes, p.he["packages_per_person_per_year"], p.label)
for df, out in ((sweep, o.table), (he_experiment2_comparison(sweep, p.label), o.comparison)):
    with atomic_path(out) as tmp:
        df.to_csv(tmp, index=False)
log.info("\n%s", sweep.to_string(index=False))
fr.volume_sweep(sweep, irs, o.fig8a, o.fig8b, label=p.label)
base = p.he["packages_per_person_per_year"]
tables = {f"{v:g} packages/person/year": table.assign(weight=table["weight"] * v / base) for v in volumes}
fr.cgrfh_histograms_by_variant(tables, o.figA3, label=p.label, title="CGRfh per flight volume (He Fig A3)")
