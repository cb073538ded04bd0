# Default scenario: real Delft from open data shipped in resources/delft/ (PROVENANCE.md).
# The census is the 91 CBS buurten of Delft (2023 outlines, residents `inw_2017_est` = the
# 2023 buurt shares re-based on the 2017 wijk totals, 101,355 in all), each buurt's residents
# placed on the ESA WorldCover built-up cells (class 50) inside it; around Delft,
# census.supplement_path adds the 2017 wijken of the neighbouring municipalities (the 13 Delft
# wijken, whose representative points lie inside the buurten, are dropped; the others are
# clipped to outside the buurten). The land cover is clipped to Delft, so their residents are
# spread uniformly where it does not cover them (the log names them). The wind is the raw
# KNMI station 344 Rotterdam hourly record 2013-2018.
# Every key is documented in config/README.md; omitted keys take the schema default.
# Other shipped scenarios are --configfile overlays merged over this file: synthetic.yaml,
# real-delft.yaml (2017 wijken), real-delft-worldpop.yaml, quick.yaml (a synthetic smoke run).
seed: 20210526

scenario:
  name: delft
  label: "real Delft: CBS buurten on WorldCover built-up, KNMI 344"
  hub_xy: [84500, 446500]
  service_radius_m: 2500
  extent: [80500, 442000, 88500, 451000]
  cell_size_m: 5
  square_side_m: 6600

census:
  source: dasymetric
  path: resources/delft/population/cbs_buurt_2023_delft.geojson
  column: inw_2017_est
  supplement_path: resources/delft/population/cbs_wijk_2017_attrs_on_2016_generalized_geom_delft_region.geojson
  supplement_column: AANT_INW
  landcover_path: resources/delft/landcover/esa_worldcover_delft_28992_7m.tif
  landcover_weights: [{class: 50, weight: 1.0}]

wind:
  source: knmi
  path: resources/delft/knmi/KNMI_344_hourly_2013-2018_DD_FH_raw.txt
  shear_exponent: 0.27
  cutoff_speed_ms: 10

demand:
  blom:
    # Blom's N (1,582,985 = 13.1 parcels x the paper's 120,838 residents, §5.2): the census has
    # ~99,600 residents within 2.5 km of the hub, so 13.1 x residents would fly 18 % fewer
    # flights than the paper; the paper's explicit N keeps its demand.
    n_flights: 1582985
