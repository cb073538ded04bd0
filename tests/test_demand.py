"""Step 0 demand: Blom flight sampling and He OD destinations on small synthetic rasters."""

import logging
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
from naive import demand_uniform

from uastpr.physics.grid import Grid
from uastpr.physics.ua import UAType
from uastpr.planning.demand import (
    blom_flight_count,
    choose_ua_type,
    he_destinations,
    residents_within,
    sample_blom_flights,
)
from uastpr.settings import ua_types

SMALL = UAType(name="small", mass_kg=2.7, payload_max_kg=1.0, range_km=15, cruise_speed_ms=12,
               ascent_speed_ms=7.5, descent_speed_ms=6, frontal_area_m2=0.1, planform_area_m2=1.1)
LARGE = UAType(name="large", mass_kg=6.0, payload_max_kg=3.0, range_km=25, cruise_speed_ms=20,
               ascent_speed_ms=10, descent_speed_ms=8, frontal_area_m2=0.4, planform_area_m2=3.9)
UA_TYPES = [SMALL, LARGE]

GRID = Grid(0.0, 0.0, 1000.0, 1000.0, 10.0)  # 100 x 100 cells of 10 m
HUB = (500.0, 500.0)
RADIUS = 300.0
#: (row, col, persons): five cells inside the radius, two outside (must never be drawn).
CELLS = [(50, 50, 1.0), (45, 52, 2.0), (30, 60, 3.0), (60, 30, 4.0), (55, 74, 10.0),
         (5, 5, 100.0), (95, 50, 50.0)]


@pytest.fixture(scope="module")
def population():
    pop = np.zeros(GRID.shape)
    for r, c, n in CELLS:
        pop[r, c] = n
    return pop


@pytest.fixture(scope="module")
def wind():
    speed = np.linspace(0.0, 20.0, 101)
    return pd.DataFrame({"u120_ms": speed, "v120_ms": -speed, "speed120_ms": speed,
                         "above_cutoff": speed > 10.0})


def _sample(population, wind, n=100_000, seed=7, **kw):
    args = dict(population=population, grid=GRID, hub_xy=HUB, radius_m=RADIUS, n_flights=n,
                payload_range_kg=(0.1, 2.2), ua_types=UA_TYPES, wind_table=wind, cutoff=None,
                seed=seed)
    return sample_blom_flights(**{**args, **kw})


@pytest.fixture(scope="module")
def flights(population, wind):
    return _sample(population, wind)


def test_columns_and_dtypes(flights):
    assert list(flights.columns) == [
        "flight_id", "dest_x_m", "dest_y_m", "distance_m", "payload_kg", "ua_type", "ua_name",
        "served", "wind_hour", "wind_u120_ms", "wind_v120_ms", "hub", "hub_x_m", "hub_y_m"]
    assert flights["flight_id"].dtype == np.int64
    assert flights["hub"].dtype == np.int8 and (flights["hub"] == 0).all()
    assert (flights["hub_x_m"] == HUB[0]).all() and (flights["hub_y_m"] == HUB[1]).all()
    assert flights["ua_type"].dtype == np.int8
    np.testing.assert_array_equal(flights["flight_id"], np.arange(len(flights)))
    assert flights.attrs["seed"] == 7 and flights.attrs["n_unserved"] == 0


def test_destination_frequencies_match_population_shares(flights):
    row, col = GRID.rowcol(flights["dest_x_m"], flights["dest_y_m"])
    inside = CELLS[:5]
    total = sum(n for *_, n in inside)
    n = len(flights)
    for r, c, persons in inside:
        p = persons / total
        count = np.sum((row == r) & (col == c))
        assert abs(count - n * p) < 5 * np.sqrt(n * p * (1 - p)), (r, c)
    assert sum(np.sum((row == r) & (col == c)) for r, c, _ in inside) == n


