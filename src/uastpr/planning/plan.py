"""Risk-aware nominal paths from one hub (He et al. 2022, §2.2 eq. 7 and §3.2).

A path from the hub to a destination minimises

    g = ω_r · risk + ω_l · length                                   (He eq. 7)

on a planning grid (default 50 m cells) to which the 5 m population is aggregated.

Units and normalisation
-----------------------
* ``density`` ρ is persons/km² per planning cell (block sums of the 5 m population).
* ``risk_integral`` of a path is ∫ ρ ds with ρ in persons/km² and s in km, i.e.
  **persons/km**: multiplied by a swath width in km it gives the persons overflown.  It is the
  continuous form of He's "population density summed along the path".
* The ratio ``ω_r:ω_l`` is made city-independent by dividing the density by a reference
  density ρ_ref and the weights by their sum.  The cost per metre of path is

      c(cell) = w_r · ρ(cell) / ρ_ref + w_l,     w_r = ω_r/(ω_r+ω_l),  w_l = ω_l/(ω_r+ω_l),

  so ``g`` is in metres: a path's length plus its risk expressed as "metres flown over a
  cell of reference density".  ρ_ref is the mean density of the planning cells whose centre
  lies inside the service area (:func:`reference_density`).  With this choice a ratio 1:1
  always means "one metre over an average inhabited cell of the service area is as bad as
  one extra metre of flight", whatever the city's size or total population; scaling the
  population by any factor leaves every path unchanged.  The mean (not the median) is used
  because it is positive wherever anyone lives in the service area and does not collapse to
  zero in a sparsely built area; the service area (not the analysis rectangle) is used
  because that is where the flights are, so empty margins of the raster do not change it.
* A vanishing length weight: ``w_l`` is at least ``LENGTH_WEIGHT_FLOOR · w_r`` (1e-6), so
  ratio 1:0 still prefers the shorter of two equally risky paths and does not wander through
  zero-density cells.  Ratios with ``ω_r = 0`` (0:1) give the straight segment hub →
  destination.

Search and paths
----------------
One single-source search per ratio, :class:`skimage.graph.MCP_Geometric`, 8-connected, with
cell costs ``c`` and steps in metres.  Its move cost ``½(c_a + c_b)·|step|`` is the exact line
integral of ``c`` along the segment joining the two cell centres (axial and diagonal steps
both spend half their length in each cell), so the cumulative cost equals the integral of
the cost raster along the cell-centre polyline.  (A 16-neighbour stencil was not used: a
knight move crosses four cells, and ``MCP_Geometric`` charges it only for its two end cells,
so the search would no longer minimise the cost of the path actually flown.)

The search's traceback array is turned into a predecessor array once, and the cell chains of
all distinct destination cells are extracted from that tree together (:func:`cell_paths`),
so 1.6 million destinations cost one search.  A destination's polyline is the chain with its
first cell centre replaced by the hub point and its last cell centre replaced by the
destination point.  All destinations in one cell share the chain up to the cell before
their own; that shared part (the *prefix*, starting at the hub point) is stored once and
each destination only adds its own point.  Each destination finally flies the cheaper, by
the exact cost g of the flown polyline, of its searched path and the straight segment (the
8-connected raster cannot draw a straight line, which matters where density is uniform);
:func:`plan_sweep` extends that choice to all the sweep's paths, which makes the ratio sweep
consistent destination by destination.

Waypoints: points interior to a straight run of equal grid steps are dropped (this does not
change the geometry); then the prefix is simplified with Douglas–Peucker (tolerance
``simplify_tol_cells`` planning cells), and the simplification is kept only where the
prefix's cost, recomputed as the exact line integral of the cost raster, changes by at most
``max_cost_change`` (1 %); otherwise the tolerance is halved, and after
``_SIMPLIFY_TRIES`` tries the unsimplified prefix is kept.  As the destination's own last
segment is the same with and without simplification, its whole path cost changes by at
most 1 % too.

Line integrals (cost, risk) over a polyline are exact, up to rounding, for the piecewise
constant raster: each segment is cut where it crosses cell edges (:func:`line_integrals`).  A segment lying on
a cell edge takes the cell south/east of it, as :meth:`uastpr.physics.grid.Grid.rowcol` does.
"""

from __future__ import annotations

import logging
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely

from ..physics.grid import Grid

