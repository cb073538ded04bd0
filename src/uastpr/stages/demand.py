"""Demand stage (``workflow/rules/demand.smk``, Step 0 of both papers): the Blom flights table
and the He OD destinations."""

from __future__ import annotations

import logging

import pandas as pd

from ..io import read_raster, read_service_areas, write_json, write_table
from ..planning.demand import (
    blom_demand_summary,
    blom_flight_count,
    he_destinations,
    residents_within,
    sample_blom_flights,
)
from ..settings import ua_type
from ..studies import time_of_day as tod

log = logging.getLogger(__name__)


def sample_blom_demand(inputs, outputs, *, seed: int, hubs_xy, service_radius_m: float, blom: dict, ua_types,
                       cutoff_ms: float, schedule: dict | None = None) -> None:
    """One row per Blom flight (``outputs["flights"]``) and a summary (``outputs["summary"]``:
    N and how it was set, flights per UA type and per hub, unserved flights).  ``hubs_xy``:
    [[x, y], …]; each destination is flown from its nearest hub.  ``schedule`` (the time-of-day
    target): ``hourly_profile``, ``timezone`` and ``periods``; each flight's wind hour is then
    drawn by the profile (:func:`uastpr.studies.time_of_day.hour_weights`, the same random number) and
    the table gains its local ``clock_hour`` and the index of its ``period``."""
    population, grid, _ = read_raster(inputs["population"])
    wind_table = pd.read_parquet(inputs["wind"])
    weights = clock = None
    if schedule is not None:
        clock = tod.clock_hours(wind_table["time_utc"], schedule["timezone"])
        weights = tod.hour_weights(clock, schedule["hourly_profile"])
    hub_xy = hubs_xy[0] if len(hubs_xy) == 1 else hubs_xy
    sh = read_service_areas(inputs, grid)
    residents = residents_within(population, grid, hub_xy, service_radius_m, sh)
    n = blom_flight_count(population, grid, hub_xy, service_radius_m, blom["parcels_per_person_per_year"],
                          blom["n_flights"], sh)
    flights = sample_blom_flights(population, grid, hub_xy, service_radius_m, n,
                                  (blom["payload_min_kg"], blom["payload_max_kg"]), [ua_type(u) for u in ua_types],
                                  wind_table,
                                  cutoff_ms, seed, service_hub=sh, hour_weights=weights)
    by_clock = tod.add_schedule(flights, clock, schedule["periods"]) if clock is not None else {}
    summary = blom_demand_summary(flights, residents=residents, service_radius_m=service_radius_m, n_flights=n,
                                  n_flights_given=blom["n_flights"],
                                  parcels_per_person_per_year=blom["parcels_per_person_per_year"],
                                  ua_names=[t["name"] for t in ua_types], n_hubs=len(hubs_xy))
    summary.update(by_clock)
    log.info("Blom demand: %d flights (%s); by type %s; %d unserved", n, summary["n_flights_source"],
             summary["flights_by_ua_type"], summary["n_unserved"])
    write_table(flights, outputs["flights"])
    write_json(summary, outputs["summary"])


def build_he_destinations(inputs, outputs, *, hubs_xy, he: dict) -> None:
    """He's OD destinations with their population, flights a year and hub (``outputs["od"]``)
    and a summary (``outputs["summary"]``).  ``hubs_xy``: [[x, y], …]; each destination is
    flown from its nearest hub."""
    population, grid, _ = read_raster(inputs["population"])
    hub_xy = hubs_xy[0] if len(hubs_xy) == 1 else hubs_xy
    od = he_destinations(population, grid, hub_xy, he["service_radius_m"], he["od_cell_m"],
                         he["density_threshold_per_km2"], he["packages_per_person_per_year"],
                         service_hub=read_service_areas(inputs, grid))
    summary = {
        "n_destinations": len(od),
        "paper_n_destinations": 71,
        "service_radius_m": he["service_radius_m"],
        "od_cell_m": he["od_cell_m"],
        "density_threshold_per_km2": he["density_threshold_per_km2"],
        "packages_per_person_per_year": he["packages_per_person_per_year"],
        "flights_per_year": float(od["flights_per_year"].sum()),
        "population_served": float(od["population"].sum()),
        "destinations_by_hub": [int(v) for v in od["hub"].value_counts().reindex(range(len(hubs_xy)), fill_value=0)],
    }
    log.info("He demand: %d destinations (paper: 71), %.0f flights a year", len(od), summary["flights_per_year"])
    write_table(od, outputs["od"])
    write_json(summary, outputs["summary"])
