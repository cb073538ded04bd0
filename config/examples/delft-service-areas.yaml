# Service areas instead of service discs (README, "Your own routes"): the real Delft default with
# the two hubs of delft-operator.yaml, each serving a rectangle drawn for this example
# (config/examples/delft-service-areas.geojson, WGS 84): the centrum hub the north, the campus
# hub the south. Blom's 1,582,985 destinations are drawn from the residents of both areas and
# flown from their area's hub; He's OD cells are served by the area holding their centre.
# Results go to results/delft-areas/.
#   snakemake --cores 2 --configfile config/examples/delft-service-areas.yaml
scenario:
  # 1 km further south and 0.5 km further east than the default, so that He's 3.1 km disc
  # around the campus hub fits
  extent: [80500, 441000, 89000, 451000]
  name: delft-areas
  label: "real Delft, two hubs with service areas: CBS buurten on WorldCover built-up, KNMI 344"
operation:
  hubs:
    - {name: centrum, xy: [84500, 446500]}
    - {name: campus, lonlat: [4.37691, 51.98546]}  # TU Delft campus (RD 85600, 444600)
  service_areas:
    path: config/examples/delft-service-areas.geojson