def test_no_destination_outside_the_service_radius(flights):
    assert flights["distance_m"].max() <= RADIUS + GRID.cell * np.sqrt(0.5)
    row, col = GRID.rowcol(flights["dest_x_m"], flights["dest_y_m"])
    centre_distance = GRID.distance_from(*HUB)[row, col]
    assert centre_distance.max() <= RADIUS
    np.testing.assert_allclose(
        flights["distance_m"], np.hypot(flights["dest_x_m"] - HUB[0], flights["dest_y_m"] - HUB[1]))


def test_destinations_uniform_within_the_drawn_cell(flights):
    frac_x = (flights["dest_x_m"] % GRID.cell) / GRID.cell
    n = len(flights)
    counts = np.histogram(frac_x, bins=10, range=(0, 1))[0]
    assert np.all(np.abs(counts - n / 10) < 5 * np.sqrt(n * 0.1 * 0.9))


def test_payloads_uniform_in_range(flights):
    a, b = 0.1, 2.2
    payload = flights["payload_kg"]
    assert payload.min() >= a and payload.max() <= b
    sd_of_mean = (b - a) / np.sqrt(12 * len(flights))
    assert abs(payload.mean() - (a + b) / 2) < 5 * sd_of_mean


def test_ua_choice_by_payload(flights):
    small = flights["payload_kg"] <= 1.0
    assert np.all(flights["ua_type"][small] == 0) and np.all(flights["ua_type"][~small] == 1)
    assert set(flights["ua_name"][small]) == {"small"}
    assert set(flights["ua_name"][~small]) == {"large"}


def test_ua_choice_rule():
    # payload 0.5 -> small, 1.5 -> large; a 20 km round trip is beyond the small UA's 15 km;
    # 30 km is beyond both; 3.5 kg fits no type.
    got = choose_ua_type([0.5, 1.5, 0.5, 0.5, 3.5], [5000, 5000, 20000, 30000, 5000], UA_TYPES)
    assert got.tolist() == [0, 1, 1, -1, -1]
    # The index refers to the list as given, the choice to the lighter type.
    assert choose_ua_type([0.5], [5000], [LARGE, SMALL]).tolist() == [1]


def test_unserved_flights_are_flagged_and_logged(population, wind, caplog):
    with caplog.at_level(logging.WARNING, logger="uastpr.planning.demand"):
        got = _sample(population, wind, n=20_000, payload_range_kg=(0.1, 4.0))
    unserved = got["payload_kg"] > 3.0
    assert len(got) == 20_000
    assert got.attrs["n_unserved"] == unserved.sum() > 0
    np.testing.assert_array_equal(got["served"], ~unserved)
    assert np.all(got["ua_type"][unserved] == -1) and got["ua_name"][unserved].isna().all()
    assert f"{unserved.sum()} of 20000 flights" in caplog.text


def test_wind_hours_never_above_cutoff(flights, wind):
    hours = flights["wind_hour"].to_numpy()
    assert not wind["above_cutoff"].to_numpy()[hours].any()
    assert set(hours) == set(np.flatnonzero(~wind["above_cutoff"]))  # all 51 eligible hours
    np.testing.assert_array_equal(flights["wind_u120_ms"], wind["u120_ms"].to_numpy()[hours])
    np.testing.assert_array_equal(flights["wind_v120_ms"], wind["v120_ms"].to_numpy()[hours])


def test_speed_cutoff_tightens_the_flag(population, wind):
    got = _sample(population, wind, n=5000, cutoff=5.0)
    assert wind["speed120_ms"].to_numpy()[got["wind_hour"]].max() <= 5.0


def test_deterministic_for_a_seed_and_independent_of_n(population, wind, flights):
    pd.testing.assert_frame_equal(_sample(population, wind), flights)
    few = _sample(population, wind, n=1000)
    pd.testing.assert_frame_equal(few, flights.iloc[:1000])
    other = _sample(population, wind, n=1000, seed=8)
    assert not np.array_equal(other["dest_x_m"], few["dest_x_m"])


