# Worked example (README, "Your own routes"): the real Delft default with a second hub and the
# operator's own six routes (config/examples/delft-routes.geojson, WGS 84 LineStrings drawn for
# this example; coordinates rounded to 1e-7 degrees, about 1 cm). Each route starts at its hub
# (the first vertex, within operation.routes.hub_snap_m of it) and is flown as a delivery round
# trip; flights per year, UA type and optional payload and cruise height are the features'
# properties. The hubs are also the demand's: Blom's destinations and He's OD pairs are flown
# from their nearest hub. Results go to results/delft-operator/.
#   snakemake --cores 2 operation --configfile config/examples/delft-operator.yaml   (the routes only)
#   snakemake --cores 2 --configfile config/examples/delft-operator.yaml             (everything)
scenario:
  # 1 km further south and 0.5 km further east than the default, so that He's 3.1 km disc
  # around the campus hub fits
  extent: [80500, 441000, 89000, 451000]
  name: delft-operator
  label: "real Delft, two hubs: CBS buurten on WorldCover built-up, KNMI 344"
operation:
  hubs:
    - {name: centrum, xy: [84500, 446500]}
    - {name: campus, lonlat: [4.37691, 51.98546]}  # TU Delft campus (RD 85600, 444600)
  routes:
    path: config/examples/delft-routes.geojson
