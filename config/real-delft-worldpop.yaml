# Real Delft with a gridded population: the WorldPop raster of Delft (persons per 72.154 m cell
# on an arbitrary origin, already in EPSG:28992; resources/delft/PROVENANCE.md) regridded onto
# the 5 m analysis grid by exact area weights, and the raw KNMI station 344 Rotterdam record
# 2013-2018.  WorldPop is a modelled estimate clipped to the Delft boundary: no resident lies
# outside Delft.
seed: 20210526

scenario:
  name: real-delft-worldpop
  label: "real: WorldPop Delft, KNMI 344"
  hub_xy: [84500, 446500]
  service_radius_m: 2500
  extent: [80500, 442000, 88500, 451000]
  cell_size_m: 5
  square_side_m: 6600

census:
  source: raster
  path: resources/delft/population/worldpop_delft_28992_72m.tif
  raster_units: persons_per_cell

wind:
  source: knmi
  path: resources/delft/knmi/KNMI_344_hourly_2013-2018_DD_FH_raw.txt
  shear_exponent: 0.27
  cutoff_speed_ms: 10

demand:
  blom:
    # as config/real-delft.yaml: the paper's explicit N (Blom 2021 §6.1), not 13.1 x residents
    n_flights: 1582985
