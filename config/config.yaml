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

# The mitigations study (snakemake --cores 2 mitigations; README "Mitigations"): ballistic only,
# a parachute on every UA (deployment failure 0.05, a canopy sized for a 5 m/s sink at the type's
# full mass, deployed 0.5 s after the failure), and the same with shelter from the land cover.
# The parachute parameters and their sources: docs/model.md §4.4 and §11.
mitigations:
  variants:
    ballistic: {}
    parachute:
      ua_types: &parachutes
        small:
          descent_modes: {parachute: 1.0}
          parachute: {canopy_cd_area_m2: 2.37, deploy_delay_s: 0.5, inflation_s: 1.0,
                      failure_probability: 0.05, min_height_m: 20}
        large:
          descent_modes: {parachute: 1.0}
          parachute: {canopy_cd_area_m2: 5.77, deploy_delay_s: 0.5, inflation_s: 1.5,
                      failure_probability: 0.05, min_height_m: 30}
    parachute-landcover:
      ua_types: *parachutes
      # P(S) per ESA WorldCover class (docs/model.md §5; config/examples/delft-landcover-shelter.yaml)
      model:
        shelter:
          landcover:
            path: resources/delft/landcover/esa_worldcover_delft_28992_7m.tif
            classes:
              - {class: 10, probability: 0.5}   # tree cover: partial cover by canopy
              - {class: 20, probability: 0.5}   # shrubland: partial cover
              - {class: 30, probability: 0.0}   # grassland: open ground
              - {class: 40, probability: 0.0}   # cropland: open ground
              - {class: 50, probability: 0.9}   # built-up: Blom's 0.9, people mostly indoors
              - {class: 60, probability: 0.0}   # bare / sparse vegetation: open ground
              - {class: 80, probability: 1.0}   # permanent water: nobody there, nobody exposed
              - {class: 90, probability: 0.0}   # herbaceous wetland: open ground
            other: 0.0    # a class not listed: open ground
            outside: 0.9  # off the land cover (Delft only): Blom's constant
  he_ratio: "1:1"
