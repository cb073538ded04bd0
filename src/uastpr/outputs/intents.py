"""Routes as ASTM F3548-21 operational intents: the 4D volumes a USS shares for a flight.

ASTM F3548-21 (UTM UAS Service Supplier interoperability, the USS-USS API 1.0.0) describes an
operational intent by its *details* (``OperationalIntentDetails``): a list of ``Volume4D``, each
a ``Volume3D`` (an outline polygon on the WGS 84 ellipsoid extruded between two altitudes)
with a time window, that "wholly contain the operational intent while being as small as
practical"; start and end times and lower and upper altitudes are required for each volume.
The types are those of the InterUSS ``uas-standards`` package (generated from the standard's
OpenAPI file), so that an intent written here parses as the standard's own type.

:func:`operational_intent` builds one delivery's intent along the nominal profile of
:mod:`uastpr.physics.profile` (the crash simulation's): one volume per profile segment (hover ascent,
climb, cruise between vertices, descent, hover descent, on both legs flown), its outline the
segment's ground track buffered by the flight geography's half-width (``sora.volumes``: where
the UA flies in normal operation), its altitudes the segment's lowest and highest point above
ground ± ``vertical_margin_m`` (not below the ground) on top of the ground's WGS 84 ellipsoidal
height, its times the segment's ± ``time_margin_s`` from the flight's start.  The pipeline has
no terrain or geoid model, so the ground's ellipsoidal height (NAP plus the geoid, about 43 m in
Delft) and the start time are inputs (``intents``).

:func:`intent_errors` checks a written intent: it must parse as ``OperationalIntentDetails``
(the library's types: fields, enums, numbers, RFC 3339 times), and keep the standard's rules
that the types do not encode: every volume has exactly one outline, a polygon of at least three
distinct vertices (the last not repeating the first) within the coordinate ranges, lower below
upper altitude in metres on WGS 84, start before end with times in UTC ('Z'), and an end not in
the past of a given time.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import shapely

from ..physics.grid import lonlat_transformer
from ..physics.profile import build_profiles, one_leg
from ..physics.ua import FlightHeights, UAType

#: The F3548 API version whose types are used.
F3548_API = "ASTM F3548-21 USS-USS API 1.0.0 (uas-standards)"
#: Segments around the corners of a buffered outline (shapely quad_segs): 8 vertices a half-turn.
_QUAD_SEGS = 4
_DECIMALS = 7


def _rfc3339(t: dt.datetime) -> str:
    return t.astimezone(dt.UTC).strftime("%Y-%m-%dT%H:%M:%S.%fZ")


def _parse_rfc3339(value) -> dt.datetime:
    return dt.datetime.fromisoformat(str(value).replace("Z", "+00:00"))


def parse_start_time(value: str) -> dt.datetime:
    """An RFC 3339 UTC time ('2027-01-04T09:00:00Z') as an aware datetime."""
    try:
        t = _parse_rfc3339(value)
    except ValueError as exc:
        raise ValueError(f"{value!r} is not an RFC 3339 time such as 2027-01-04T09:00:00Z") from exc
    if t.tzinfo is None or t.utcoffset() != dt.timedelta(0):
        raise ValueError(f"{value!r} must be in UTC (end in Z)")
    return t


def _outline(a_xy, b_xy, half_width_m: float, tr) -> list[dict]:
    geom = shapely.Point(a_xy) if np.allclose(a_xy, b_xy) else shapely.LineString([a_xy, b_xy])
    ring = np.asarray(geom.buffer(half_width_m, quad_segs=_QUAD_SEGS).exterior.coords)[:-1]
    lon, lat = tr.transform(ring[:, 0], ring[:, 1])
    pts, seen = [], set()
    for x, y in zip(np.round(lon, _DECIMALS), np.round(lat, _DECIMALS)):
        if (x, y) not in seen:
            seen.add((x, y))
            pts.append({"lng": float(x), "lat": float(y)})
    return pts


def operational_intent(line_xy: np.ndarray, crs, ua: UAType, heights: FlightHeights, *, leg: str = "round_trip",
                       start_time: dt.datetime, ground_wgs84_m: float, half_width_m: float,
                       vertical_margin_m: float, time_margin_s: float):
    """The ``OperationalIntentDetails`` of one delivery along ``line_xy`` (n, 2; hub first, in
    ``crs``), or of one of its legs (``leg``: ``round_trip``, ``outbound``, ``return``), the
    delivery starting at ``start_time`` (an aware datetime; the return leg starts where the
    outbound one lands): one ``Volume4D`` per profile segment (see the module docstring).

    Returned as its JSON object (a dict); :func:`intent_errors` types it with the uas-standards
    classes (which :func:`write_intents` does to every intent it writes: parsing one costs
    ~10 ms, so it is done once)."""
    if half_width_m <= 0 or vertical_margin_m < 0 or time_margin_s < 0:
        raise ValueError(f"half-width must be > 0 m and the margins >= 0 (got {half_width_m} m, "
                         f"{vertical_margin_m} m, {time_margin_s} s)")
    full = build_profiles([np.asarray(line_xy, dtype=float)], np.zeros(1), ua, heights)
    if leg == "return":
        start_time = start_time + dt.timedelta(seconds=float(full.t_dest[0]))
    prof = one_leg(full, leg)
    tr = lonlat_transformer(crs)
    s0, s1 = int(prof.seg_start[0]), int(prof.seg_end[0])
    volumes = []
    for s in range(s0, s1):
        ta = float(prof.t0[s])
        tb = float(prof.t0[s + 1]) if s + 1 < s1 else float(prof.duration[0])
        if tb <= ta:
            continue
        pa = prof.p0[s]
        pb = pa + prof.v[s] * (tb - ta)
        lo = max(min(pa[2], pb[2]) - vertical_margin_m, 0.0)
        hi = max(pa[2], pb[2]) + vertical_margin_m
        if hi <= lo:  # on the ground without a margin: a thin layer, the standard needs lower < upper
            hi = lo + 1.0
        volumes.append({
            "volume": {"outline_polygon": {"vertices": _outline(pa[:2], pb[:2], half_width_m, tr)},
                       "altitude_lower": {"value": round(ground_wgs84_m + lo, 2), "reference": "W84", "units": "M"},
                       "altitude_upper": {"value": round(ground_wgs84_m + hi, 2), "reference": "W84", "units": "M"}},
            "time_start": {"value": _rfc3339(start_time + dt.timedelta(seconds=ta - time_margin_s)),
                           "format": "RFC3339"},
            "time_end": {"value": _rfc3339(start_time + dt.timedelta(seconds=tb + time_margin_s)),
                         "format": "RFC3339"},
        })
    return {"volumes": volumes, "off_nominal_volumes": []}


def _when(t) -> dt.datetime:
    return _parse_rfc3339(t["value"])


def _cache_type_hints() -> None:
    """Let implicitdict take each model class's type hints once: it asks ``typing.get_type_hints``
    again for every nested object it parses (4 of the 6.5 s that checking He's 142 intents took),
    and a class's hints do not change while a job runs."""
    import functools
    import typing

    import implicitdict

    if not hasattr(implicitdict.get_type_hints, "cache_info"):
        implicitdict.get_type_hints = functools.cache(typing.get_type_hints)


def intent_errors(data: Mapping, now: dt.datetime | None = None) -> list[str]:
    """What keeps ``data`` (a JSON object) from being an ``OperationalIntentDetails`` of an
    Accepted operational intent under F3548-21 (see the module docstring); empty when none.
    ``now``: volumes may not end before it (None: not checked)."""
    from implicitdict import ImplicitDict
    from uas_standards.astm.f3548.v21.api import OperationalIntentDetails

    _cache_type_hints()
    try:
        ImplicitDict.parse(dict(data), OperationalIntentDetails)
    except (ValueError, TypeError) as exc:  # arrow's ParserError is a ValueError
        return [f"not an OperationalIntentDetails: {exc}"]
    vols = data.get("volumes") or []
    errs = [] if vols else ["an Accepted operational intent needs at least one volume"]
    if data.get("off_nominal_volumes"):
        errs.append("an Accepted operational intent may not have off-nominal volumes")
    for i, v in enumerate(vols):
        where = f"volumes[{i}]"
        vol = v.get("volume", {})
        outlines = [k for k in ("outline_polygon", "outline_circle") if vol.get(k) is not None]
        if len(outlines) != 1:
            errs.append(f"{where}: exactly one outline must be given, got {outlines}")
        verts = (vol.get("outline_polygon") or {}).get("vertices") or []
        if "outline_polygon" in outlines:
            pts = [(p["lng"], p["lat"]) for p in verts]
            if len(set(pts)) < 3:
                errs.append(f"{where}: a polygon needs at least 3 distinct vertices, got {len(set(pts))}")
            if len(set(pts)) != len(pts):
                errs.append(f"{where}: polygon vertices may not be duplicated (the last must not repeat the first)")
            if any(not (-180 <= x <= 180 and -90 <= y <= 90) for x, y in pts):
                errs.append(f"{where}: a vertex lies outside longitude [-180, 180] / latitude [-90, 90]")
        lo, hi = vol.get("altitude_lower"), vol.get("altitude_upper")
        if lo is None or hi is None:
            errs.append(f"{where}: lower and upper altitudes are required")
        elif not lo["value"] < hi["value"]:
            errs.append(f"{where}: altitude_lower {lo['value']} must be below altitude_upper {hi['value']}")
        ts, te = v.get("time_start"), v.get("time_end")
        if ts is None or te is None:
            errs.append(f"{where}: start and end times are required")
            continue
        for name, t in (("time_start", ts), ("time_end", te)):
            if not str(t["value"]).endswith("Z"):
                errs.append(f"{where}: {name} {t['value']} must be in UTC with the time zone 'Z'")
        if not _when(ts) < _when(te):
            errs.append(f"{where}: time_start {ts['value']} must be before time_end {te['value']}")
        if now is not None and _when(te) < now:
            errs.append(f"{where}: time_end {te['value']} is in the past of {_rfc3339(now)}")
    return errs


def write_intents(intents: Mapping[str, Mapping[str, Mapping]], intents_dir, now: dt.datetime | None = None) -> None:
    """Write ``route_id`` → leg → ``OperationalIntentDetails`` as ``intents_dir/<leg>/<route_id>.json``
    (the layout of the QGroundControl plans), each checked by :func:`intent_errors` first; the
    folder appears whole or not at all."""
    import json

    from ..io import write_leg_files

    def files():
        for rid, legs in intents.items():
            for leg, details in legs.items():
                data = json.loads(json.dumps(details))
                errors = intent_errors(data, now)
                if errors:
                    raise ValueError(f"{leg}/{rid}.json: not a valid F3548-21 operational intent: {'; '.join(errors)}")
                yield leg, rid, ".json", json.dumps(data, indent=1) + "\n"

    write_leg_files(intents_dir, files())


@dataclass(frozen=True)
class IntentSettings:
    """How the operational intents are drawn (``intents``, built by
    :func:`uastpr.settings.intent_settings`): the first delivery's start (an aware datetime),
    the ground's WGS 84 ellipsoidal height (m), the volumes' lateral half-width (m: SORA's flight
    geography) and their vertical (m) and time (s) margins."""

    start_time: dt.datetime
    ground_wgs84_m: float
    half_width_m: float
    vertical_margin_m: float
    time_margin_s: float


def route_intents(table, settings: IntentSettings, ua_by_name: Mapping, heights_of, legs_of) -> dict:
    """``route_id`` → leg → intent of every route of a route table (``route_id``, ``ua_type``,
    LineStrings in its CRS): ``heights_of(row)`` the route's flight heights, ``legs_of(row)`` the
    legs it flies (mission legs of :data:`uastpr.outputs.routes_io.LEGS_FLOWN`)."""
    kw = dataclasses.asdict(settings)
    return {row.route_id: {leg: operational_intent(np.asarray(geom.coords)[:, :2], table.crs, ua_by_name[row.ua_type],
                                                   heights_of(row), leg=leg, **kw) for leg in legs_of(row)}
            for row, geom in zip(table.itertuples(index=False), table.geometry)}