def test_every_draw_of_a_flight_follows_its_stream(population, wind, flights):
    """Flight i's destination cell, offsets in the cell, payload and wind hour are the draws
    uniform(hash2(hash2(seed, "demand"), i), stream) of streams 0-4 (docs/model.md §7), rebuilt
    in plain Python: so the x and y offsets are separate streams and the key is the demand's."""
    cells = [(r, c, n) for r, c, n in sorted(CELLS) if np.hypot(c * 10 + 5 - 500, 1000 - (r * 10 + 5) - 500) <= RADIUS]
    cdf = np.cumsum([n for _, _, n in cells])
    hours = np.flatnonzero(~wind["above_cutoff"].to_numpy())
    for i in (0, 1, 2, 777, 99_999):
        u = [demand_uniform(7, i, s) for s in range(5)]
        r, c, _ = cells[int(np.searchsorted(cdf, u[0] * cdf[-1], side="right"))]
        row = flights.iloc[i]
        assert row["dest_x_m"] == pytest.approx(GRID.xmin + (c + u[1]) * GRID.cell, abs=1e-9)
        assert row["dest_y_m"] == pytest.approx(GRID.ymax - (r + u[2]) * GRID.cell, abs=1e-9)
        assert row["payload_kg"] == pytest.approx(0.1 + 2.1 * u[3], rel=1e-15, abs=0)
        assert row["wind_hour"] == hours[int(u[4] * hours.size)]


def test_range_is_compared_with_the_round_trip(population, wind):
    """With a 0.5 km range, flights into the cell 245-257 m from the hub are partly out of reach
    there and back, those into the cells about 221 m away are not: served is exactly 2 d <= range."""
    short = [replace(t, range_km=0.5) for t in UA_TYPES]
    got = _sample(population, wind, n=5000, ua_types=short, payload_range_kg=(0.1, 0.9))
    reach = 2.0 * got["distance_m"] <= 500.0
    assert 0 < reach.sum() < len(got)
    np.testing.assert_array_equal(got["served"], reach)


def test_zero_flights_gives_an_empty_table(population, wind):
    got = _sample(population, wind, n=0)
    assert len(got) == 0 and got["flight_id"].dtype == np.int64


def test_flight_count(population):
    assert residents_within(population, GRID, HUB, RADIUS) == 20.0
    assert blom_flight_count(population, GRID, HUB, RADIUS, 13.1) == 262
    assert blom_flight_count(population, GRID, HUB, RADIUS, 13.1, n_flights=1_582_985) == 1_582_985


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(hub_xy=(-10.0, 500.0)), "hub_xy"),
        (dict(radius_m=600.0), "radius_m"),
        (dict(payload_range_kg=(3.5, 4.0)), "payload_range_kg"),
        (dict(payload_range_kg=(2.0, 1.0)), "payload_range_kg"),
        (dict(cutoff=-1.0), "wind_table"),
        (dict(n_flights=-1), "n_flights"),
        (dict(population=np.zeros((3, 3))), "population"),
    ],
)
def test_bad_blom_input_is_rejected(population, wind, kwargs, match):
    kwargs = dict(kwargs)
    pop = kwargs.pop("population", population)
    with pytest.raises(ValueError, match=match):
        _sample(pop, wind, n=10, **kwargs)


def test_empty_wind_table_after_cutoff_is_rejected(population, wind):
    all_high = wind.assign(above_cutoff=True)
    with pytest.raises(ValueError, match="wind_table"):
        _sample(population, all_high, n=10)


# ----------------------------------------------------------------------------- He

HE_GRID = Grid(0.0, 0.0, 4000.0, 4000.0, 50.0)  # 80 x 80 cells; OD cells 10 x 10 of them
HE_HUB = (2000.0, 2000.0)


