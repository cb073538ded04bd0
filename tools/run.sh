#!/usr/bin/env bash
# Set up .venv/ (first time) and run the workflow: `bash tools/run.sh` runs the
# default target with 2 cores; extra arguments go to snakemake unchanged.
source "$(dirname "${BASH_SOURCE[0]}")/venv.sh"
cd "$repo"
if [[ $# -eq 0 ]]; then set -- --cores 2; fi
# Snakemake 9 reports a YAML error in a --configfile without its file or line: check the
# YAML of the config files first (uastpr.config.main), naming file, line and column.
python -m uastpr.config "$@" || exit 1
exec snakemake "$@"