log = logging.getLogger(__name__)

#: The ratios of He et al. (2022) Experiment I, ω_r:ω_l.
HE_RATIOS = ("0:1", "1:4", "1:1", "4:1", "1:0")

#: Smallest length weight relative to the risk weight (makes 1:0 well posed).
LENGTH_WEIGHT_FLOOR = 1e-6

#: Douglas–Peucker tries per prefix (tolerance halved each time) before keeping it as is.
_SIMPLIFY_TRIES = 4

#: Upper bound on edge crossings handled at once by the segment integrator (memory).
_CHUNK_CROSSINGS = 4_000_000

_RATIO_RE = re.compile(r"^\s*([^:\s]+)\s*:\s*([^:\s]+)\s*$")


# --------------------------------------------------------------------------- ratios


def parse_ratio(ratio) -> tuple[float, float]:
    """``(ω_r, ω_l)`` from a pair like ``(1, 4)`` or a string like ``"1:4"``.

    Raises ValueError, naming the ratio, for a malformed, non-finite or negative ratio and
    for 0:0.
    """
    if isinstance(ratio, str):
        m = _RATIO_RE.match(ratio)
        if m is None:
            raise ValueError(f"risk weight ratio {ratio!r} is not of the form 'ω_r:ω_l', e.g. '1:4'")
        parts = m.groups()
    else:
        parts = tuple(ratio)
        if len(parts) != 2:
            raise ValueError(f"risk weight ratio {ratio!r} must have two weights (ω_r, ω_l)")
    try:
        w_r, w_l = (float(p) for p in parts)
    except (TypeError, ValueError):
        raise ValueError(f"risk weight ratio {ratio!r} has a weight that is not a number") from None
    if not (math.isfinite(w_r) and math.isfinite(w_l)):
        raise ValueError(f"risk weight ratio {ratio!r} has a non-finite weight")
    if w_r < 0 or w_l < 0:
        raise ValueError(f"risk weight ratio {ratio!r} has a negative weight")
    if w_r == 0 and w_l == 0:
        raise ValueError(f"risk weight ratio {ratio!r} is 0:0; at least one weight must be > 0")
    return w_r, w_l


def ratio_label(ratio) -> str:
    """The canonical string of a ratio, e.g. ``(1, 4.0)`` → ``"1:4"``."""
    w_r, w_l = parse_ratio(ratio)
    return f"{w_r:g}:{w_l:g}"


def ratio_tag(ratio) -> str:
    """The path-safe form of a ratio in file and directory names: ``"1:4"`` → ``"1-4"``."""
    return str(ratio).replace(":", "-")


def ratio_from_tag(tag: str) -> str:
    """The ratio of a :func:`ratio_tag`: ``"1-4"`` → ``"1:4"``."""
    return tag.replace("-", ":")


def normalised_weights(ratio) -> tuple[float, float]:
    """``(w_r, w_l)`` with ``w_l ≥ LENGTH_WEIGHT_FLOOR · w_r``, scaled to ``w_r + w_l = 1``."""
    w_r, w_l = parse_ratio(ratio)
    w_l = max(w_l, LENGTH_WEIGHT_FLOOR * w_r)
    total = w_r + w_l
    return w_r / total, w_l / total


# --------------------------------------------------------------------------- planning grid


def aggregate_population(population: np.ndarray, grid: Grid, cell_m: float = 50.0) -> tuple[np.ndarray, Grid]:
    """Block-sum persons per cell on ``grid`` to ``cell_m`` cells; returns (density, planning grid).

    ``density`` is persons/km² of each planning cell (float64, north-up like ``grid``).
    ``cell_m`` must be a whole multiple of ``grid.cell`` and divide the extent.
    """
    population = np.asarray(population, dtype=float)
    if population.shape != grid.shape:
        raise ValueError(f"population shape {population.shape} does not match the grid {grid.shape}")
    if not np.all(np.isfinite(population)) or population.min(initial=0.0) < 0:
        raise ValueError("population must be finite and non-negative (persons per cell)")
    factor = cell_m / grid.cell
    k = int(round(factor))
    if k < 1 or abs(factor - k) > 1e-9 or grid.nrows % k or grid.ncols % k:
        raise ValueError(
            f"planning cell {cell_m} m does not divide the {grid.cell} m grid of "
            f"{grid.ncols}×{grid.nrows} cells (extent {grid.bounds}) into whole blocks"
        )
    try:
        pgrid = grid.with_cell(cell_m)
    except ValueError as err:
        raise ValueError(f"planning cell {cell_m} m does not divide the extent {grid.bounds}: {err}") from None
    sums = population.reshape(pgrid.nrows, k, pgrid.ncols, k).sum(axis=(1, 3))
    return sums / (pgrid.cell_area / 1e6), pgrid


