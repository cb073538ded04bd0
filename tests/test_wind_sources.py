"""Wind sources 'csv' (plain CSV) and 'era5' (ERA5-style NetCDF 3 via xarray's scipy engine):
round trips, the u/v convention, calm and missing values, and malformed input named."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from conftest import REPO
from uastpr.config import ConfigError, validate_config
from uastpr.inputs.wind import WindError, ingest_knmi
from uastpr.inputs.wind_sources import hub_lonlat, ingest_wind_file, read_era5, read_wind_csv
from uastpr.io import read_json
from uastpr.stages.inputs import ingest_wind

HUB = (84500, 446500)
UP = (120 / 10) ** 0.27  # 10 m → 120 m, shear exponent 0.27
KW = dict(seed=1, measurement_height_m=10.0, shear_exponent=0.27, cutoff_speed_ms=10.0)
COLUMNS = ["time_utc", "stn", "dd_deg", "speed10_ms", "speed120_ms", "u120_ms", "v120_ms", "calm", "variable",
           "above_cutoff"]


def write(path, text):
    path.write_text(text)
    return path


CSV = """time_utc,dd_deg,speed_ms
2017-01-01T01:00,270,5.0
2017-01-01T02:00,90,2.5
2017-01-01T03:00,360,4
2017-01-01T04:00,0,3.0
2017-01-01T05:00,180,
2017-01-01T07:00+01:00,990,1.0
"""


def test_csv_round_trip_and_uv_convention(tmp_path):
    path = write(tmp_path / "wind.csv", CSV)
    table, summary = ingest_wind_file(path, "csv", **KW)
    assert list(table.columns) == COLUMNS
    assert summary["rows_read"] == 6 and summary["dropped_blank"] == 1 and len(table) == 5
    w = table.set_index("time_utc")
    from_west = w.loc["2017-01-01 01:00"]
    assert from_west["u120_ms"] == pytest.approx(5.0 * UP) and from_west["v120_ms"] == pytest.approx(0, abs=1e-12)
    assert w.loc["2017-01-01 02:00", "u120_ms"] == pytest.approx(-2.5 * UP)
    assert w.loc["2017-01-01 03:00", "v120_ms"] == pytest.approx(-4 * UP)  # from the north blows south
    calm = w.loc["2017-01-01 04:00"]
    assert bool(calm["calm"]) and calm["speed120_ms"] == 0.0 and calm["dd_deg"] == 0.0
    # +01:00 is converted to UTC; a variable hour gets a drawn direction
    var = w.loc["2017-01-01 06:00"]
    assert bool(var["variable"]) and 0 <= var["dd_deg"] < 360 and var["speed10_ms"] == 1.0
    assert table["stn"].eq(0).all()


def test_csv_equals_knmi_for_the_same_hours(tmp_path):
    knmi = write(tmp_path / "k.txt", "344,20170101,1,270,50\n344,20170101,2,990,10\n344,20170101,3,0,30\n")
    csv = write(tmp_path / "k.csv", "t,d,s\n2017-01-01T01:00,270,5.0\n2017-01-01T02:00,990,1.0\n"
                                    "2017-01-01T03:00,0,3.0\n")
    a, _ = ingest_knmi(knmi, **KW)
    b, _ = ingest_wind_file(csv, "csv", csv_columns={"time": "t", "direction": "d", "speed": "s"}, **KW)
    cols = [c for c in COLUMNS if c != "stn"]
    pd.testing.assert_frame_equal(a[cols], b[cols])


@pytest.mark.parametrize("body, expect", [
    ("2017-01-01T01:00,27O,5\n", r":2: direction '27O' and speed '5' must be numbers"),
    ("2017-01-01T01:00,270,5\n2017-01-01T02:00,400,5\n", r":3: direction 400 is not 0..360"),
    ("2017-01-01T01:00,270,-1\n", r":2: speed -1 m/s is not a finite value >= 0"),
    ("2017-01-01T01:00,270,5,9\n", r":2: malformed row .* expected 3 comma-separated fields"),
    ("2017-13-01T01:00,270,5\n", r":2: time '2017-13-01T01:00' is not an ISO 8601 date-time"),
    ("2017-01-01T01:00,270,5\n2017-01-01T02:00,270,5\n2017-01-01T01:00,90,,\n".replace(",,", ","),
     r":4: time 2017-01-01 01:00:00 repeats line 2"),
    (",270,5\n", r":2: blank time"),
])
def test_csv_malformed_rows_are_named(tmp_path, body, expect):
    path = write(tmp_path / "bad.csv", "time_utc,dd_deg,speed_ms\n" + body)
    with pytest.raises(WindError, match=r"bad\.csv" + expect):
        read_wind_csv(path)


def test_csv_header_must_name_the_columns(tmp_path):
    path = write(tmp_path / "h.csv", "time,dir,ff\n2017-01-01T01:00,270,5\n")
    with pytest.raises(WindError, match=r"h\.csv:1: header .* lacks column\(s\) 'time_utc' \(wind.csv_columns.time\)"):
        read_wind_csv(path)
    cfg = {"wind": {"source": "csv", "path": str(path), "csv_columns": {"time": "time", "direction": "dir"}}}
    with pytest.raises(ConfigError, match=r"'wind.csv_columns.speed': column 'speed_ms' not in the header"):
        validate_config(cfg, repo=REPO)


def era5_file(path, u, v, times=None, lats=(52.25, 52.0, 51.75), lons=(4.25, 4.5), tname="valid_time"):
    """An ERA5-like NetCDF 3 file; u, v at the point (52.0, 4.25) nearest the hub, 9 m/s elsewhere."""
    import xarray as xr

    n = len(u)
    times = pd.date_range("2017-01-01T00:00", periods=n, freq="h") if times is None else pd.DatetimeIndex(times)
    uu = np.full((n, len(lats), len(lons)), 9.0)
    vv = np.full((n, len(lats), len(lons)), 9.0)
    uu[:, 1, 0] = u
    vv[:, 1, 0] = v
    ds = xr.Dataset({"u10": ((tname, "latitude", "longitude"), uu), "v10": ((tname, "latitude", "longitude"), vv)},
                    coords={tname: times, "latitude": list(lats), "longitude": list(lons)})
    ds.to_netcdf(path, engine="scipy", format="NETCDF3_64BIT")
    return path


def test_era5_round_trip_at_the_nearest_grid_point(tmp_path):
    lon, lat = hub_lonlat(HUB)
    assert lon == pytest.approx(4.36, abs=0.01) and lat == pytest.approx(52.006, abs=0.01)
    path = era5_file(tmp_path / "era5.nc", u=[5.0, 0.0, 0.0, -3.0, np.nan], v=[0.0, -4.0, 0.0, 0.0, 1.0])
    raw, counts = read_era5(path, HUB)
    assert counts["grid_point_lonlat"] == [4.25, 52.0]
    assert counts["dropped_blank"] == 1 and len(raw) == 4
    np.testing.assert_allclose(raw["dd_deg"], [270.0, 360.0, 0.0, 90.0])  # from W, from N, calm, from E
    np.testing.assert_allclose(raw["speed_ms"], [5.0, 4.0, 0.0, 3.0])
    table, summary = ingest_wind_file(path, "era5", hub_xy=HUB, **KW)
    assert list(table.columns) == COLUMNS
    np.testing.assert_allclose(table["u120_ms"], [5 * UP, 0, 0, -3 * UP], atol=1e-12)
    np.testing.assert_allclose(table["v120_ms"], [0, -4 * UP, 0, 0], atol=1e-12)
    assert table["calm"].tolist() == [False, False, True, False]
    assert summary["calm_hours"] == 1 and summary["grid_point_lonlat"] == [4.25, 52.0]


def test_era5_grid_point_distance_is_recorded_and_a_far_one_refused(tmp_path):
    near = era5_file(tmp_path / "near.nc", u=[1.0], v=[1.0])
    _, counts = read_era5(near, HUB)
    lon, lat = np.radians(hub_lonlat(HUB))
    glon, glat = np.radians([4.25, 52.0])
    haversine = 2 * 6371.0088 * np.arcsin(np.sqrt(np.sin((glat - lat) / 2) ** 2
                                                  + np.cos(lat) * np.cos(glat) * np.sin((glon - lon) / 2) ** 2))
    assert counts["grid_point_distance_km"] == pytest.approx(haversine, rel=5e-3)  # geodesic vs mean sphere
    assert 7.0 < haversine < 8.0
    far = era5_file(tmp_path / "east-asia.nc", u=[1.0], v=[1.0], lats=(36.0, 35.75), lons=(139.5, 139.75))
    with pytest.raises(WindError, match=r"east-asia.nc: the grid point nearest the hub \(lon 4.3605, lat 52.0024\) "
                                        r"is lon 139.500, lat 36.000, 9,[0-9]{3}.[0-9] km away; expected one within "
                                        r"wind.era5_max_distance_km = 50 km"):
        read_era5(far, HUB)
    with pytest.raises(WindError, match="km away"):  # a tighter bound refuses the 7.5 km point
        read_era5(near, HUB, max_distance_km=5)


def test_a_far_era5_file_is_refused_by_the_config_before_any_job(tmp_path):
    far = era5_file(tmp_path / "far.nc", u=[1.0], v=[1.0], lats=(36.0, 35.75), lons=(139.5, 139.75))
    cfg = {"wind": {"source": "era5", "path": str(far)}}
    with pytest.raises(ConfigError, match=r"config key 'wind.path': .*far.nc: the grid point nearest the hub .* km "
                                          r"away"):
        validate_config(cfg, REPO)


def test_era5_through_the_rule_function(tmp_path):
    path = era5_file(tmp_path / "era5.nc", u=[2.0, 3.0], v=[2.0, 0.0], tname="time")
    out = {"table": tmp_path / "w.parquet", "summary": tmp_path / "w.json"}
    wind = {"source": "era5", "measurement_height_m": 10, "shear_exponent": 0.27, "cutoff_speed_ms": 10,
            "csv_columns": {}, "era5_max_distance_km": 50}
    ingest_wind({"wind": str(path)}, out, seed=1, wind=wind, hub_xy=list(HUB))
    table = pd.read_parquet(out["table"])
    assert table["dd_deg"].iloc[0] == pytest.approx(225.0)  # u = v = +2: from the south-west
    assert read_json(out["summary"])["wind_source"] == "era5"


@pytest.mark.parametrize("kind, expect", [
    ("inf", r"variable 'v10' is infinite at valid_time index 1"),
    ("dup", r"valid_time index 2: time 2017-01-01 00:00:00 repeats valid_time index 0"),
    ("no_v", r"variable 'v10' not found; variables are \['u10'\]"),
    ("text", r"cannot read as NetCDF 3"),
])
def test_era5_malformed_input_is_named(tmp_path, kind, expect):
    import xarray as xr

    path = tmp_path / "bad.nc"
    if kind == "inf":
        era5_file(path, u=[1.0, 1.0], v=[1.0, np.inf])
    elif kind == "dup":
        era5_file(path, u=[1.0, 1.0, 1.0], v=[0.0, 0.0, 0.0],
                  times=["2017-01-01T00:00", "2017-01-01T01:00", "2017-01-01T00:00"])
    elif kind == "no_v":
        era5_file(tmp_path / "full.nc", u=[1.0], v=[1.0])
        with xr.open_dataset(tmp_path / "full.nc", engine="scipy") as ds:
            ds[["u10"]].load().to_netcdf(path, engine="scipy")
    else:
        path.write_text("not a netcdf file\n")
    with pytest.raises(WindError, match=r"bad\.nc.*" + expect):
        read_era5(path, HUB)
