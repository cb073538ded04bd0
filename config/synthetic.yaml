# The synthetic scenario (wave 1's default): a Delft-like city and wind climate that the
# pipeline generates itself (written as a CBS-style 100 m grid GeoPackage and a KNMI-format
# hourly file, so the real ingestion code reads them), calibrated to Blom's 120,838 residents
# within 2.5 km and He's ~130,000 in the 6.6 km square.  Labelled "synthetic" everywhere.
#   snakemake --cores 2 --configfile config/synthetic.yaml
# It is merged over config/config.yaml (the real default); naming other census and wind
# sources starts those sections afresh (the default's file keys are dropped).
seed: 20210526

scenario:
  name: synthetic-delft
  label: synthetic
  hub_xy: [84500, 446500]          # EPSG:28992 m, an industrial zone
  service_radius_m: 2500           # Blom 2021
  extent: [81000, 443000, 88000, 450000]
  cell_size_m: 5
  square_side_m: 6600              # He 2022 analysis square

census:
  source: synthetic
  synthetic:
    residents_in_radius: 120838    # Blom 2021 §5.1
    residents_in_square: 130000    # He 2022 §3.1
    grid_cell_m: 100

wind:
  source: synthetic
  shear_exponent: 0.27
  cutoff_speed_ms: 10
  synthetic:
    first_year: 2013
    last_year: 2018
    weibull_k: 1.86
    weibull_c_ms: 4.9
    sector_shares: [0.063, 0.061, 0.081, 0.068, 0.038, 0.061, 0.126, 0.135, 0.142, 0.107, 0.058, 0.060]
    calm_share: 0.016

model:
  failure_rate_per_h: 3.42e-4
  runs_per_second: 1.0
  nav_sigma_h_m: 3.68
  nav_sigma_v_m: 7.65
  vel_sigma_h_ms: 2.0
  vel_sigma_v_ms: 2.0
  cd_mean: 0.7
  cd_sd: 0.2
  cd_min: 0.05
  fatality_a_j: 101.6
  fatality_b: 0.538
  shelter: 0.9

demand:
  blom:
    parcels_per_person_per_year: 13.1
    # Blom's N. 13.1 x the 120,838 calibrated residents gives 1,582,978; the paper's
    # 1,582,985 is used so that the experiment reproduces its flight count exactly.
    n_flights: 1582985
    payload_min_kg: 0.1
    payload_max_kg: 2.2
  he:
    service_radius_m: 3100
    od_cell_m: 500
    density_threshold_per_km2: 2000
    packages_per_person_per_year: 1.0