def reference_density(density: np.ndarray, pgrid: Grid, hub_xy, service_radius_m: float | None = None,
                      inside: np.ndarray | None = None) -> float:
    """ρ_ref (persons/km²): mean density of the cells whose centre is within the service radius
    of the hub (or of any of several hubs, ``hub_xy`` a list of (x, y)), or of the planning cells
    ``inside`` (a boolean grid: the service areas).

    ``service_radius_m=None`` takes every cell of the grid.
    """
    density = np.asarray(density, dtype=float)
    if inside is not None:
        inside = np.asarray(inside, dtype=bool)
    elif service_radius_m is None:
        inside = np.ones(pgrid.shape, dtype=bool)
    else:
        inside = pgrid.distance_from_hubs(hub_xy) <= service_radius_m
    if not inside.any():
        raise ValueError(f"no planning cell centre lies within {service_radius_m} m of the hub "
                         f"{np.asarray(hub_xy).tolist()}")
    rho_ref = float(density[inside].mean())
    if not rho_ref > 0:
        raise ValueError("the service area holds no population: the risk weight cannot be normalised")
    return rho_ref


def cost_raster(density: np.ndarray, ratio, rho_ref: float) -> np.ndarray:
    """Cost per metre of path in each planning cell, ``w_r ρ/ρ_ref + w_l`` (dimensionless)."""
    if not rho_ref > 0:
        raise ValueError(f"reference density must be > 0 persons/km², got {rho_ref}")
    w_r, w_l = normalised_weights(ratio)
    return w_r * np.asarray(density, dtype=float) / rho_ref + w_l


# --------------------------------------------------------------------------- line integrals


def _segment_integrals(p0: np.ndarray, p1: np.ndarray, field: np.ndarray, grid: Grid) -> np.ndarray:
    """Exact ∫ field ds (field units · m) along each segment p0[i] → p1[i]."""
    out = np.zeros(len(p0))
    if len(p0) == 0:
        return out
    u0 = (p0[:, 0] - grid.xmin) / grid.cell
    u1 = (p1[:, 0] - grid.xmin) / grid.cell
    v0 = (grid.ymax - p0[:, 1]) / grid.cell
    v1 = (grid.ymax - p1[:, 1]) / grid.cell
    nu = np.abs(np.floor(u1) - np.floor(u0)).astype(np.int64)
    nv = np.abs(np.floor(v1) - np.floor(v0)).astype(np.int64)
    work = np.cumsum(nu + nv + 2)
    cuts = np.searchsorted(work, np.arange(_CHUNK_CROSSINGS, work[-1], _CHUNK_CROSSINGS))
    for lo, hi in zip(np.r_[0, cuts], np.r_[cuts, len(p0)]):
        if hi > lo:
            sl = slice(lo, hi)
            out[sl] = _segment_chunk(u0[sl], v0[sl], u1[sl], v1[sl], nu[sl], nv[sl], field, grid)
    return out


def _edge_params(a0, a1, n):
    """Segment index and parameter t of every crossing of an integer line of coordinate a."""
    seg = np.repeat(np.arange(len(a0)), n)
    j = np.arange(seg.size) - np.repeat(np.cumsum(n) - n, n)
    line = np.floor(np.minimum(a0, a1))[seg] + 1 + j
    return seg, (line - a0[seg]) / (a1 - a0)[seg]


