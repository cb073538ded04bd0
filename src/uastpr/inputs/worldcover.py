"""ESA WorldCover 2021 land-cover class codes the pipeline gives a meaning of its own (the
dasymetric census, the land-cover shelter, the map's water). The product's classes: 10 tree
cover, 20 shrubland, 30 grassland, 40 cropland, 50 built-up, 60 bare / sparse vegetation,
70 snow and ice, 80 permanent water bodies, 90 herbaceous wetland, 95 mangroves, 100 moss and
lichen.
"""

#: Permanent water bodies: nobody lives there (always weight 0 in the dasymetric census).
WATER_CLASS = 80
#: Built-up: where the default dasymetric census puts the residents.
BUILT_UP_CLASS = 50
