# The real Delft default (config/config.yaml: CBS buurten on WorldCover built-up, 2017 wijken
# around, KNMI 344) analysed in UTM zone 31N (EPSG:32631) instead of RD New: the hub is given
# in longitude/latitude (the RD hub 84500, 446500 transformed to WGS 84 by pyproj) and the
# extent is derived around it (max(2500, 3100, 6600/2) m + the 1200 m margin, snapped to the
# 5 m cells and the 25 m planning cells: a 9 km square). The census files and the land cover
# stay in RD and are reprojected onto the UTM grid; the wind directions are rotated by UTM
# 31N's meridian convergence at the hub (+1.07 degrees, against -0.81 in RD).
# Merged over config/config.yaml: hub_xy and extent are reset so that they are derived.
scenario:
  name: delft-utm
  label: "real Delft in UTM 31N: CBS buurten on WorldCover built-up, KNMI 344"
  crs: "EPSG:32631"
  hub_xy: null
  hub_lonlat: [4.360505175, 52.002392316]
  extent: null
  extent_margin_m: 1200
