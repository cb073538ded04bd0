"""The inputs: from the files a user brings to the arrays the model takes.

Census polygons and population rasters to persons per cell (:mod:`.census`,
:mod:`.census_raster`, :mod:`.census_sources`, :mod:`.dasymetric`, :mod:`.regrid`), land cover
and shelter (:mod:`.worldcover`, :mod:`.shelter`), wind records (:mod:`.wind`,
:mod:`.wind_sources`), the operator's routes and QGroundControl plans (:mod:`.routes_in`,
:mod:`.qgc_plan`) and the synthetic city and wind of the tests (:mod:`.synthetic`).  Each reader
refuses bad input with an error naming the file, row or key.  Uses the physics layer (grid,
random numbers, profiles) and nothing above it.
"""