def _segment_chunk(u0, v0, u1, v1, nu, nv, field, grid):
    n = len(u0)
    su, tu = _edge_params(u0, u1, nu)
    sv, tv = _edge_params(v0, v1, nv)
    seg = np.concatenate([np.arange(n), np.arange(n), su, sv])
    t = np.concatenate([np.zeros(n), np.ones(n), tu, tv])
    # Sort by segment, then t: t lies in [0, 1], so 2·seg + t orders both at once (rounding
    # can only swap crossings closer than ~1e-10 of a segment, which moves the integral by
    # less than that fraction of the segment's length times the field).
    order = np.argsort(2.0 * seg + t, kind="stable")
    seg, t = seg[order], t[order]
    same = seg[1:] == seg[:-1]
    s, ta, tb = seg[1:][same], t[:-1][same], t[1:][same]
    tm = 0.5 * (ta + tb)
    col = np.clip(np.floor(u0[s] + tm * (u1 - u0)[s]).astype(np.int64), 0, grid.ncols - 1)
    row = np.clip(np.floor(v0[s] + tm * (v1 - v0)[s]).astype(np.int64), 0, grid.nrows - 1)
    seg_len = np.hypot(u1 - u0, v1 - v0) * grid.cell
    return np.bincount(s, weights=(tb - ta) * seg_len[s] * field[row, col], minlength=n)


def line_integrals(offsets: np.ndarray, xy: np.ndarray, field: np.ndarray, grid: Grid) -> np.ndarray:
    """Exact ∫ field ds (field units · m) along ragged polylines ``xy[offsets[i]:offsets[i+1]]``.

    ``field`` is piecewise constant on the cells of ``grid``; points must lie inside the grid.
    """
    offsets = np.asarray(offsets, dtype=np.int64)
    xy = np.asarray(xy, dtype=float)
    line, seg_start = _segments(offsets)
    vals = _segment_integrals(xy[seg_start], xy[seg_start + 1], np.asarray(field, dtype=float), grid)
    return np.bincount(line, weights=vals, minlength=len(offsets) - 1)


def _segments(offsets):
    """Polyline index and start-vertex index of every segment of ragged polylines."""
    lens = np.diff(offsets)
    vertex_line = np.repeat(np.arange(len(lens)), lens)
    not_last = np.ones(len(vertex_line), dtype=bool)
    not_last[offsets[1:][lens > 0] - 1] = False
    seg_start = np.flatnonzero(not_last)
    return vertex_line[seg_start], seg_start


def _polyline_lengths(offsets, xy):
    line, seg_start = _segments(offsets)
    d = np.hypot(*(xy[seg_start + 1] - xy[seg_start]).T)
    return np.bincount(line, weights=d, minlength=len(offsets) - 1)


# --------------------------------------------------------------------------- search and tree


def _predecessors(cost: np.ndarray, hub_rc: tuple[int, int], cell_m: float) -> np.ndarray:
    """Flat index of each cell's predecessor on its least-cost path from the hub (−1 at the hub)."""
    from skimage.graph import MCP_Geometric  # here: the ratio labels of this module are read by the rule files

    mcp = MCP_Geometric(cost, fully_connected=True, sampling=(cell_m, cell_m))
    _, traceback = mcp.find_costs(starts=[hub_rc])
    steps = np.asarray(mcp.offsets, dtype=np.int64)
    flat_steps = steps[:, 0] * cost.shape[1] + steps[:, 1]
    tb = traceback.ravel().astype(np.int64)
    if np.any(tb == -2):
        raise RuntimeError("the search did not reach every planning cell")
    return np.where(tb >= 0, np.arange(tb.size) - flat_steps[np.maximum(tb, 0)], -1)


def cell_paths(cost: np.ndarray, hub_rc: tuple[int, int], end_cells: np.ndarray, cell_m: float):
    """Least-cost cell chains hub → each of ``end_cells`` (flat indices) from ONE search.

    Returns ``(offsets, cells)``: chain i is ``cells[offsets[i]:offsets[i+1]]``, flat cell
    indices from the hub cell to ``end_cells[i]``, identical to
    ``MCP_Geometric(cost, fully_connected=True, sampling=(cell_m, cell_m)).traceback``.
    """
    pred = _predecessors(np.asarray(cost, dtype=float), hub_rc, cell_m)
    return _tree_chains(pred, np.asarray(end_cells, dtype=np.int64))


