#!/usr/bin/env bash
# Set up .venv/ (first time) and run the workflow: `bash tools/run.sh` runs the
# default target with 2 cores; extra arguments go to snakemake unchanged.
source "$(dirname "${BASH_SOURCE[0]}")/venv.sh"
cd "$repo"
if [[ $# -eq 0 ]]; then set -- --cores 2; fi
exec snakemake "$@"
