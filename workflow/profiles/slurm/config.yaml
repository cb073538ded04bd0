# Workflow profile for a SLURM cluster (snakemake-executor-plugin-slurm):
#
#   snakemake --workflow-profile workflow/profiles/slurm \
#       --default-resources slurm_partition=<partition> slurm_account=<account>
#
# Nothing site-specific is set here.  Partition and account (and anything else of your
# site: qos, constraint, a status command) come from your own profile or the command line
# (README.md, "Running on a SLURM cluster").  This profile deliberately sets no
# `default-resources:`: a workflow profile's top-level key replaces the same key of every
# `--profile`, so defining it here would silently discard the partition and account of a
# site profile.  The resources of each job come from the rules instead (threads, mem_mb
# and runtime per rule, scaled with the scenario where they grow with it); a rule without
# them gets Snakemake's cluster defaults (mem_mb = 2 x input size, 1000..8000 MB; one CPU
# per thread) and the partition's default time limit.
executor: slurm
# at most this many jobs queued or running at once
jobs: 100
# light rules (plots, tables, the report; `localrule: True`) run on the submitting host
local-cores: 2
# a network file system may show a job's outputs a while after the job ends
latency-wait: 60
# a failed job is resubmitted once; rules scale mem_mb and runtime with `attempt`
retries: 1
# a job killed by SLURM (time limit, node failure) leaves incomplete outputs: redo them
rerun-incomplete: true
printshellcmds: true
show-failed-logs: true
# be gentle with the controller
max-jobs-per-second: 5
max-status-checks-per-second: 1