def _tree_chains(pred: np.ndarray, ends: np.ndarray):
    """Chains of the predecessor tree from its root to every node in ``ends``, all at once."""
    depth = np.zeros(len(ends), dtype=np.int64)
    cur = ends.copy()
    active = np.flatnonzero(pred[cur] >= 0)
    while active.size:
        cur[active] = pred[cur[active]]
        depth[active] += 1
        active = active[pred[cur[active]] >= 0]
    offsets = np.concatenate([[0], np.cumsum(depth + 1)])
    cells = np.empty(offsets[-1], dtype=np.int64)
    cur = ends.copy()
    for k in range(int(depth.max(initial=0)) + 1):
        idx = np.flatnonzero(depth >= k)
        cells[offsets[idx] + depth[idx] - k] = cur[idx]
        cur[idx] = pred[cur[idx]]
    return offsets, cells


def _waypoints(offsets, cells, pgrid: Grid, hub_xy):
    """Cell chains → polylines from the hub point, without points inside straight grid runs."""
    lens = np.diff(offsets)
    line = np.repeat(np.arange(len(lens)), lens)
    pos = np.arange(cells.size) - offsets[line]
    row, col = np.divmod(cells, pgrid.ncols)
    d_in = np.stack([row - np.roll(row, 1), col - np.roll(col, 1)], axis=1)
    d_out = np.roll(d_in, -1, axis=0)
    keep = (pos <= 1) | (pos == lens[line] - 1) | np.any(d_in != d_out, axis=1)
    xy = np.stack([pgrid.x_centres()[col], pgrid.y_centres()[row]], axis=1)
    xy[pos == 0] = hub_xy
    new_offsets = np.concatenate([[0], np.cumsum(np.bincount(line[keep], minlength=len(lens)))])
    return new_offsets, xy[keep]


def _ragged_rows(offsets, idx):
    """Flat positions of rows ``idx`` of a ragged array, and their lengths."""
    lens = np.diff(offsets)[idx]
    pos = np.arange(lens.sum()) - np.repeat(np.cumsum(lens) - lens, lens)
    return np.repeat(offsets[idx], lens) + pos, lens


def _simplify(offsets, xy, cost, pgrid: Grid, tol_m: float, max_change: float):
    """Douglas–Peucker on each polyline where it moves the cost by at most ``max_change``."""
    raster_cost = line_integrals(offsets, xy, cost, pgrid)
    parts = [xy[a:b] for a, b in zip(offsets[:-1], offsets[1:])]
    todo = np.flatnonzero(np.diff(offsets) > 2)
    for k in range(_SIMPLIFY_TRIES):
        if todo.size == 0:
            break
        flat, lens = _ragged_rows(offsets, todo)
        lines = shapely.linestrings(xy[flat], indices=np.repeat(np.arange(todo.size), lens))
        simple = shapely.simplify(lines, tol_m * 0.5**k, preserve_topology=False)
        s_xy, s_line = shapely.get_coordinates(simple, return_index=True)
        s_off = np.concatenate([[0], np.cumsum(np.bincount(s_line, minlength=todo.size))])
        change = np.abs(line_integrals(s_off, s_xy, cost, pgrid) - raster_cost[todo])
        ok = change <= max_change * raster_cost[todo]
        for j in np.flatnonzero(ok):
            parts[todo[j]] = s_xy[s_off[j] : s_off[j + 1]]
        todo = todo[~ok]
    return np.concatenate([[0], np.cumsum([len(p) for p in parts])]), np.concatenate(parts)


# --------------------------------------------------------------------------- paths


@dataclass(frozen=True, eq=False)
class PathSet:
    """Planned paths hub → destinations for one ratio.

    Destination i flies ``prefix(path_id[i])`` followed by its own point ``dest_xy[i]``;
    the prefixes (ragged ``prefix_xy[prefix_offsets[j]:prefix_offsets[j+1]]``) start at the
    hub point and are shared by all destinations in one planning cell.
    ``length_m`` in m, ``risk_integral`` = ∫ρ ds in persons/km (see the module docstring).
    """

    ratio: str
    hub_xy: tuple[float, float]
    dest_xy: np.ndarray
    path_id: np.ndarray
    prefix_offsets: np.ndarray
    prefix_xy: np.ndarray
    length_m: np.ndarray
    risk_integral: np.ndarray

    def __len__(self) -> int:
        return len(self.dest_xy)

    @property
    def n_waypoints(self) -> np.ndarray:
        """Waypoints per path, hub and destination included."""
        return np.diff(self.prefix_offsets)[self.path_id] + 1

    def polyline(self, i: int) -> np.ndarray:
        """Waypoints (k, 2) of destination i's path, from the hub point to the destination point."""
        j = self.path_id[i]
        return np.vstack([self.prefix_xy[self.prefix_offsets[j] : self.prefix_offsets[j + 1]], self.dest_xy[i]])

    def coords(self) -> tuple[np.ndarray, np.ndarray]:
        """All paths as ragged arrays ``(offsets, xy)``: path i is ``xy[offsets[i]:offsets[i+1]]``."""
        lens = self.n_waypoints
        offsets = np.concatenate([[0], np.cumsum(lens)])
        line = np.repeat(np.arange(len(lens)), lens)
        pos = np.arange(offsets[-1]) - offsets[line]
        last = pos == lens[line] - 1
        src = self.prefix_offsets[self.path_id][line] + pos
        xy = np.empty((offsets[-1], 2))
        xy[~last] = self.prefix_xy[src[~last]]
        xy[last] = self.dest_xy
        return offsets, xy