def _od_block(i, j):
    """Population-raster slices of the OD cell (i, j) centred at hub + 500 (i, j)."""
    col0 = int((HE_HUB[0] + 500 * i - 250) / 50)
    row0 = int((4000 - (HE_HUB[1] + 500 * j + 250)) / 50)
    return slice(row0, row0 + 10), slice(col0, col0 + 10)


@pytest.fixture(scope="module")
def he_population():
    pop = np.zeros(HE_GRID.shape)
    pop[_od_block(1, 0)] = 7.5  # 750 persons in 0.25 km²: 3000 /km², a destination
    pop[_od_block(2, 2)] = 6.25  # 2500 /km² at 1414 m, a destination
    pop[_od_block(0, 1)] = 2.5  # 1000 /km², below the threshold
    pop[_od_block(-1, -1)] = 5.0  # exactly 2000 /km²: not above the threshold
    pop[_od_block(0, 0)] = 20.0  # the hub's own cell is never a destination
    pop[_od_block(-3, -3)] = 20.0  # centre at 2121 m, outside the 1600 m radius
    return pop


def test_he_destinations_on_a_hand_made_raster(he_population):
    got = he_destinations(he_population, HE_GRID, HE_HUB, 1600.0, packages_per_person=10.0)
    assert list(got.columns) == ["od_id", "dest_x_m", "dest_y_m", "distance_m", "population",
                                 "density_per_km2", "flights_per_year", "hub"]
    # North to south: (2, 2) at y = 3000 first, then (1, 0).
    np.testing.assert_array_equal(got["od_id"], [0, 1])
    np.testing.assert_allclose(got["dest_x_m"], [3000.0, 2500.0])
    np.testing.assert_allclose(got["dest_y_m"], [3000.0, 2000.0])
    np.testing.assert_allclose(got["distance_m"], [np.hypot(1000, 1000), 500.0])
    np.testing.assert_allclose(got["population"], [625.0, 750.0])
    np.testing.assert_allclose(got["density_per_km2"], [2500.0, 3000.0])
    np.testing.assert_allclose(got["flights_per_year"], [6250.0, 7500.0])


def test_he_threshold_and_radius_change_the_count(he_population):
    assert len(he_destinations(he_population, HE_GRID, HE_HUB, 1600.0, density_threshold_per_km2=900)) == 4
    assert len(he_destinations(he_population, HE_GRID, HE_HUB, 1000.0)) == 1
    # a centre exactly at the radius is inside (distance <= radius)
    assert len(he_destinations(he_population, HE_GRID, HE_HUB, float(np.hypot(1000.0, 1000.0)))) == 2
    assert len(he_destinations(he_population, HE_GRID, HE_HUB, 500.0)) == 1


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(density_threshold_per_km2=5000.0), "density_threshold_per_km2"),
        (dict(od_cell_m=475.0), "od_cell_m"),
        (dict(hub_xy=(2025.0, 2000.0)), "hub_xy"),
        (dict(hub_xy=(4500.0, 2000.0)), "hub_xy"),
        (dict(radius_m=2500.0), "radius_m"),
    ],
)
def test_bad_he_input_is_rejected(he_population, kwargs, match):
    args = dict(population=he_population, grid=HE_GRID, hub_xy=HE_HUB, radius_m=1600.0)
    with pytest.raises(ValueError, match=match):
        he_destinations(**{**args, **kwargs})


def test_the_he_ua_type_has_one_home():
    from uastpr.config import validate_config
    from uastpr.settings import he_ua_type, ua_named

    cfg = validate_config({"demand": {"he": {"ua_type": "large", "payload_kg": 1.0}}})
    k, ua = he_ua_type(cfg)
    assert (k, ua.name) == (1, "large") and ua == ua_types(cfg)[1]
    assert ua_named(ua_types(cfg), "small")[0] == 0
    with pytest.raises(ValueError, match=r"UA type 'huge' is not one of ua_types \['small', 'large'\]"):
        ua_named(ua_types(cfg), "huge")
