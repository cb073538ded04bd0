"""The analysis grid: square cells in EPSG:28992 aligned to multiples of the cell size."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from affine import Affine


@dataclass(frozen=True)
class Grid:
    """A north-up raster grid. Row 0 is the northern edge (GeoTIFF convention).

    ``xmin, ymin, xmax, ymax`` are cell edges in metres (EPSG:28992) and must be
    multiples of ``cell``; ``cell`` is the side of a square cell in metres.
    """

    xmin: float
    ymin: float
    xmax: float
    ymax: float
    cell: float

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

    @classmethod
    def from_config(cls, scenario: dict) -> Grid:
        xmin, ymin, xmax, ymax = scenario["extent"]
        return cls(float(xmin), float(ymin), float(xmax), float(ymax), float(scenario["cell_size_m"]))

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
