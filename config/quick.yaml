# A small, fast smoke run of the whole pipeline on the synthetic scenario (used by the
# tests): 20,000 Blom flights in 4 chunks, He paths with few runs.  Same model as the
# default; the indicators are noisy and the annual figures are for 20,000 flights only;
# He Experiment III sweeps two values of each parameter.
# Merged over config/config.yaml (the real default): the census and wind sources are the
# synthetic ones of config/synthetic.yaml, on its extent.
scenario:
  name: quick
  label: "synthetic (quick smoke run)"
  extent: [81000, 443000, 88000, 450000]
census:
  source: synthetic
wind:
  source: synthetic
demand:
  blom:
    n_flights: 20000
  he:
    sensitivity:
      failure_rate_per_h: [1.5e-3, 1.28e-6]
      cd_mean: [0.1, 1.3]
      frontal_area_m2: [0.1, 0.4]
      wind_speed_factor: [0.5, 1.5]
      fatality_a_j: [53, 253]
      fatality_b: [0.138, 0.938]
simulation:
  chunk_size_flights: 5000
  he_runs_per_second: 5
volume_aware:
  # a smaller search than the default's (2 extra candidate ratios, one price of the front): the
  # same study and properties in a fraction of the time
  extra_ratios: ["1:2", "2:1"]
  cgr_prices: [1000]
