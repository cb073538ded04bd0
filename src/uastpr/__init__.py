"""uastpr: third-party ground risk of UAS operations (Blom et al. 2021; He et al. 2022).

All logic of the Snakemake workflow lives in this package; the workflow's scripts are
thin glue around it.  Coordinates are metres of the analysis CRS (``scenario.crs``, carried
by :class:`uastpr.physics.grid.Grid`); :data:`CRS` is its default, EPSG:28992 (RD New).
"""

__version__ = "0.1.0"

CRS = "EPSG:28992"
