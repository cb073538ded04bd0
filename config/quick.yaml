# A small, fast smoke run of the whole pipeline on the synthetic scenario (used by the
# tests): 20,000 Blom flights in 4 chunks, He paths with few runs.  Same model as the
# default; the indicators are noisy and the annual figures are for 20,000 flights only.
scenario:
  name: quick
  label: "synthetic (quick smoke run)"
demand:
  blom:
    n_flights: 20000
simulation:
  chunk_size_flights: 5000
  he_runs_per_second: 5
