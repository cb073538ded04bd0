"""Routes as ASTM F3548-21 operational intents (uastpr.outputs.intents): volumes that contain the nominal
profile in space and time, typed by the uas-standards package, and the checker of the standard's
rules that the types do not encode."""

from __future__ import annotations

import copy
import datetime as dt
import json

import numpy as np
import pytest
import shapely

from uastpr.outputs import intents
from uastpr.physics.grid import lonlat_transformer
from uastpr.physics.profile import build_profiles, one_leg
from uastpr.physics.ua import FlightHeights, UAType

UA = UAType(name="small", mass_kg=3.7, payload_max_kg=1.0, range_km=15.0, cruise_speed_ms=12.0, ascent_speed_ms=5.0,
            descent_speed_ms=3.0, frontal_area_m2=0.1, planform_area_m2=1.1)
PROFILE = FlightHeights(hover_height_m=20.0, cruise_height_m=100.0, inbound_extra_height_m=10.0)
LINE = np.array([[84500.0, 446500.0], [85300.0, 446900.0], [86000.0, 446900.0]])
START = dt.datetime(2027, 1, 4, 9, 0, tzinfo=dt.UTC)
KW = {"start_time": START, "ground_wgs84_m": 43.0, "half_width_m": 7.0, "vertical_margin_m": 10.0,
      "time_margin_s": 30.0}


def _intent(leg="round_trip", **kw):
    return json.loads(json.dumps(intents.operational_intent(LINE, "EPSG:28992", UA, PROFILE, leg=leg, **{**KW, **kw})))


def _t(v, key):
    return dt.datetime.fromisoformat(v[key]["value"].replace("Z", "+00:00"))


@pytest.mark.parametrize("leg", ["round_trip", "outbound", "return"])
def test_every_point_of_the_nominal_profile_lies_in_a_volume_at_its_time(leg):
    data = _intent(leg)
    assert intents.intent_errors(data, now=START) == []
    full = build_profiles([LINE], np.zeros(1), UA, PROFILE)
    prof = one_leg(full, leg)
    offset = float(full.t_dest[0]) if leg == "return" else 0.0
    tr = lonlat_transformer("EPSG:28992")
    polys = [shapely.Polygon([(p["lng"], p["lat"]) for p in v["volume"]["outline_polygon"]["vertices"]])
             for v in data["volumes"]]
    s0, s1 = int(prof.seg_start[0]), int(prof.seg_end[0])
    for t in np.linspace(0.0, float(prof.duration[0]), 400):
        s = s0 + int(np.searchsorted(prof.t0[s0:s1], t, side="right")) - 1
        x, y, z = prof.p0[s] + prof.v[s] * (t - prof.t0[s])
        lon, lat = tr.transform(x, y)
        when = START + dt.timedelta(seconds=offset + float(t))
        inside = [k for k, v in enumerate(data["volumes"])
                  if _t(v, "time_start") <= when <= _t(v, "time_end")
                  and v["volume"]["altitude_lower"]["value"] - 1e-6 <= 43.0 + z <= v["volume"]["altitude_upper"]["value"]
                  + 1e-6 and polys[k].buffer(1e-7).contains(shapely.Point(lon, lat))]
        assert inside, f"t = {t:.1f} s: the UA at ({lon:.6f}, {lat:.6f}, {z:.1f} m) is in no volume"


def test_the_volumes_follow_the_profile_times_heights_and_width():
    data = _intent()
    vols = data["volumes"]
    full = build_profiles([LINE], np.zeros(1), UA, PROFILE)
    assert len(vols) == int(full.seg_end[0] - full.seg_start[0])          # one volume a segment
    assert _t(vols[0], "time_start") == START - dt.timedelta(seconds=30)
    assert _t(vols[-1], "time_end") == START + dt.timedelta(seconds=float(full.duration[0]) + 30)
    for a, b in zip(vols, vols[1:]):                                       # no gap in time
        assert _t(b, "time_start") <= _t(a, "time_end")
    lows = [v["volume"]["altitude_lower"]["value"] for v in vols]
    highs = [v["volume"]["altitude_upper"]["value"] for v in vols]
    assert min(lows) == 43.0                                               # the ground, not below it
    assert max(highs) == pytest.approx(43.0 + 100.0 + 10.0 + 10.0)         # the inbound cruise + margin
    assert {v["volume"]["altitude_lower"]["reference"] for v in vols} == {"W84"}
    # each outline: its segment's ground track buffered by the half-width (a stadium, or a disc
    # for a vertical segment), in lon/lat (8 vertices a half-turn: the polygon is 2.6 % smaller)
    tr = lonlat_transformer("EPSG:28992")
    for k, v in enumerate(vols):
        s = int(full.seg_start[0]) + k
        te = float(full.t0[s + 1]) if s + 1 < int(full.seg_end[0]) else float(full.duration[0])
        length = float(np.hypot(*full.v[s, :2]) * (te - float(full.t0[s])))
        lon, lat = np.array([(p["lng"], p["lat"]) for p in v["volume"]["outline_polygon"]["vertices"]]).T
        x, y = tr.transform(lon, lat, direction="INVERSE")
        area = shapely.Polygon(np.column_stack([x, y])).area
        assert area == pytest.approx(2 * 7.0 * length + np.pi * 49.0, rel=0.03)


