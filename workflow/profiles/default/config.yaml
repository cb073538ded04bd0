# Workflow profile for local runs, safe on any machine:
#
#   snakemake --workflow-profile workflow/profiles/default
#
# (Snakemake picks up `profiles/default/` next to the Snakefile by itself; this one, under
# workflow/, is named explicitly.)  Command-line options override every key, e.g.
# `--cores 8`.  For a cluster use workflow/profiles/slurm instead.
# two cores: the documented machine; more with --cores N (or --cores all)
cores: 2
printshellcmds: true
show-failed-logs: true
# never silently redo a job that was interrupted: Snakemake stops and names the
# incomplete files (rerun with --rerun-incomplete, or delete them)
rerun-incomplete: false
keep-going: false
