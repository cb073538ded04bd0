"""Rule summarize_experiment: one row per variant of a user experiment, and its summary figure."""

from uastpr import figures_risk as fr
from uastpr.experiment import summary_table
from uastpr.io import atomic_path, read_json, script_logging

log = script_logging(snakemake)  # noqa: F821
i, o, p = snakemake.input, snakemake.output, snakemake.params  # noqa: F821
table = summary_table(p.points, p.names, [read_json(f) for f in i.indicators], reused=p.reuse, label=p.label)
with atomic_path(o.table) as tmp:
    table.to_csv(tmp, index=False)
log.info("\n%s", table.to_string(index=False))
fr.experiment_summary(table, list(p.points[0]), o.figure, label=p.label, name=p.experiment["name"],
                      description=p.experiment["description"])
