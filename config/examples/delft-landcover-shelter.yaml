# A shelter that depends on the ground (docs/model.md §5, "Shelter"): the real Delft default
# with P(S) per ESA WorldCover class of the shipped land cover instead of Blom's constant 0.9.
# P(S) goes onto the 5 m grid by exact area weights (results/delft-shelter/inputs/shelter.tif,
# rule rasterize_shelter); CGRf and FN take the exposed population, population × (1 − P(S));
# IR is for an unsheltered person (Blom) and is the default's.  Results go to results/delft-shelter/.
#   snakemake --cores 2 --configfile config/examples/delft-landcover-shelter.yaml
scenario:
  name: delft-shelter
  label: "real Delft, P(S) per WorldCover class: CBS buurten on WorldCover built-up, KNMI 344"
model:
  shelter:
    landcover:
      path: resources/delft/landcover/esa_worldcover_delft_28992_7m.tif  # null would take census.landcover_path
      classes:
        - {class: 10, probability: 0.5}   # tree cover: partial cover by canopy
        - {class: 20, probability: 0.5}   # shrubland: partial cover
        - {class: 30, probability: 0.0}   # grassland: open ground
        - {class: 40, probability: 0.0}   # cropland: open ground
        - {class: 50, probability: 0.9}   # built-up: Blom's 0.9, people mostly indoors
        - {class: 60, probability: 0.0}   # bare / sparse vegetation: open ground
        - {class: 70, probability: 0.0}   # snow and ice: open ground
        - {class: 80, probability: 1.0}   # permanent water: nobody there, so nobody exposed
        - {class: 90, probability: 0.0}   # herbaceous wetland: open ground
        - {class: 95, probability: 0.5}   # mangroves: partial cover by canopy
        - {class: 100, probability: 0.0}  # moss and lichen: open ground
      other: 0.0    # a class not listed: open ground
      outside: 0.9  # off the land cover (its nodata rim): Blom's constant, as without it