def _check_points(pgrid: Grid, hub_xy, dest_xy):
    hub = (float(hub_xy[0]), float(hub_xy[1]))
    if not pgrid.contains(*hub):
        raise ValueError(f"hub {hub} lies outside the planning grid {pgrid.bounds}")
    dest = np.asarray(dest_xy, dtype=float).reshape(-1, 2)
    if not np.all(np.isfinite(dest)):
        raise ValueError("destination coordinates must be finite")
    row, _ = pgrid.rowcol(dest[:, 0], dest[:, 1])
    outside = np.flatnonzero(row < 0)
    if outside.size:
        i = outside[0]
        raise ValueError(
            f"{outside.size} destination(s) lie outside the planning grid {pgrid.bounds}, "
            f"first: #{int(i)} at {tuple(dest[i].tolist())}"
        )
    return hub, dest


def _measure(label, hub, dest, path_id, offsets, xy, density, pgrid) -> PathSet:
    """A PathSet with the exact length and risk integral of every destination's polyline."""
    tail_start = xy[offsets[1:] - 1][path_id]
    length = _polyline_lengths(offsets, xy)[path_id] + np.hypot(*(dest - tail_start).T)
    risk = line_integrals(offsets, xy, density, pgrid)[path_id] + _segment_integrals(tail_start, dest, density, pgrid)
    return PathSet(label, hub, dest, path_id, offsets, xy, length, risk / 1000.0)


def _choose(label: str, candidates: Sequence[PathSet], ratio, rho_ref: float) -> PathSet:
    """Per destination, the candidate path of least exact cost g (ties: the earliest candidate)."""
    w_r, w_l = normalised_weights(ratio)
    g = np.stack([w_r * 1000.0 * c.risk_integral / rho_ref + w_l * c.length_m for c in candidates])
    pick = np.argmin(g, axis=0)
    n_prefix = [len(c.prefix_offsets) - 1 for c in candidates]
    id_base = np.cumsum([0, *n_prefix])[:-1]
    xy_base = np.cumsum([0, *(c.prefix_offsets[-1] for c in candidates)])[:-1]
    all_offsets = np.concatenate([c.prefix_offsets[:-1] + base for c, base in zip(candidates, xy_base)]
                                 + [[xy_base[-1] + candidates[-1].prefix_offsets[-1]]])
    all_xy = np.concatenate([c.prefix_xy for c in candidates])
    dest = np.arange(len(pick))
    chosen = np.stack([c.path_id for c in candidates])[pick, dest] + id_base[pick]
    used, path_id = np.unique(chosen, return_inverse=True)
    flat, lens = _ragged_rows(all_offsets, used)
    first = candidates[0]
    return PathSet(
        label, first.hub_xy, first.dest_xy, path_id.ravel(),
        np.concatenate([[0], np.cumsum(lens)]), all_xy[flat],
        np.stack([c.length_m for c in candidates])[pick, dest],
        np.stack([c.risk_integral for c in candidates])[pick, dest],
    )


