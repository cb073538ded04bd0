"""Rule compare_blom: Blom 2021 headline numbers against this run (comparison.csv)."""

from uastpr.compare import blom_comparison
from uastpr.io import atomic_path, read_json, script_logging

log = script_logging(snakemake)  # noqa: F821
table = blom_comparison(read_json(snakemake.input.indicators), snakemake.params.label)  # noqa: F821
with atomic_path(snakemake.output[0]) as tmp:  # noqa: F821
    table.to_csv(tmp, index=False)
log.info("\n%s", table.to_string(index=False))
