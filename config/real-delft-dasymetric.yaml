# Real Delft with a dasymetric census: the 91 CBS buurten of Delft (2023 outlines, residents
# `inw_2017_est` = the 2023 buurt shares re-based on the 2017 wijk totals, 101,355 in all),
# each buurt's residents placed on the ESA WorldCover built-up cells (class 50) inside it, and
# the raw KNMI station 344 Rotterdam record 2013-2018 (resources/delft/PROVENANCE.md).
# Buurten only: the 2017 wijken of the neighbouring municipalities are not added, so no
# resident lies outside Delft (about 6,000 of them within 2.5 km of the hub).
seed: 20210526

scenario:
  name: real-delft-dasymetric
  label: "real: CBS buurten on WorldCover built-up, KNMI 344"
  hub_xy: [84500, 446500]
  service_radius_m: 2500
  extent: [80500, 442000, 88500, 451000]
  cell_size_m: 5
  square_side_m: 6600

census:
  source: dasymetric
  path: resources/delft/population/cbs_buurt_2023_delft.geojson
  column: inw_2017_est
  landcover_path: resources/delft/landcover/esa_worldcover_delft_28992_7m.tif
  landcover_weights: [{class: 50, weight: 1.0}]
  landcover_default_weight: 0

wind:
  source: knmi
  path: resources/delft/knmi/KNMI_344_hourly_2013-2018_DD_FH_raw.txt
  shear_exponent: 0.27
  cutoff_speed_ms: 10

demand:
  blom:
    n_flights: 1582985
