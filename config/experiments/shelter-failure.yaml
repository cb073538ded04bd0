# A user sweep as a config file (README, "Your own sweep"): how do sheltering and a ten
# times more reliable UA change He's 1:1 scenario?  Every combination of the values below
# is one variant, in results/<scenario>/shelter-failure/<variant>/.  All four parameters
# reuse the stored crash runs of the base He simulation, so no descent is repeated.
#   snakemake --cores 2 experiment --configfile config/experiments/shelter-failure.yaml
experiment:
  name: shelter-failure
  description: shelter probability 0.80-0.95 at the base failure rate and one ten times lower
  vary:
    model.shelter: [0.80, 0.85, 0.90, 0.95]
    model.failure_rate_per_h: [3.42e-4, 3.42e-5]
