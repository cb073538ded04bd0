# The real Delft inputs shipped in resources/delft (see resources/delft/PROVENANCE.md): CBS
# Wijk- en Buurtkaart 2017 wijk populations on the 2016 generalised outlines, and the raw KNMI
# station 344 Rotterdam hourly record 2013-2018.
seed: 20210526

scenario:
  name: real-delft
  label: "real: CBS 2017 wijken, KNMI 344"
  hub_xy: [84500, 446500]          # in wijk 27 Schieweg (industrial)
  service_radius_m: 2500
  extent: [80500, 442000, 88500, 451000]   # covers all 13 Delft wijken and the He square
  cell_size_m: 5
  square_side_m: 6600

census:
  source: cbs_polygons
  path: resources/delft/population/cbs_wijk_2017_attrs_on_2016_generalized_geom_delft_region.geojson
  column: AANT_INW

wind:
  source: knmi
  path: resources/delft/knmi/KNMI_344_hourly_2013-2018_DD_FH_raw.txt
  shear_exponent: 0.27
  cutoff_speed_ms: 10

demand:
  blom:
    # The coarse 2017 wijk census gives ~100,800 residents within 2.5 km, not the paper's
    # 120,838 (Blom 2021 §6.1), so the paper's explicit N is used instead of 13.1 x residents.
    n_flights: 1582985
