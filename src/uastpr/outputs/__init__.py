"""The outputs: what other software and readers load.

Figures (:mod:`.figures`, :mod:`.figures_risk`, :mod:`.figures_routes`), the interactive map
(:mod:`.webmap`), SORA's volumes as KML (:mod:`.kml`), the routes as GeoJSON and
QGroundControl missions checked against PX4's and ArduPilot's rules (:mod:`.routes_io`) and
ASTM F3548 operational intents (:mod:`.intents`).  The top library layer: it may use every
layer below, and only the stages use it.
"""