def test_the_return_leg_starts_where_the_outbound_one_lands():
    out, back = _intent("outbound"), _intent("return")
    full = build_profiles([LINE], np.zeros(1), UA, PROFILE)
    land = START + dt.timedelta(seconds=float(full.t_dest[0]))
    assert _t(out["volumes"][-1], "time_end") == land + dt.timedelta(seconds=30)
    assert _t(back["volumes"][0], "time_start") == land - dt.timedelta(seconds=30)
    assert len(out["volumes"]) + len(back["volumes"]) == len(_intent()["volumes"])


def _edit(path, value):
    def go(d):
        node = d
        for k in path[:-1]:
            node = node[k]
        if value is KeyError:
            del node[path[-1]]
        else:
            node[path[-1]] = value(node[path[-1]]) if callable(value) else value
    return go


V0 = ["volumes", 0]
CASES = [
    (_edit(V0 + ["volume", "outline_polygon", "vertices"], lambda v: v + [v[0]]), "may not be duplicated"),
    (_edit(V0 + ["volume", "outline_polygon", "vertices"], lambda v: v[:2]), "at least 3 distinct vertices"),
    (_edit(V0 + ["volume", "altitude_upper", "value"], 40.0), "must be below altitude_upper"),
    (_edit(V0 + ["volume", "altitude_lower", "reference"], "SFC"), "not an OperationalIntentDetails"),
    (_edit(V0 + ["volume", "altitude_upper"], KeyError), "lower and upper altitudes are required"),
    (_edit(V0 + ["time_end", "value"], "2027-01-04T08:00:00Z"), "must be before time_end"),
    (_edit(V0 + ["time_start", "value"], "2027-01-04T10:00:00+01:00"), "time zone 'Z'"),
    (_edit(V0 + ["time_end"], KeyError), "start and end times are required"),
    (_edit(V0 + ["time_start", "value"], "at nine"), "not an OperationalIntentDetails"),
    (_edit(V0 + ["volume", "outline_circle"], {"center": {"lat": 52.0, "lng": 4.36}, "radius": {"value": 50.0}}),
     "exactly one outline"),
    (_edit(V0 + ["volume", "outline_polygon", "vertices", 0, "lat"], 95.0), "outside longitude"),
    (_edit(["volumes"], []), "at least one volume"),
    (_edit(["off_nominal_volumes"], [{"volume": {}}]), "may not have off-nominal volumes"),
]


@pytest.mark.parametrize("edit, message", CASES)
def test_the_checker_finds_each_broken_rule(edit, message):
    data = _intent("outbound")
    edit(data)
    errs = intents.intent_errors(data)
    assert any(message in e for e in errs), errs


def test_a_volume_ending_before_now_is_refused():
    data = _intent("outbound")
    assert intents.intent_errors(data, now=START) == []
    later = START + dt.timedelta(days=1)
    assert any("in the past" in e for e in intents.intent_errors(data, now=later))


def test_write_intents_refuses_a_broken_intent_and_leaves_no_folder(tmp_path):
    good = _intent("outbound")
    bad = copy.deepcopy(good)
    bad["volumes"][0]["volume"]["altitude_upper"]["value"] = 0.0
    intents.write_intents({"r1": {"outbound": good}}, tmp_path / "intents")
    assert json.loads((tmp_path / "intents" / "outbound" / "r1.json").read_text()) == good
    with pytest.raises(ValueError, match="outbound/r2.json: not a valid F3548-21 operational intent"):
        intents.write_intents({"r1": {"outbound": good}, "r2": {"outbound": bad}}, tmp_path / "again")
    assert not (tmp_path / "again").exists()


@pytest.mark.parametrize("value, message", [("2027-01-04 09:00", "must be in UTC"), ("tomorrow", "not an RFC 3339"),
                                            ("2027-01-04T10:00:00+01:00", "must be in UTC")])
def test_the_start_time_must_be_rfc3339_utc(value, message):
    from uastpr.config import ConfigError, validate_config

    with pytest.raises(ValueError, match=message):
        intents.parse_start_time(value)
    with pytest.raises(ConfigError, match="intents.start_time_utc"):
        validate_config({"intents": {"start_time_utc": value}})