def plan_paths(
    density: np.ndarray,
    pgrid: Grid,
    hub_xy,
    dest_xy,
    ratio,
    rho_ref: float,
    *,
    simplify_tol_cells: float = 0.5,
    max_cost_change: float = 0.01,
) -> PathSet:
    """Least-cost paths (He eq. 7) from ``hub_xy`` to every point of ``dest_xy`` (n, 2), one search.

    ``density`` persons/km² on ``pgrid`` (:func:`aggregate_population`), ``rho_ref`` from
    :func:`reference_density`.  Douglas–Peucker with ``simplify_tol_cells`` planning cells
    (0: only straight runs are merged), kept where the prefix cost changes by at most
    ``max_cost_change``.  Each destination then flies the cheaper, by the exact cost g of the
    flown polyline, of its searched path and the straight segment: the 8-connected raster
    cannot draw a straight line, so where density is locally uniform the straight segment
    is better, and a ratio with ω_r = 0 (0:1) always gets the straight segment.
    """
    density = np.asarray(density, dtype=float)
    if density.shape != pgrid.shape:
        raise ValueError(f"density shape {density.shape} does not match the planning grid {pgrid.shape}")
    label = ratio_label(ratio)
    hub, dest = _check_points(pgrid, hub_xy, dest_xy)
    cost = cost_raster(density, ratio, rho_ref)
    straight = _measure(label, hub, dest, np.zeros(len(dest), dtype=np.int64), np.array([0, 1]),
                        np.array([hub]), density, pgrid)
    if parse_ratio(ratio)[0] == 0:
        return straight

    hub_r, hub_c = (int(v) for v in pgrid.rowcol(*hub))
    hub_cell = hub_r * pgrid.ncols + hub_c
    row, col = pgrid.rowcol(dest[:, 0], dest[:, 1])
    dest_cells, inverse = np.unique(row * pgrid.ncols + col, return_inverse=True)
    pred = _predecessors(cost, (hub_r, hub_c), pgrid.cell)
    # A destination's prefix ends at the cell before its own (at the hub for the hub cell).
    ends = np.where(dest_cells == hub_cell, hub_cell, pred[dest_cells])
    ends, end_of_dest = np.unique(ends, return_inverse=True)
    offsets, xy = _waypoints(*_tree_chains(pred, ends), pgrid, hub)
    if simplify_tol_cells > 0:
        offsets, xy = _simplify(offsets, xy, cost, pgrid, simplify_tol_cells * pgrid.cell, max_cost_change)
    searched = _measure(label, hub, dest, end_of_dest[inverse.ravel()], offsets, xy, density, pgrid)
    return _choose(label, [searched, straight], ratio, rho_ref)


def plan_sweep(
    population: np.ndarray,
    grid: Grid,
    hub_xy,
    dest_xy,
    ratios: Sequence = HE_RATIOS,
    *,
    cell_m: float = 50.0,
    service_radius_m: float | None = None,
    simplify_tol_cells: float = 0.5,
    max_cost_change: float = 0.01,
    rho_ref: float | None = None,
) -> dict[str, PathSet]:
    """Paths for each ratio (He Experiment I), consistent across the sweep.

    Aggregates ``population`` (persons per cell on ``grid``) to ``cell_m`` cells, takes ρ_ref
    as the mean density within ``service_radius_m`` of the hub (unless ``rho_ref`` is given:
    the planning of one of several hubs takes the service area of all), and plans each ratio with
    :func:`plan_paths`.  Then every ratio gets, per destination, the least-cost (by its own
    weights, evaluated exactly) of all the sweep's planned polylines, its own first.  This
    can only lower each ratio's cost g, and because all ratios now choose from one set of
    candidates, for every destination the risk integral is non-increasing and the length
    non-decreasing as ω_r/ω_l grows, and 1:0 has the least risk integral, up to its
    vanishing length weight: ``R(1:0) ≤ R(P) + LENGTH_WEIGHT_FLOOR·ρ_ref/1000·(L(P) − L(1:0))``.
    Independent searches guarantee that only for the raster paths; replacing the end cell
    centres by the true points and simplifying perturb each path by up to about 1 %.
    """
    density, pgrid = aggregate_population(population, grid, cell_m)
    if rho_ref is None:
        rho_ref = reference_density(density, pgrid, hub_xy, service_radius_m)
    planned = {
        ratio_label(r): plan_paths(
            density, pgrid, hub_xy, dest_xy, r, rho_ref,
            simplify_tol_cells=simplify_tol_cells, max_cost_change=max_cost_change,
        )
        for r in ratios
    }
    return {
        label: _choose(label, [own, *(p for other, p in planned.items() if other != label)], label, rho_ref)
        for label, own in planned.items()
    }
