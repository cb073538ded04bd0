"""Step 0 of both papers: the annual flight demand of a delivery hub.

Blom et al. (2021, §5.2): ``N`` flights a year, each to a destination drawn with
probability proportional to population inside the service radius, a payload
``U(a, b)`` kg, the smallest UA type that carries the payload over the round trip, and one
wind hour from the hours at or below the wind cut-off.  See :func:`sample_blom_flights`.

He et al. (2022, §3.1): the centres of 500 m OD cells inside the service radius whose
mean density exceeds a threshold are the destinations, each with ``n × population``
flights a year.  See :func:`he_destinations`.

Randomness (Blom): every random number of flight ``i`` is
``rng.uniforms_for(demand_seed, [i], stream)`` with
``demand_seed = rng.hash2(seed, DEMAND_DOMAIN)`` and the streams in :data:`STREAMS`.  A
flight's attributes are therefore a pure function of ``(seed, flight_id)``: the same
whatever the number of flights, chunking or thread count, and disjoint from the crash-run
streams that the simulation keys by ``(seed, flight_id, run)``.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence

import numpy as np
import pandas as pd

from ..inputs import census
from ..physics import rng
from ..physics.grid import Grid, hubs_array, nearest_hub
from ..physics.ua import UAType

log = logging.getLogger(__name__)

#: Mixed into the seed so demand draws never coincide with other per-flight streams.
DEMAND_DOMAIN = 0x64656D616E64  # ASCII "demand"

#: Draw index of each random quantity of a flight (part of the reproducibility contract).
STREAMS = {"cell": 0, "x_in_cell": 1, "y_in_cell": 2, "payload": 3, "wind_hour": 4}

_UA_KEYS = ("name", "mass_kg", "payload_max_kg", "range_km")
_WIND_COLUMNS = ("u120_ms", "v120_ms", "speed120_ms", "above_cutoff")


# ----------------------------------------------------------------------------- checks


def _check_population(population: np.ndarray, grid: Grid) -> np.ndarray:
    pop = np.asarray(population, dtype=np.float64)
    if pop.shape != grid.shape:
        raise ValueError(f"population has shape {pop.shape}, the grid needs {grid.shape}")
    if not np.all(np.isfinite(pop) & (pop >= 0)):
        raise ValueError("population must be finite and >= 0 persons per cell")
    return pop


def _check_service_area(grid: Grid, hub_xy, radius_m: float) -> tuple[float, float]:
    hx, hy = (float(c) for c in hub_xy)
    if not grid.contains(hx, hy):
        raise ValueError(f"hub_xy {(hx, hy)} lies outside the grid extent {grid.bounds} (m)")
    r = float(radius_m)
    if not (r > 0 and math.isfinite(r)):
        raise ValueError(f"radius_m must be a finite distance > 0 m, got {radius_m}")
    if hx - r < grid.xmin or hx + r > grid.xmax or hy - r < grid.ymin or hy + r > grid.ymax:
        raise ValueError(
            f"radius_m={r} m around hub_xy {(hx, hy)} reaches outside the grid extent {grid.bounds}"
        )
    return hx, hy


def _check_hubs(grid: Grid, hub_xy, radius_m: float, discs: bool = True) -> np.ndarray:
    """The hubs (:func:`uastpr.physics.grid.hubs_array`), each in the grid with (``discs``: the service
    discs are the service area) its service disc inside it."""
    hubs = hubs_array(hub_xy)
    for h in hubs:
        if discs:
            _check_service_area(grid, h, radius_m)
        elif not grid.contains(float(h[0]), float(h[1])):
            raise ValueError(f"hub_xy {tuple(h)} lies outside the grid extent {grid.bounds} (m)")
    return hubs


def _within_radius(grid: Grid, hubs, radius_m: float) -> np.ndarray:
    """Cells whose centre lies within ``radius_m`` of a hub."""
    return grid.distance_from_hubs(hubs) <= radius_m


def _served(grid: Grid, hubs, radius_m: float, service_hub=None) -> np.ndarray:
    """The served cells: within ``radius_m`` of a hub, or in a service area (``service_hub`` ≥ 0)."""
    if service_hub is None:
        return _within_radius(grid, hubs, radius_m)
    sh = np.asarray(service_hub)
    if sh.shape != grid.shape:
        raise ValueError(f"service_hub has shape {sh.shape}, the grid needs {grid.shape}")
    if sh.max() >= len(hubs):
        raise ValueError(f"service_hub names hub {int(sh.max())}, but there are {len(hubs)} hubs")
    return sh >= 0


def residents_within(population: np.ndarray, grid: Grid, hub_xy, radius_m: float, service_hub=None) -> float:
    """Persons in the cells whose centre lies within ``radius_m`` (m) of the hub, or of any of
    several hubs, or in the service areas of ``service_hub`` (checked inputs)."""
    pop = _check_population(population, grid)
    hubs = _check_hubs(grid, hub_xy, radius_m, service_hub is None)
    if len(hubs) == 1 and service_hub is None:
        return census.residents_within(pop, grid, hubs[0], radius_m)
    return float(pop[_served(grid, hubs, radius_m, service_hub)].sum())


# ----------------------------------------------------------------------------- Blom


def blom_flight_count(
    population: np.ndarray,
    grid: Grid,
    hub_xy,
    radius_m: float,
    parcels_per_person: float,
    n_flights: int | None = None,
    service_hub: np.ndarray | None = None,
) -> int:
    """Flights a year: ``n_flights`` if given, else ``round(parcels_per_person × residents)``
    (residents served: :func:`residents_within`)."""
    if n_flights is not None:
        return _check_n_flights(n_flights)
    if not (parcels_per_person >= 0 and math.isfinite(parcels_per_person)):
        raise ValueError(f"parcels_per_person must be finite and >= 0, got {parcels_per_person}")
    return int(round(parcels_per_person * residents_within(population, grid, hub_xy, radius_m, service_hub)))


def _check_n_flights(n_flights) -> int:
    if isinstance(n_flights, bool) or int(n_flights) != n_flights or n_flights < 0:
        raise ValueError(f"n_flights must be an integer >= 0, got {n_flights!r}")
    return int(n_flights)


def _check_ua_types(ua_types: Sequence[UAType]) -> list[UAType]:
    if len(ua_types) == 0:
        raise ValueError("ua_types is empty")
    types = list(ua_types)
    for i, t in enumerate(types):
        if not isinstance(t, UAType):
            raise TypeError(f"ua_types[{i}] must be a UAType (uastpr.settings.ua_type), got {type(t).__name__}")
        for key in _UA_KEYS[1:]:
            if not (float(getattr(t, key)) > 0 and math.isfinite(float(getattr(t, key)))):
                raise ValueError(f"ua_types[{i}].{key} must be finite and > 0, got {getattr(t, key)}")
    names = [t.name for t in types]
    if len(set(names)) != len(names):
        raise ValueError(f"ua_types names must be unique, got {names}")
    return types


def eligible_hours(wind_table: pd.DataFrame, cutoff: float | None) -> np.ndarray:
    """Rows of the wind table a flight may depart in: not flagged above the cut-off (and,
    if ``cutoff`` m/s is given, at or below it at 120 m)."""
    missing = [c for c in _WIND_COLUMNS if c not in wind_table.columns]
    if missing:
        raise ValueError(f"wind_table lacks columns {missing}")
    ok = ~wind_table["above_cutoff"].to_numpy(dtype=bool)
    if cutoff is not None:
        ok &= wind_table["speed120_ms"].to_numpy(dtype=float) <= float(cutoff)
    hours = np.flatnonzero(ok)
    if hours.size == 0:
        raise ValueError(
            f"wind_table has no hour at or below the cut-off (cutoff={cutoff} m/s at 120 m, "
            f"{len(wind_table)} rows)"
        )
    return hours


def choose_ua_type(
    payload_kg: np.ndarray, path_length_m: np.ndarray, ua_types: Sequence[UAType]
) -> np.ndarray:
    """Index into ``ua_types`` of the lightest type that carries ``payload_kg`` over a round
    trip of ``path_length_m`` (``payload_max_kg >= payload`` and ``1000 range_km >= length``);
    -1 where no type can (Blom 2021 §5.4)."""
    types = _check_ua_types(ua_types)
    payload_kg = np.asarray(payload_kg, dtype=np.float64)
    path_length_m = np.asarray(path_length_m, dtype=np.float64)
    choice = np.full(payload_kg.shape, -1, dtype=np.int8)
    for j in sorted(range(len(types)), key=lambda j: float(types[j].mass_kg), reverse=True):
        fits = (payload_kg <= float(types[j].payload_max_kg)) & (
            path_length_m <= 1000.0 * float(types[j].range_km)
        )
        choice[fits] = j  # lighter types overwrite heavier ones
    return choice


def draw_wind_hours(u: np.ndarray, hours: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
    """The wind-record row of each flight from its uniform ``u``: uniform over the eligible
    ``hours`` (the papers' draw), or, with ``weights`` (one per record row), by inverse CDF over
    the eligible rows' weights; weights equal on every eligible row give the uniform draw itself,
    bit for bit (a flat delivery profile on a complete record)."""
    if weights is not None:
        w = np.asarray(weights, dtype=np.float64)[hours]
        if not np.all(np.isfinite(w)) or (w < 0).any() or w.sum() <= 0:
            raise ValueError("hour weights must be finite, >= 0 and positive on some hour at or below the cut-off")
        if np.all(w == w[0]):
            weights = None
    if weights is None:
        return hours[np.minimum((u * hours.size).astype(np.int64), hours.size - 1)]
    cdf = np.cumsum(w)
    pick = np.searchsorted(cdf, u * cdf[-1], side="right")
    return hours[np.minimum(pick, hours.size - 1)]


def sample_blom_flights(
    population: np.ndarray,
    grid: Grid,
    hub_xy,
    radius_m: float,
    n_flights: int,
    payload_range_kg: tuple[float, float],
    ua_types: Sequence[UAType],
    wind_table: pd.DataFrame,
    cutoff: float | None,
    seed: int,
    service_hub: np.ndarray | None = None,
    hour_weights: np.ndarray | None = None,
) -> pd.DataFrame:
    """Sample the annual Blom demand: one row per flight, ``flight_id`` 0 … N−1.

    Destinations: a population cell whose centre is within ``radius_m`` of the hub, drawn
    with probability ∝ its persons, then a uniform point inside that cell (so a destination
    may lie up to half a cell diagonal beyond the radius).  With several hubs (``hub_xy`` a
    list of (x, y)), the cells within ``radius_m`` of any hub, each destination flown from
    its nearest hub (the first on a tie); one hub gives the one-hub demand exactly.  With
    ``service_hub`` (a grid of hub indices, −1 outside: :func:`uastpr.inputs.routes_in.service_area_hubs`)
    the service areas replace the discs: the cells of any area, each flown from its area's hub.
    Payload ``U(a, b)`` kg.  UA type:
    :func:`choose_ua_type` on the straight round trip; flights no type can serve keep their
    row with ``served`` False, ``ua_type`` −1 and ``ua_name`` missing, and are counted in
    ``attrs["n_unserved"]`` and the log.  Wind: one hour per flight, uniform over the rows of
    ``wind_table`` not flagged ``above_cutoff`` (and, if ``cutoff`` (m/s) is given, with
    ``speed120_ms <= cutoff``); ``wind_hour`` is the positional row index.  ``hour_weights``
    (one per row of ``wind_table``, :func:`uastpr.studies.time_of_day.hour_weights`): the draw weighted
    by the flights' delivery profile instead (:func:`draw_wind_hours`, the same uniform).

    Columns: ``flight_id`` int64, ``dest_x_m``, ``dest_y_m``, ``distance_m`` (straight hub →
    destination), ``payload_kg``, ``ua_type`` int8, ``ua_name`` (categorical), ``served``,
    ``wind_hour`` int64, ``wind_u120_ms``, ``wind_v120_ms``, ``hub`` int8 (index into the hubs),
    ``hub_x_m``, ``hub_y_m`` (its hub).  ``attrs``: ``seed``, ``hub_x_m``, ``hub_y_m`` (the first
    hub), ``radius_m``, ``n_unserved``.
    """
    pop = _check_population(population, grid)
    hubs = _check_hubs(grid, hub_xy, radius_m, service_hub is None)
    hx, hy = (float(c) for c in hubs[0])
    n = _check_n_flights(n_flights)
    a, b = (float(p) for p in payload_range_kg)
    if not (0.0 <= a <= b and math.isfinite(b)):
        raise ValueError(f"payload_range_kg must be (a, b) kg with 0 <= a <= b, got {payload_range_kg}")
    types = _check_ua_types(ua_types)
    max_payload = max(float(t.payload_max_kg) for t in types)
    if a > max_payload:
        raise ValueError(
            f"payload_range_kg {payload_range_kg}: no UA type carries more than {max_payload} kg"
        )
    hours = eligible_hours(wind_table, cutoff)

    served_cells = _served(grid, hubs, radius_m, service_hub)
    cells = np.flatnonzero(served_cells.ravel() & (pop.ravel() > 0))
    if cells.size == 0:
        raise ValueError(f"population is zero within radius_m={radius_m} m of hub_xy {hubs.tolist()}"
                         if service_hub is None else "population is zero in every service area")
    cdf = np.cumsum(pop.ravel()[cells])

    key = rng.hash2(np.uint64(seed), np.uint64(DEMAND_DOMAIN))
    ids = np.arange(n, dtype=np.int64)

    def draw(name: str) -> np.ndarray:
        return rng.uniforms_for(key, ids, STREAMS[name])

    # Inverse-CDF draw: the first cell whose cumulative population exceeds u × total.
    pick = np.searchsorted(cdf, draw("cell") * cdf[-1], side="right")
    np.minimum(pick, cells.size - 1, out=pick)
    row, col = np.divmod(cells[pick], grid.ncols)
    dest_x = grid.xmin + (col + draw("x_in_cell")) * grid.cell
    dest_y = grid.ymax - (row + draw("y_in_cell")) * grid.cell
    if service_hub is None:
        hub, distance = nearest_hub(hubs, dest_x, dest_y)
    else:
        hub = np.asarray(service_hub, dtype=np.int8).ravel()[cells[pick]]
        distance = np.hypot(dest_x - hubs[hub, 0], dest_y - hubs[hub, 1])
    payload = a + (b - a) * draw("payload")
    ua_type = choose_ua_type(payload, 2.0 * distance, types)
    served = ua_type >= 0
    wind_hour = draw_wind_hours(draw("wind_hour"), hours, hour_weights)

    names = [t.name for t in types]
    flights = pd.DataFrame(
        {
            "flight_id": ids,
            "dest_x_m": dest_x,
            "dest_y_m": dest_y,
            "distance_m": distance,
            "payload_kg": payload,
            "ua_type": ua_type,
            "ua_name": pd.Categorical.from_codes(ua_type, categories=names),
            "served": served,
            "wind_hour": wind_hour,
            "wind_u120_ms": wind_table["u120_ms"].to_numpy(dtype=float)[wind_hour],
            "wind_v120_ms": wind_table["v120_ms"].to_numpy(dtype=float)[wind_hour],
            "hub": hub,
            "hub_x_m": hubs[hub, 0],
            "hub_y_m": hubs[hub, 1],
        }
    )
    n_unserved = int(n - served.sum())
    flights.attrs.update(seed=int(seed), hub_x_m=hx, hub_y_m=hy, radius_m=float(radius_m),
                         n_unserved=n_unserved)
    if n_unserved:
        log.warning("%d of %d flights (%.3f %%) fit no UA type (payload or range) and are "
                    "flagged served=False", n_unserved, n, 100.0 * n_unserved / n)
    log.info("sampled %d Blom flights (seed %d) from %d populated cells within %.0f m",
             n, seed, cells.size, radius_m)
    return flights


# ----------------------------------------------------------------------------- He


def he_destinations(
    population: np.ndarray,
    grid: Grid,
    hub_xy,
    radius_m: float,
    od_cell_m: float = 500.0,
    density_threshold_per_km2: float = 2000.0,
    packages_per_person: float = 1.0,
    service_hub: np.ndarray | None = None,
) -> pd.DataFrame:
    """He 2022 OD destinations: centres of OD cells with mean density above a threshold.

    The OD grid is centred on the hub: OD cell centres are ``hub + (i, j) × od_cell_m``, so
    the hub sits at the centre of cell (0, 0), which is never a destination.  Each
    population cell belongs to the OD cell holding its centre; ``hub_xy`` must put the OD
    cell edges on population-cell edges so this is exact.  A destination is an OD cell whose
    centre is within ``radius_m`` of the hub and whose density (persons over the part of the
    cell covered by the raster) exceeds ``density_threshold_per_km2``.  With several hubs
    (``hub_xy`` a list of (x, y)), the OD grid is centred on the first; a destination is an OD
    cell within ``radius_m`` of any hub that holds no hub, flown from its nearest hub (the first
    on a tie); one hub gives the one-hub destinations exactly.  With ``service_hub`` (a grid of
    hub indices, −1 outside) an OD cell is served by the area holding its centre, instead of
    ``radius_m``.

    Columns, one row per destination, north to south then west to east: ``od_id`` int64
    (0 …), ``dest_x_m``, ``dest_y_m`` (OD cell centre), ``distance_m`` (from its hub),
    ``population`` (persons in the OD cell), ``density_per_km2``, ``flights_per_year``
    (``packages_per_person × population``, He eq. 8, not rounded), ``hub`` int8 (index into
    the hubs).
    """
    pop = _check_population(population, grid)
    hubs = _check_hubs(grid, hub_xy, radius_m, service_hub is None)
    hx, hy = (float(c) for c in hubs[0])
    od = float(od_cell_m)
    ratio = od / grid.cell
    if not (od > 0 and abs(ratio - round(ratio)) < 1e-9):
        raise ValueError(f"od_cell_m={od_cell_m} must be a positive multiple of the {grid.cell} m cell")
    for name, edge in (("x", hx - od / 2 - grid.xmin), ("y", hy - od / 2 - grid.ymin)):
        if abs(edge / grid.cell - round(edge / grid.cell)) > 1e-9:
            raise ValueError(
                f"hub_xy {(hx, hy)}: the OD cells centred on the hub must have edges on the "
                f"{grid.cell} m grid (hub_{name} − od_cell_m/2 is not on a cell edge)"
            )
    if not (density_threshold_per_km2 >= 0 and packages_per_person >= 0):
        raise ValueError("density_threshold_per_km2 and packages_per_person must be >= 0")

    # OD column/row offset of every population column/row; both are monotonic, so the
    # population of each OD cell is two reduceat sums over runs of equal offsets.
    i_of_col = np.floor((grid.x_centres() - hx) / od + 0.5).astype(np.int64)
    j_of_row = np.floor((grid.y_centres() - hy) / od + 0.5).astype(np.int64)
    col_starts = np.flatnonzero(np.r_[True, np.diff(i_of_col) != 0])
    row_starts = np.flatnonzero(np.r_[True, np.diff(j_of_row) != 0])
    od_pop = np.add.reduceat(np.add.reduceat(pop, col_starts, axis=1), row_starts, axis=0)
    n_cells = np.outer(np.diff(np.r_[row_starts, grid.nrows]), np.diff(np.r_[col_starts, grid.ncols]))
    density = od_pop / (n_cells * grid.cell_area / 1e6)

    di = i_of_col[col_starts][None, :] * od
    dj = j_of_row[row_starts][:, None] * od
    distance = np.hypot(di, dj)  # from the first hub, at the centre of OD cell (0, 0)
    hub = np.zeros(distance.shape, dtype=np.int8)
    holds_hub = distance == 0
    for k, (xk, yk) in enumerate(hubs[1:], start=1):
        dk = np.hypot(hx + di - xk, hy + dj - yk)
        closer = dk < distance
        hub[closer] = k
        distance = np.where(closer, dk, distance)
        ik, jk = (math.floor((xk - hx) / od + 0.5), math.floor((yk - hy) / od + 0.5))
        holds_hub |= (i_of_col[col_starts][None, :] == ik) & (j_of_row[row_starts][:, None] == jk)
    if service_hub is None:
        in_area = distance <= radius_m
    else:  # the area holding the OD cell's centre; centres outside the grid are served by none
        sh = np.asarray(service_hub, dtype=np.int8)
        r, c = grid.rowcol(hx + di + 0 * dj, hy + dj + 0 * di)
        hub = np.where(r >= 0, sh[np.maximum(r, 0), np.maximum(c, 0)], -1).astype(np.int8)
        in_area = hub >= 0
        hk = hubs[np.maximum(hub, 0)]
        distance = np.hypot(hx + di - hk[..., 0], hy + dj - hk[..., 1])
    is_dest = in_area & ~holds_hub & (density > density_threshold_per_km2)
    jj, ii = np.nonzero(is_dest)  # row-major: north to south, then west to east
    if jj.size == 0:
        raise ValueError(
            f"no OD cell within radius_m={radius_m} m of hub_xy {hubs.tolist()} exceeds "
            f"density_threshold_per_km2={density_threshold_per_km2}"
        )
    persons = od_pop[jj, ii]
    dests = pd.DataFrame(
        {
            "od_id": np.arange(jj.size, dtype=np.int64),
            "dest_x_m": hx + di[0, ii],
            "dest_y_m": hy + dj[jj, 0],
            "distance_m": distance[jj, ii],
            "population": persons,
            "density_per_km2": density[jj, ii],
            "flights_per_year": packages_per_person * persons,
            "hub": hub[jj, ii],
        }
    )
    log.info("%d He destinations within %.0f m (threshold %.0f /km², %.0f flights a year)",
             len(dests), radius_m, density_threshold_per_km2, dests["flights_per_year"].sum())
    return dests


def blom_demand_summary(flights: pd.DataFrame, *, residents: float, service_radius_m: float, n_flights: int,
                        n_flights_given: int | None, parcels_per_person_per_year: float, ua_names: Sequence[str],
                        n_hubs: int) -> dict:
    """The summary of a Blom demand table: N and how it was set (``n_flights_given``: an explicit
    ``demand.blom.n_flights``, else ``parcels_per_person_per_year`` × residents), flights per UA
    type and per hub, unserved flights, mean distance and payload."""
    by_type = flights["ua_name"].value_counts().reindex(list(ua_names), fill_value=0)
    return {
        "residents_within_radius": residents,
        "service_radius_m": service_radius_m,
        "n_flights": n_flights,
        "n_flights_source": "explicit demand.blom.n_flights" if n_flights_given is not None
        else f"{parcels_per_person_per_year} parcels/person/year x residents",
        "flights_by_ua_type": {k: int(v) for k, v in by_type.items()},
        "flights_by_hub": [int(v) for v in flights["hub"].value_counts().reindex(range(n_hubs), fill_value=0)],
        "n_unserved": flights.attrs["n_unserved"],
        "mean_distance_m": float(flights["distance_m"].mean()) if n_flights else None,
        "mean_payload_kg": float(flights["payload_kg"].mean()) if n_flights else None,
    }
