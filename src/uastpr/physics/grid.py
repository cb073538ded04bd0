"""The analysis grid: square cells in a projected CRS in metres (``scenario.crs``, default
EPSG:28992, RD New) aligned to multiples of the cell size; and the CRS helpers: checking a
CRS, hub longitude/latitude to grid coordinates, the derived extent, and the meridian
convergence (the angle between true and grid north) that rotates the wind into the grid.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
from affine import Affine

from .. import CRS

#: The default analysis CRS (RD New): the package's one constant.
DEFAULT_CRS = CRS


def crs_problem(value) -> str | None:
    """Why ``value`` cannot be the analysis CRS (None if it can): it must be a projected CRS
    (anything :meth:`pyproj.CRS.from_user_input` accepts) whose both axes are in metres."""
    from pyproj import CRS
    from pyproj.exceptions import CRSError

    try:
        crs = CRS.from_user_input(value)
    except CRSError as exc:
        return f"'{value}' is not a CRS pyproj knows ({exc})"
    if crs.is_geographic:
        return (f"'{value}' ({crs.name}) is a geographic CRS in degrees; expected a projected CRS in metres, "
                "e.g. EPSG:28992 (RD New) or the UTM zone of the hub (EPSG:326zz north, 327zz south); "
                "give the hub in degrees as scenario.hub_lonlat instead")
    if not crs.is_projected:
        return f"'{value}' ({crs.name}) is not a projected CRS; expected a projected CRS in metres"
    units = {a.unit_name for a in crs.axis_info[:2]}
    if units != {"metre"}:
        return (f"'{value}' ({crs.name}) has axes in {', '.join(sorted(units))}; expected a projected CRS "
                "whose axes are in metres")
    return None


def normalize_crs(value) -> str:
    """The analysis CRS as a string: 'AUTH:CODE' when it has one (e.g. 'EPSG:32631'), else WKT.
    Raises ValueError (with :func:`crs_problem`'s reason) for a CRS that cannot be the analysis CRS."""
    from pyproj import CRS

    problem = crs_problem(value)
    if problem:
        raise ValueError(problem)
    crs = CRS.from_user_input(value)
    auth = crs.to_authority(min_confidence=100)
    return f"{auth[0]}:{auth[1]}" if auth else crs.to_wkt()


def crs_label(crs) -> str:
    """A short name of a CRS for axis labels: 'EPSG:32631', else its name."""
    from pyproj import CRS

    c = CRS.from_user_input(crs)
    auth = c.to_authority(min_confidence=100)
    return f"{auth[0]}:{auth[1]}" if auth else c.name


def outside_area_of_use(crs, x: float, y: float, tol_deg: float = 0.1) -> str | None:
    """Where (lon, lat) the point (x, y) of ``crs`` lies, if it lies outside the CRS's area of use
    (by more than ``tol_deg``), e.g. RD coordinates given in a UTM CRS; None when inside or when
    the CRS states no area of use."""
    from pyproj import CRS

    area = CRS.from_user_input(crs).area_of_use
    if area is None:
        return None
    lon, lat = xy_to_lonlat(crs, x, y)
    if not (math.isfinite(lon) and math.isfinite(lat)):
        return "not a point on the Earth"
    if (area.west - tol_deg <= lon <= area.east + tol_deg) and (area.south - tol_deg <= lat <= area.north + tol_deg):
        return None
    return (f"at longitude {lon:.3f}, latitude {lat:.3f}, outside the area of use of {crs} ({area.name}: "
            f"longitude {area.west:g} to {area.east:g}, latitude {area.south:g} to {area.north:g})")


def lonlat_to_xy(crs, lon: float, lat: float) -> tuple[float, float]:
    """(x, y) in ``crs`` (m) of a WGS 84 longitude/latitude (degrees)."""
    x, y = _transformer("EPSG:4326", crs).transform(float(lon), float(lat))
    return float(x), float(y)


def lonlat_transformer(crs):
    """The pyproj Transformer from ``crs`` to WGS 84 longitude, latitude (degrees; arrays too)."""
    return _transformer(crs, "EPSG:4326")


@functools.lru_cache(maxsize=16)
def _transformer(src, dst):
    """One pyproj Transformer per (source, target) CRS a process (making one costs 20–30 ms; a
    route export makes hundreds of plans); ``src``, ``dst``: CRS strings or pyproj CRS objects."""
    from pyproj import Transformer

    return Transformer.from_crs(src, dst, always_xy=True)


def xy_to_lonlat(crs, x: float, y: float) -> tuple[float, float]:
    """WGS 84 (lon, lat) in degrees of a point (x, y) of ``crs``."""
    lon, lat = lonlat_transformer(crs).transform(float(x), float(y))
    return float(lon), float(lat)


def meridian_convergence_deg(crs, x: float, y: float) -> float:
    """Meridian convergence γ (degrees) of ``crs`` at the point (x, y): the angle from true north
    to grid north, positive clockwise (grid north east of true north; PROJ's sign).

    A direction with azimuth α from true north has the grid bearing α − γ (clockwise from grid
    north): true north itself points along the grid bearing −γ.  γ ≈ (λ − λ₀) sin φ for a
    transverse Mercator: +1.07° at Delft in UTM 31N, −0.81° in RD New (docs/model.md §0).
    PROJ's value for the CRS's own datum (Bessel for RD); the meridians of WGS 84 differ from
    Bessel's by the datum's rotation, about 0.0005° at Delft.
    """
    from pyproj import CRS, Proj, Transformer

    c = CRS.from_user_input(crs)
    lon, lat = Transformer.from_crs(c, c.geodetic_crs, always_xy=True).transform(float(x), float(y))
    return float(Proj(c).get_factors(lon, lat).meridian_convergence)


def snap_unit(*lengths_m: float) -> float:
    """The least common multiple (m) of the given lengths (cell sizes): extents snapped to its
    multiples are multiples of each."""
    fr = [Fraction(str(float(v))).limit_denominator(10**6) for v in lengths_m]
    num = fr[0].numerator
    den = fr[0].denominator
    for f in fr[1:]:
        num = num * f.numerator // math.gcd(num, f.numerator)
        den = math.gcd(den, f.denominator)
    return num / den


def derived_extent(hub_xy, reach_m: float, unit_m: float) -> list[float]:
    """[xmin, ymin, xmax, ymax]: the square of half side ``reach_m`` around the hub, snapped
    outward to multiples of ``unit_m``."""
    hx, hy = (float(v) for v in hub_xy)
    return [math.floor((hx - reach_m) / unit_m) * unit_m, math.floor((hy - reach_m) / unit_m) * unit_m,
            math.ceil((hx + reach_m) / unit_m) * unit_m, math.ceil((hy + reach_m) / unit_m) * unit_m]


@dataclass(frozen=True)
class Grid:
    """A north-up raster grid. Row 0 is the northern edge (GeoTIFF convention).

    ``xmin, ymin, xmax, ymax`` are cell edges in metres of ``crs`` (the analysis CRS, a
    string from :func:`normalize_crs`; default EPSG:28992) and must be multiples of ``cell``;
    ``cell`` is the side of a square cell in metres.  Every raster, GeoPackage and Zarr
    output written on the grid carries ``crs``.
    """

    xmin: float
    ymin: float
    xmax: float
    ymax: float
    cell: float
    crs: str = DEFAULT_CRS

    def __post_init__(self):
        if self.cell <= 0:
            raise ValueError(f"cell size must be > 0 m, got {self.cell}")
        if not (self.xmax > self.xmin and self.ymax > self.ymin):
            raise ValueError(f"empty extent {self.bounds}")
        for name in ("xmin", "ymin", "xmax", "ymax"):
            v = getattr(self, name) / self.cell
            if abs(v - round(v)) > 1e-9:
                raise ValueError(
                    f"extent {name}={getattr(self, name)} is not a multiple of the cell size {self.cell} m"
                )

    def with_cell(self, cell: float) -> Grid:
        """The same extent and CRS with another cell size."""
        return Grid(self.xmin, self.ymin, self.xmax, self.ymax, float(cell), self.crs)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        return (self.xmin, self.ymin, self.xmax, self.ymax)

    @property
    def ncols(self) -> int:
        return int(round((self.xmax - self.xmin) / self.cell))

    @property
    def nrows(self) -> int:
        return int(round((self.ymax - self.ymin) / self.cell))

    @property
    def shape(self) -> tuple[int, int]:
        return (self.nrows, self.ncols)

    @property
    def cell_area(self) -> float:
        return self.cell * self.cell

    @property
    def transform(self) -> Affine:
        return Affine(self.cell, 0.0, self.xmin, 0.0, -self.cell, self.ymax)

    def x_centres(self) -> np.ndarray:
        return self.xmin + (np.arange(self.ncols) + 0.5) * self.cell

    def y_centres(self) -> np.ndarray:
        """Cell-centre y of each row, north to south."""
        return self.ymax - (np.arange(self.nrows) + 0.5) * self.cell

    def rowcol(self, x, y):
        """Row and column of the cells holding points (x, y); -1 where outside."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        col = np.floor((x - self.xmin) / self.cell).astype(np.int64)
        row = np.floor((self.ymax - y) / self.cell).astype(np.int64)
        inside = (col >= 0) & (col < self.ncols) & (row >= 0) & (row < self.nrows)
        return np.where(inside, row, -1), np.where(inside, col, -1)

    def contains(self, x: float, y: float) -> bool:
        return self.xmin <= x < self.xmax and self.ymin <= y < self.ymax

    def distance_from(self, x0: float, y0: float) -> np.ndarray:
        """Distance (m) of every cell centre from (x0, y0), shape ``self.shape``."""
        xx = self.x_centres()[None, :] - x0
        yy = self.y_centres()[:, None] - y0
        return np.hypot(xx, yy)

    def distance_from_hubs(self, hubs) -> np.ndarray:
        """Distance (m) of every cell centre from the nearest of ``hubs`` (:func:`hubs_array`)."""
        h = hubs_array(hubs)
        d = self.distance_from(h[0, 0], h[0, 1])
        for x0, y0 in h[1:]:
            np.minimum(d, self.distance_from(x0, y0), out=d)
        return d


def hubs_array(hubs) -> np.ndarray:
    """Hub coordinates as an (n, 2) float array (m): one hub ``(x, y)`` or several ``[(x, y), …]``."""
    h = np.asarray(hubs, dtype=np.float64)
    if h.shape == (2,):
        h = h[None, :]
    if h.ndim != 2 or h.shape[1] != 2 or h.shape[0] == 0 or not np.all(np.isfinite(h)):
        raise ValueError(f"hubs must be (x, y) or a non-empty list of (x, y) in m, got {hubs!r}")
    return h


def nearest_hub(hubs, x, y) -> tuple[np.ndarray, np.ndarray]:
    """The index of the nearest of ``hubs`` to each point (x, y) (the first on a tie) and its
    distance (m); with one hub, index 0 and ``hypot(x − hx, y − hy)``."""
    h = hubs_array(hubs)
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    best = np.hypot(x - h[0, 0], y - h[0, 1])
    index = np.zeros(best.shape, dtype=np.int8)
    for k in range(1, h.shape[0]):
        d = np.hypot(x - h[k, 0], y - h[k, 1])
        closer = d < best
        index[closer] = k
        best = np.where(closer, d, best)
    return index, best
